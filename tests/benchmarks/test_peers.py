"""Tests of the peer adapters of ``benchmarks/peers.py`` (OR-Tools, PyVRP)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import fleet_scenario, random_scenario
from mrta.objectives import CostEvaluator, evaluator_for
from mrta.result import solve

PEERS = Path(__file__).resolve().parents[2] / "benchmarks" / "peers.py"


def _load_peers() -> ModuleType:
    """``benchmarks/peers.py`` as a module, without putting ``benchmarks/`` on ``sys.path``.

    (That folder holds scripts such as ``dispatch.py`` that would shadow the
    test helpers' packages.)
    """
    spec = importlib.util.spec_from_file_location("benchmarks_peers", PEERS)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


peers = _load_peers()


def _every_task_once(routes: list[list[int]] | None, m: int) -> bool:
    return routes is not None and sorted(t for r in routes for t in r) == list(range(m))


def test_load_above_the_core_count_is_loaded() -> None:
    """A load average above the cores at either end marks the figure loaded."""
    assert not peers.Load(1.9, 2.0, 2).loaded
    assert peers.Load(2.1, 0.5, 2).loaded
    assert peers.Load(0.5, 2.1, 2).loaded
    assert str(peers.Load(0.5, 2.5, 2)) == "0.50-2.50 loaded"
    assert str(peers.worst([peers.Load(1.0, 1.5, 2), peers.Load(0.5, 1.2, 2)])) == "0.50-1.50"


def test_measure_returns_the_result_wall_time_and_load() -> None:
    """``measure`` passes the result through and reads the load at both ends."""
    out, wall, load = peers.measure(lambda: 42)
    assert out == 42 and wall >= 0.0
    assert load.cores == peers.cores() >= 1 and load.before >= 0.0


def test_arc_costs_add_the_loaded_leg_and_a_free_end() -> None:
    """Arcs into a task include its loaded leg; every node reaches the end at no cost."""
    c = CostMatrices([[3.0, math.inf]], [[0.0, 2.0], [4.0, 0.0]], [1.0, 5.0])
    d = peers.arc_costs(c)
    assert d.shape == (4, 4)
    assert d[2, 0] == 4.0 and math.isinf(d[2, 1])  # start -> task 0: S + L; task 1 unreachable
    assert d[0, 1] == 7.0 and d[1, 0] == 5.0
    assert np.all(d[:, 3] == 0.0)
    assert math.isinf(d[0, 2])  # no arc back into a start


def test_ortools_refuses_an_unknown_mode() -> None:
    """A mode that is neither best, split nor a strategy's name is an error naming the modes."""
    c = euclidean_costs(random_scenario(2, 4, 10.0, 10.0, 0))
    with pytest.raises(ValueError, match="PATH_CHEAPEST_ARC"):
        peers.ortools_solve(CostEvaluator(c, "distance"), 0.1, first="SAVINGS")


@pytest.mark.parametrize("first", peers.ORTOOLS_MODES)
def test_ortools_plans_every_task_once_and_reports_its_value(first: str) -> None:
    """Each way of spending the budget gives a full plan scored by the evaluator."""
    pytest.importorskip("ortools")
    c = euclidean_costs(random_scenario(3, 12, 100.0, 100.0, 1))
    ev = CostEvaluator(c, "distance")
    found = peers.ortools_solve(ev, 0.5, first=first)
    assert _every_task_once(found.routes, 12)
    assert found.routes is not None and found.value == pytest.approx(ev.value(found.routes))
    assert any(name in found.detail for name in peers.FIRST_SOLUTIONS)
    assert found.budget_s == 0.5 and found.peer == "ortools"


def test_ortools_keeps_skills_on_a_time_objective() -> None:
    """On a fleet with skills and makespan, the plan only uses allowed robots."""
    pytest.importorskip("ortools")
    problem = fleet_scenario(4, 9, 0)
    ev = evaluator_for(problem, euclidean_costs(problem), "makespan")
    assert ev.restricted
    found = peers.ortools_solve(ev, 0.5)
    assert _every_task_once(found.routes, 9)
    assert found.routes is not None and ev.feasible(found.routes)
    assert found.value == pytest.approx(ev.value(found.routes))


def test_pyvrp_plans_every_task_once_and_never_beats_the_optimum() -> None:
    """PyVRP's plan covers every task, is scored on mrta's matrices, and is >= the optimum."""
    pytest.importorskip("pyvrp")
    problem = random_scenario(2, 8, 100.0, 100.0, 3)
    c = euclidean_costs(problem)
    found = peers.pyvrp_solve(c, 0.5, seed=0)
    assert _every_task_once(found.routes, 8)
    assert found.routes is not None and found.value == pytest.approx(c.total_cost(found.routes))
    best = solve(problem, "milp", seed=0)
    assert best.status == "optimal"
    assert found.value >= best.cost - 1e-6
