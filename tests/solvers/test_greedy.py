"""Cheapest feasible insertion: a reference implementation, infinite costs, speed-critical paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_valid_routes, random_costs

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import NoSolutionError
from mrta.generate import random_scenario
from mrta.result import solve
from mrta.solvers.base import Budget
from mrta.solvers.greedy import Greedy, GreedyParams, cheapest_insertion


def reference_insertion(costs: CostMatrices) -> list[list[int]] | None:
    """Cheapest insertion written plainly: try every task at every position, every step.

    The increase compared is in empty travel: a task's loaded leg is the same
    wherever it goes.
    """
    n, m = costs.num_robots, costs.num_tasks
    routes: list[list[int]] = [[] for _ in range(n)]
    todo = list(range(m))
    while todo:
        best = (math.inf, -1, -1, -1)
        for u in todo:  # lowest task first, then robot, then position: the solver's tie order
            for i in range(n):
                for p in range(len(routes[i]) + 1):
                    trial = [*routes[i][:p], u, *routes[i][p:]]
                    d = costs.route_cost(i, trial) - costs.route_cost(i, routes[i]) - costs.L[u]
                    if d < best[0] - 1e-12:
                        best = (d, u, i, p)
        if not math.isfinite(best[0]):
            return None
        _, u, i, p = best
        routes[i].insert(p, u)
        todo.remove(u)
    return routes


@pytest.mark.parametrize("seed", range(6))
def test_matches_plain_reference(seed: int) -> None:
    """Same cost as the plain every-task-every-position loop (asymmetric costs)."""
    rng = np.random.default_rng(seed)
    costs = random_costs(rng, int(rng.integers(1, 5)), int(rng.integers(1, 12)))
    got = cheapest_insertion(costs)
    want = reference_insertion(costs)
    assert got is not None and want is not None
    assert_valid_routes(costs, got)
    assert costs.total_cost(got) == pytest.approx(costs.total_cost(want))


def test_infinite_costs_are_never_used() -> None:
    """With many impossible moves the plan uses none of them."""
    for seed in range(5):
        costs = random_costs(np.random.default_rng(seed), 3, 15, inf_fraction=0.5)
        routes = cheapest_insertion(costs)
        assert routes is not None
        assert_valid_routes(costs, routes)
        assert math.isfinite(costs.total_cost(routes))


def test_stuck_is_a_clear_error() -> None:
    """No finite way to add the second task: NoSolutionError from the solver."""
    costs = CostMatrices(np.ones((1, 2)), np.full((2, 2), np.inf), np.ones(2))
    assert cheapest_insertion(costs) is None
    with pytest.raises(NoSolutionError, match="greedy"):
        Greedy().solve(costs, GreedyParams(), 0, Budget())


def test_deterministic_and_large() -> None:
    """1000 tasks / 50 robots: a valid plan, the same one twice, recomputed cost."""
    problem = random_scenario(50, 1000, 100.0, 100.0, 2)
    a = solve(problem, "greedy", seed=1)
    b = solve(problem, "greedy", seed=2)
    assert a.plan == b.plan
    costs = euclidean_costs(problem)
    assert_valid_routes(costs, a.plan.to_indices(problem))
    assert a.cost == pytest.approx(costs.total_cost(a.plan.to_indices(problem)))


def test_zero_tasks() -> None:
    """No task: empty routes at cost 0."""
    out = Greedy().solve(
        CostMatrices(np.zeros((3, 0)), np.zeros((0, 0)), np.zeros(0)), GreedyParams(), 0, Budget()
    )
    assert out.routes == [[], [], []] and out.cost == 0.0


class _CutAfter(Budget):
    """A budget that runs out after ``calls`` looks at the clock (deterministic)."""

    def __init__(self, calls: int) -> None:
        super().__init__(None)
        self.calls = calls

    def exhausted(self) -> bool:
        self.calls -= 1
        return self.calls < 0


def test_greedy_checks_the_clock_and_still_returns_a_valid_plan() -> None:
    """Cut short by its budget, greedy appends the tasks left and says time_limit."""
    costs = random_costs(np.random.default_rng(3), 4, 200)
    full = Greedy().solve(costs, GreedyParams(), 0, Budget(None))
    cut = Greedy().solve(costs, GreedyParams(), 0, _CutAfter(2))
    assert full.status == "feasible" and cut.status == "time_limit"
    assert_valid_routes(costs, cut.routes)
    assert cut.cost == pytest.approx(costs.total_cost(cut.routes))
    none_left = Greedy().solve(costs, GreedyParams(), 0, _CutAfter(0))
    assert_valid_routes(costs, none_left.routes)  # every task appended


def test_no_time_for_the_tables_gives_a_quick_valid_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    """When the tables would not fit in the time left, greedy appends every task and says so."""
    import mrta
    from mrta.solvers import greedy

    problem = mrta.paper_scenario(30, seed=2)
    monkeypatch.setattr(greedy, "TABLE_SECONDS_PER_CELL", 1e6)
    quick = mrta.solve(problem, "greedy", time_limit=5.0)
    assert quick.status == "time_limit"
    assert sorted(t for r in quick.plan.routes.values() for t in r) == sorted(
        t.id for t in problem.tasks
    )
    full = mrta.solve(problem, "greedy")  # no limit: the tables are always built
    assert full.status == "feasible" and full.cost <= quick.cost + 1e-9


def test_exact_insertion_gives_way_to_index_order_when_its_rest_would_not_fit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With no share of the time for it, global cheapest insertion stops after its first
    step and the rest go in index order, each where cheapest: that plan exactly."""
    import mrta.solvers.greedy as greedy
    from mrta.generate import fleet_scenario
    from mrta.objectives import evaluator_for, parse_objective
    from mrta.solvers import route_search as rs

    problem = fleet_scenario(4, 200, 2)  # a first step of 20 cheapest insertions
    ev = evaluator_for(problem, euclidean_costs(problem), parse_objective("makespan"))
    arrays = rs.kernel_arrays(ev)
    n, m = problem.num_robots, problem.num_tasks
    unlimited, status = greedy.exact_insertion(ev, Budget(None))
    R, K = rs.to_arrays([[] for _ in range(n)], n, m)
    tasks = np.arange(m, dtype=np.int64)
    assert rs.insert_tasks(R, K, tasks, True, m, *arrays) == m
    assert unlimited == rs.from_arrays(R, K) and status == "feasible"

    monkeypatch.setattr(greedy, "CHEAPEST_SHARE", 0.0)
    quick, status = greedy.exact_insertion(ev, Budget(60.0))
    R, K = rs.to_arrays([[] for _ in range(n)], n, m)
    tasks = np.arange(m, dtype=np.int64)
    chunk = max(1, 200_000 // (m * max(1, m // n)))
    assert chunk < m
    rs.insert_tasks(R, K, tasks, True, chunk, *arrays)
    rs.insert_tasks(R, K, tasks, False, m, *arrays)
    assert quick == rs.from_arrays(R, K) and status == "feasible"  # chosen, not forced
    assert quick != unlimited and ev.feasible(quick)
