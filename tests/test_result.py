"""``mrta.solve`` and its Result: cost checks, gap, summary and the plan JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError
from mrta.generate import paper_scenario
from mrta.plan import plan_from_dict
from mrta.result import Result, solve


@pytest.fixture
def result() -> Result:
    """A proven optimum of a small paper instance."""
    return solve(paper_scenario(6, 1), "milp")


def test_gap_from_the_lower_bound(result: Result) -> None:
    """The gap is (cost - bound) / cost, None without a bound, 0 for a zero cost."""
    assert result.lower_bound is not None
    assert result.gap == pytest.approx((result.cost - result.lower_bound) / result.cost)
    greedy = solve(paper_scenario(6, 1), "greedy")
    assert greedy.lower_bound is None and greedy.gap is None
    empty = solve(paper_scenario(0, 1), "milp")
    assert empty.cost == 0 and empty.gap == 0.0


def test_summary_names_solver_cost_and_status(result: Result) -> None:
    """The one-line summary carries solver, distance, status and the gap."""
    line = result.summary()
    assert line.startswith(f"milp: total distance {result.cost:.2f} m (optimal, gap ")
    assert "\n" not in line


def test_plan_json_round_trip(result: Result, tmp_path: Path) -> None:
    """What ``Result.write`` writes reads back as the same plan, with its scores."""
    problem = paper_scenario(6, 1)
    path = tmp_path / "plan.json"
    result.write(problem, path)
    data = json.loads(path.read_text())
    assert plan_from_dict(data) == result.plan
    assert data["total_distance"] == pytest.approx(result.cost)
    assert data["solver"] == "milp" and data["status"] == "optimal"
    assert data["params"] == result.params
    assert data == result.to_dict(problem)


def test_cost_comes_from_the_given_matrices() -> None:
    """Planned on other matrices, the result is scored on those matrices."""
    problem = paper_scenario(5, 2)
    base = euclidean_costs(problem)
    doubled = CostMatrices(np.asarray(base.S) * 2, np.asarray(base.T) * 2, np.asarray(base.L) * 2)
    plain = solve(problem, "milp")
    scaled = solve(problem, "milp", costs=doubled)
    assert scaled.cost == pytest.approx(2 * plain.cost)


def test_params_record_every_value_used() -> None:
    """String values (as from the CLI) are converted; defaults are recorded too."""
    r = solve(paper_scenario(4, 0), "aco-paper", seed=3, params={"ants": "5", "iterations": 2})
    assert r.params["ants"] == 5 and r.params["iterations"] == 2
    assert r.params["rho"] == 0.1
    assert r.seed == 3 and r.num_iterations == 2 and len(r.history) == 2


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"solver": "nope"}, "unknown solver 'nope'"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"params": {"bogus": 1}, "solver": "greedy"}, "unknown parameter 'bogus'"),
        ({"time_limit": 0.0}, "time limit must be a positive number"),
    ],
)
def test_bad_arguments_raise_input_error(kwargs: dict[str, object], message: str) -> None:
    """Unknown solvers and parameters, bad seeds and limits are InputErrors."""
    with pytest.raises(InputError, match=message):
        solve(paper_scenario(3, 0), **kwargs)  # type: ignore[arg-type]


def test_matrices_of_another_problem_are_refused() -> None:
    """Cost matrices whose shape does not fit the problem are refused."""
    other = euclidean_costs(paper_scenario(4, 0))
    with pytest.raises(InputError, match="do not match"):
        solve(paper_scenario(3, 0), "greedy", costs=other)
