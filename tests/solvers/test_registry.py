"""Properties every registered solver must have."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta.costs import euclidean_costs
from mrta.errors import InputError
from mrta.generate import random_scenario
from mrta.plan import Plan
from mrta.result import solve
from mrta.solvers import SOLVERS, get_solver, make_params

# Small settings keep the property tests quick; they stop by iterations so
# that the seed fixes the result.
QUICK = {
    "aco-paper": {"ants": 8, "iterations": 15},
    "aco": {"iterations": 20},
    "pso": {"particles": 10, "iterations": 20},
    "cbba-aco": {"colony_iterations": 20},
}


def quick_params(name: str) -> dict[str, object]:
    """Small iteration counts for the solvers that have them."""
    fields = set(SOLVERS[name].Params.__dataclass_fields__)
    return {k: v for k, v in QUICK.get(name, {}).items() if k in fields}


@pytest.mark.parametrize("name", list(SOLVERS))
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 4), m=st.integers(0, 9), seed=st.integers(0, 10_000))
def test_plans_cover_each_task_once(name: str, n: int, m: int, seed: int) -> None:
    """Each task is done exactly once and the reported cost is the recomputed cost."""
    problem = random_scenario(n, m, 10.0, 15.0, seed)
    result = solve(problem, name, seed=seed, params=quick_params(name))
    done = [t for route in result.plan.routes.values() for t in route]
    assert sorted(done) == sorted(t.id for t in problem.tasks)
    costs = euclidean_costs(problem)
    routes = result.plan.to_indices(problem)
    assert result.cost == pytest.approx(costs.total_cost(routes))
    assert set(result.plan.routes) == {r.id for r in problem.robots}


@pytest.mark.parametrize("name", list(SOLVERS))
def test_same_seed_same_plan(name: str) -> None:
    """Two runs with one seed give one plan."""
    problem = random_scenario(3, 12, 10.0, 15.0, 7)
    a = solve(problem, name, seed=11, params=quick_params(name))
    b = solve(problem, name, seed=11, params=quick_params(name))
    assert a.plan == b.plan
    assert a.cost == b.cost


def test_unknown_solver_and_parameters() -> None:
    """Unknown names give errors that list the valid choices."""
    with pytest.raises(InputError, match=r"unknown solver 'nope'; choose from .*aco-paper"):
        get_solver("nope")
    with pytest.raises(InputError, match=r"unknown parameter 'antz'; valid parameters: ants=30"):
        make_params(SOLVERS["aco-paper"].Params, {"antz": "3"})
    with pytest.raises(InputError, match="'ants': 'many' is not a valid int"):
        make_params(SOLVERS["aco-paper"].Params, {"ants": "many"})
    with pytest.raises(InputError, match="'rho' must lie in"):
        make_params(SOLVERS["aco-paper"].Params, {"rho": "1.5"})


def test_plan_from_indices_checks_length() -> None:
    """A solver output with the wrong number of routes is caught."""
    problem = random_scenario(2, 2, 1.0, 1.0, 0)
    with pytest.raises(InputError, match="expected 2 routes"):
        Plan.from_indices(problem, [[0, 1]])
