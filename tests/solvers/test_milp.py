"""The exact MILP: optimal against brute force, honest at time limits, safe with inf costs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_valid_routes, brute_force_optimum, random_costs

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, NoSolutionError, UnreachableError
from mrta.generate import paper_scenario, random_scenario
from mrta.result import solve
from mrta.solvers.base import Budget, make_params
from mrta.solvers.milp import MILP, MILPParams, repair


class StopAfter(Budget):
    """A budget that allows ``rounds`` cut rounds, then runs out (or asks to stop).

    The solver asks :meth:`remaining` once before each round; HiGHS' interrupt
    callback asks :meth:`exhausted`, which does not count.
    """

    def __init__(self, rounds: int, *, interrupt: bool = False) -> None:
        super().__init__()
        self.left = rounds
        self.interrupt = interrupt

    def remaining(self) -> float:
        """Unlimited for the first ``rounds`` checks, then nothing."""
        self.left -= 1
        if self.left >= 0:
            return math.inf
        if self.interrupt:
            self.stop_requested = True
        return 0.0

    def exhausted(self) -> bool:
        """True once the allowed rounds are used up."""
        return self.left < 0


def run(costs: CostMatrices, budget: Budget | None = None, **params: object):  # type: ignore[no-untyped-def]
    """Solve ``costs`` with the MILP."""
    return MILP().solve(costs, make_params(MILPParams, params), 0, budget or Budget())


CASES = [(1, 1), (1, 4), (2, 5), (3, 6), (4, 3), (5, 2), (4, 5), (2, 6)]


@pytest.mark.parametrize(("n", "m"), CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_equals_brute_force_on_random_costs(n: int, m: int, seed: int) -> None:
    """Asymmetric random costs: the proven optimum is the brute-force optimum."""
    costs = random_costs(np.random.default_rng(1000 * n + 10 * m + seed), n, m)
    best, _ = brute_force_optimum(costs)
    out = run(costs)
    assert out.status == "optimal"
    assert_valid_routes(costs, out.routes)
    assert out.cost == pytest.approx(best, rel=1e-9)
    assert out.cost == pytest.approx(costs.total_cost(out.routes))
    assert out.lower_bound is not None and out.lower_bound <= out.cost + 1e-9
    assert out.lower_bound == pytest.approx(best, rel=1e-5)


@pytest.mark.parametrize(("n", "m", "seed"), [(3, 7, 4), (2, 7, 5), (4, 6, 6)])
def test_equals_brute_force_on_points(n: int, m: int, seed: int) -> None:
    """Points in a plane, including m = 7: the MILP's cost is the brute-force optimum."""
    costs = euclidean_costs(random_scenario(n, m, 10.0, 15.0, seed))
    best, _ = brute_force_optimum(costs)
    out = run(costs)
    assert out.status == "optimal"
    assert out.cost == pytest.approx(best, rel=1e-9)


def test_idle_robots_when_it_pays() -> None:
    """Robots far away stay idle; the optimum may leave most robots without a task."""
    S = np.array([[1.0, 1.0, 1.0], [50.0, 50.0, 50.0], [60.0, 60.0, 60.0]])
    T = np.ones((3, 3))
    out = run(CostMatrices(S, T, np.zeros(3)))
    assert out.routes[1] == [] and out.routes[2] == []
    assert out.cost == pytest.approx(3.0)
    assert out.status == "optimal"


def test_infinite_costs_are_never_used() -> None:
    """With a third of all moves impossible the plan uses none and is still optimal."""
    for seed in range(4):
        costs = random_costs(np.random.default_rng(seed), 3, 6, inf_fraction=0.35)
        best, _ = brute_force_optimum(costs)
        out = run(costs)
        assert_valid_routes(costs, out.routes)
        assert math.isfinite(out.cost)
        assert out.cost == pytest.approx(best, rel=1e-9)


def test_unreachable_task_is_a_clear_error() -> None:
    """A task that no robot or task can move to raises UnreachableError naming it."""
    S = np.array([[1.0, np.inf]])
    T = np.array([[0.0, np.inf], [1.0, 0.0]])
    with pytest.raises(UnreachableError, match="task index 1 cannot be reached"):
        run(CostMatrices(S, T, np.ones(2)))
    # Tasks 1 and 2 reach each other, but nothing reaches them from a robot.
    S = np.array([[1.0, np.inf, np.inf]])
    T = np.array([[0, np.inf, np.inf], [np.inf, 0, 1], [np.inf, 1, 0]])
    with pytest.raises(UnreachableError, match="from any robot start"):
        run(CostMatrices(S, T, np.ones(3)))


def test_infeasible_instance_is_a_clear_error() -> None:
    """One robot, two tasks, no move between them: no plan exists."""
    S = np.array([[1.0, 1.0]])
    T = np.array([[0.0, np.inf], [np.inf, 0.0]])
    with pytest.raises(NoSolutionError, match="infeasible"):
        run(CostMatrices(S, T, np.ones(2)))


def test_zero_tasks() -> None:
    """No task: every robot idle, proven optimal at cost 0."""
    out = run(CostMatrices(np.zeros((2, 0)), np.zeros((0, 0)), np.zeros(0)))
    assert out.routes == [[], []]
    assert out.status == "optimal" and out.cost == 0.0 and out.lower_bound == 0.0


def test_stop_between_rounds_returns_repaired_plan_and_gap() -> None:
    """Out of time after round 1 (with subtours): a valid plan, its cost, the bound."""
    costs = random_costs(np.random.default_rng(0), 3, 30)
    out = run(costs, StopAfter(1), warm_start=False)
    assert out.status == "time_limit"
    assert out.num_iterations == 1
    assert_valid_routes(costs, out.routes)
    assert out.cost == pytest.approx(costs.total_cost(out.routes))
    optimum = run(costs).cost
    assert out.lower_bound is not None
    assert out.lower_bound <= optimum + 1e-9 <= out.cost + 2e-9
    assert out.lower_bound < out.cost  # round 1 had subtours: not proven


def test_interrupt_between_rounds() -> None:
    """A stop request ends the solve with status 'interrupted' and a valid plan."""
    costs = random_costs(np.random.default_rng(1), 3, 30)
    out = run(costs, StopAfter(1, interrupt=True), warm_start=False)
    assert out.status == "interrupted"
    assert_valid_routes(costs, out.routes)


def test_max_rounds_gives_feasible_with_bound() -> None:
    """Running out of cut rounds returns status 'feasible' and a lower bound."""
    costs = random_costs(np.random.default_rng(2), 3, 30)
    out = run(costs, max_rounds=1, warm_start=False)
    assert out.status == "feasible"
    assert_valid_routes(costs, out.routes)
    assert out.lower_bound is not None and out.lower_bound < out.cost


def test_real_time_limit_reports_gap() -> None:
    """A 400-task instance and a 0.3 s limit: a valid plan, 'time_limit', a positive gap."""
    problem = random_scenario(20, 400, 100.0, 100.0, 3)
    result = solve(problem, "milp", time_limit=0.3)
    assert result.status == "time_limit"
    assert result.gap is not None and 0.0 < result.gap < 0.5
    costs = euclidean_costs(problem)
    assert_valid_routes(costs, result.plan.to_indices(problem))


def test_no_incumbent_at_time_out_raises() -> None:
    """Out of time before any plan (no warm start): NoSolutionError, not a crash."""
    costs = random_costs(np.random.default_rng(3), 3, 10)
    with pytest.raises(NoSolutionError, match="before any plan was found"):
        run(costs, StopAfter(0), warm_start=False)


def test_warm_start_plan_survives_zero_budget() -> None:
    """Out of time at once, the warm-start plan comes back with the trivial bound."""
    costs = random_costs(np.random.default_rng(3), 3, 10)
    out = run(costs, StopAfter(0))
    assert out.status == "time_limit"
    assert out.num_iterations == 0
    assert_valid_routes(costs, out.routes)
    assert out.lower_bound is not None and out.lower_bound <= out.cost


def test_repair_splices_cycles_into_routes() -> None:
    """Two cycles are spliced into the routes at finite cost, keeping every task once."""
    costs = random_costs(np.random.default_rng(4), 2, 7)
    routes = [[0, 1], []]
    assert repair(costs, routes, [[2, 3, 4], [5, 6]])
    assert_valid_routes(costs, routes)
    # With every move into the cycle from outside impossible, repair reports failure.
    T = np.array(costs.T)
    T[:, [2, 3]] = np.inf
    T[3, 2] = T[2, 3] = 1.0
    S = np.array(costs.S)
    S[:, [2, 3]] = np.inf
    blocked = CostMatrices(S, T, costs.L)
    assert not repair(blocked, [[0, 1], []], [[2, 3]])


def test_paper_instance_matches_problem_api() -> None:
    """Through mrta.solve: proven optimal, zero gap, cost recomputed from the plan."""
    problem = paper_scenario(12, seed=2)
    result = solve(problem, "milp")
    assert result.status == "optimal"
    assert result.gap is not None and result.gap < 1e-6
    heuristic = solve(problem, "aco-paper", seed=1, params={"ants": 5, "iterations": 5})
    assert result.cost <= heuristic.cost + 1e-9


def test_bad_parameters() -> None:
    """Negative gaps or threads are rejected with the parameter's name."""
    with pytest.raises(InputError, match="'mip_rel_gap'"):
        MILPParams(mip_rel_gap=-1.0)
    with pytest.raises(InputError, match="'threads'"):
        MILPParams(threads=-2)
    with pytest.raises(InputError, match="'max_rounds'"):
        MILPParams(max_rounds=0)


def test_loose_gap_is_not_called_optimal() -> None:
    """With a loose mip_rel_gap the plan is 'feasible' with its gap, not 'optimal'."""
    costs = euclidean_costs(random_scenario(5, 40, 100.0, 100.0, 3))
    out = run(costs, mip_rel_gap=0.5)
    assert out.lower_bound is not None
    assert out.cost - out.lower_bound > 0.01 * out.cost  # HiGHS stopped early, as asked
    assert out.status == "feasible"
    exact = run(costs)
    assert exact.status == "optimal"
    assert exact.lower_bound == pytest.approx(exact.cost, rel=1e-6)
