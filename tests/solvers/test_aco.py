"""Tests of the default solver ``aco`` (bi-layer MAX-MIN ant colony)."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta.cli import main
from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, NoSolutionError
from mrta.generate import paper_scenario, random_scenario
from mrta.problem import write_instance
from mrta.result import solve
from mrta.solvers import DEFAULT_SOLVER, SOLVERS, Budget, make_params
from mrta.solvers.aco import ACO, ACOParams, warm_up

MakeCosts = Callable[..., CostMatrices]


def _run(costs: CostMatrices, seed: int = 0, budget: Budget | None = None, **params: object):
    return ACO().solve(costs, make_params(ACOParams, params), seed, budget or Budget(None))


def _check_routes(costs: CostMatrices, routes: list[list[int]]) -> None:
    assert len(routes) == costs.num_robots
    assert sorted(j for r in routes for j in r) == list(range(costs.num_tasks))


def test_aco_is_what_solve_uses_by_default() -> None:
    """``mrta.solve`` without a solver name runs the registered ``aco``."""
    assert SOLVERS[DEFAULT_SOLVER] is ACO
    result = solve(paper_scenario(4, 0), seed=0, params={"iterations": 5})
    assert result.solver == "aco"
    assert result.params["iterations"] == 5


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 4),
    m=st.integers(0, 25),
    seed=st.integers(0, 2**31 - 1),
)
def test_returns_valid_plans_on_random_instances(n: int, m: int, seed: int) -> None:
    """Every task exactly once, reported cost == recomputed cost, for any size and seed."""
    rng = np.random.default_rng(seed)
    costs = CostMatrices(rng.random((n, m)) * 9, rng.random((m, m)) * 9, rng.random(m))
    out = _run(costs, seed, iterations=4, ants=3)
    _check_routes(costs, out.routes)
    assert out.cost == pytest.approx(costs.total_cost(out.routes))
    assert out.history == sorted(out.history, reverse=True)


@pytest.mark.parametrize("seed", range(4))
def test_reaches_the_brute_force_optimum_on_small_instances(
    brute_force: Callable[[CostMatrices], float], make_costs: MakeCosts, seed: int
) -> None:
    """Default settings find the exact optimum for m <= 8 (paper scenario and random)."""
    for costs in (
        euclidean_costs(paper_scenario(6 + seed % 3, seed)),
        euclidean_costs(random_scenario(2 + seed % 3, 8, 50, 50, seed)),
        make_costs(3, 8, seed),
    ):
        out = ACO().solve(costs, ACOParams(), seed, Budget(None))
        assert out.cost == pytest.approx(brute_force(costs), abs=1e-9)


def test_same_seed_same_plan_when_run_by_iterations() -> None:
    """Stopped by iterations (no time limit), a seed fixes the plan and its history."""
    costs = euclidean_costs(random_scenario(4, 60, 100, 100, 2))
    a = _run(costs, 11, iterations=15, patience=0)
    b = _run(costs, 11, iterations=15, patience=0)
    assert a.routes == b.routes
    assert a.history == b.history
    assert a.num_iterations == 15


def test_honours_the_time_limit() -> None:
    """A 0.3 s limit on 300 tasks ends the solve by the clock, with a valid plan.

    How closely the limit is held is measured in ``benchmarks/aco_speed.py``.
    """
    warm_up()
    problem = random_scenario(10, 300, 100, 100, 0)
    params = {"patience": 0, "iterations": 10**6}
    result = solve(problem, "aco", seed=0, time_limit=0.3, params=params)
    assert result.status == "time_limit"
    assert result.num_iterations < 10**6
    assert sorted(t for r in result.plan.routes.values() for t in r) == sorted(
        t.id for t in problem.tasks
    )


def test_stop_request_ends_the_solve_with_the_best_so_far() -> None:
    """Budget.request_stop (what Ctrl-C does) ends a long solve promptly, status interrupted."""
    warm_up()
    costs = euclidean_costs(random_scenario(20, 500, 100, 100, 1))
    budget = Budget(None)
    timer = threading.Timer(0.3, budget.request_stop)
    timer.start()
    out = _run(costs, 0, budget, iterations=100000, patience=0)
    timer.join()
    assert out.status == "interrupted"
    assert out.num_iterations < 100000  # how promptly it stops: benchmarks/aco_speed.py
    _check_routes(costs, out.routes)


def test_never_uses_impossible_moves(make_costs: MakeCosts) -> None:
    """With many infinite entries the plan still has a finite cost."""
    for seed in range(4):
        costs = make_costs(3, 20, seed, inf_fraction=0.5)
        out = _run(costs, seed, iterations=30)
        _check_routes(costs, out.routes)
        assert np.isfinite(out.cost)
        assert out.cost == pytest.approx(costs.total_cost(out.routes))


def test_robot_that_cannot_reach_some_tasks_never_gets_them() -> None:
    """Tasks walled off from robot 0 (and from robot 1's tasks) go to robot 1 only."""
    problem = random_scenario(2, 12, 10, 10, 4)
    base = euclidean_costs(problem)
    S, T = np.array(base.S), np.array(base.T)
    walled = np.arange(6)
    S[0, walled] = np.inf
    T[np.ix_(np.arange(6, 12), walled)] = np.inf
    costs = CostMatrices(S, T, base.L)
    out = _run(costs, 0, iterations=40)
    assert set(walled.tolist()) <= set(out.routes[1])
    assert np.isfinite(out.cost)


def test_no_plan_without_impossible_moves_raises() -> None:
    """If every plan needs an infinite move, the solver says so instead of returning one."""
    S = np.array([[1.0, np.inf]])
    T = np.array([[0.0, np.inf], [np.inf, 0.0]])
    costs = CostMatrices(S, T, np.ones(2))
    with pytest.raises(NoSolutionError, match="impossible"):
        _run(costs, 0, iterations=3)


def test_no_tasks_gives_empty_routes() -> None:
    """Zero tasks: every robot idle, cost 0, proven optimal."""
    costs = CostMatrices(np.zeros((3, 0)), np.zeros((0, 0)), np.zeros(0))
    out = _run(costs)
    assert out.routes == [[], [], []]
    assert out.status == "optimal"


@pytest.mark.parametrize(
    "name, value",
    [("ants", 0), ("rho", 1.0), ("tau_ratio", 0.0), ("q0", 1.5), ("candidates", 0), ("ants", 2.5)],
)
def test_bad_parameters_are_rejected(name: str, value: object) -> None:
    """Out-of-range parameters raise InputError naming the parameter."""
    with pytest.raises(InputError, match=name):
        make_params(ACOParams, {name: value})


def test_ctrl_c_in_cli_solve_prints_and_saves_the_best_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A SIGINT during ``mrta solve`` (aco, no time limit) ends it with the plan written."""
    warm_up()  # so that the signal comes while the colony runs
    instance = tmp_path / "big.json"
    write_instance(random_scenario(20, 400, 100, 100, 3), instance)
    out = tmp_path / "plan.json"
    default = signal.getsignal(signal.SIGINT)

    def interrupt() -> None:  # once the CLI's handler is in place, and the colony runs
        for _ in range(2000):
            if signal.getsignal(signal.SIGINT) is not default:
                break
            time.sleep(0.005)
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=interrupt)
    thread.start()
    code = main(["solve", str(instance), "--param", "patience=0", "--out", str(out)])
    thread.join()
    assert code == 0
    captured = capsys.readouterr()
    assert "interrupted" in captured.out
    assert "stopping, keeping the best plan" in captured.err
    plan = json.loads(out.read_text())
    assert plan["solver"] == "aco"
    assert sum(len(r) for r in plan["routes"].values()) == 400


def test_focused_ants_give_valid_plans_and_improve() -> None:
    """With focus on (as above FOCUS_ABOVE_TASKS tasks), plans stay valid and get no worse."""
    costs = euclidean_costs(random_scenario(4, 120, 100, 100, 3))
    out = _run(costs, 0, iterations=15, focus=10, patience=0)
    _check_routes(costs, out.routes)
    assert out.cost == pytest.approx(costs.total_cost(out.routes))
    assert out.history == sorted(out.history, reverse=True)
    assert out.num_iterations == 15


def test_a_focused_ant_without_free_steps_rebuilds_the_best_plan() -> None:
    """An ant that chooses no step itself follows the best plan exactly."""
    from mrta.solvers import aco, aco_ants

    costs = euclidean_costs(random_scenario(3, 40, 100, 100, 1))
    col = aco._Colony(costs, ACOParams(), 0, Budget(None))
    tour, cost = col._ants(1)
    col._offer(tour, cost)
    m, n = col.m, col.n
    u = np.random.default_rng(0).random((1, m, 3))
    u[:, :, 2] = 0.5  # every step >= p_free: follow the best plan
    order = np.empty((1, m), dtype=np.int64)
    counts = np.empty((1, n), dtype=np.int64)
    aco_ants.construct(
        col.C, m, n, col.cand, col.eta, col.tau_assign, col.tau_seq, col.tau_rest,
        2.0, 0.0, col.best_succ, 0.1, u, order, counts,
    )  # fmt: skip
    col.state.set_order(order[0], counts[0])
    ant = col.state.routes()
    col.state.set_tour(col.best_tour)
    assert ant == col.state.routes()
