"""The random-key PSO: encoding, valid plans, seeding, budgets and infinite costs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_valid_routes, brute_force_optimum, random_costs

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, NoSolutionError
from mrta.generate import paper_scenario
from mrta.solvers.base import Budget
from mrta.solvers.pso import PSO, PSOParams, decode, encode, routes_of, swarm_costs

QUICK = PSOParams(particles=12, iterations=30)


def test_decode_by_integer_then_fractional_part() -> None:
    """Integer part picks the robot, fraction the order; encode inverts decode."""
    keys = np.array([[2.9, 0.5, 2.1, 0.25, 1.0]])
    order, robot = decode(keys, 3)
    assert routes_of(order[0], robot[0], 3) == [[3, 1], [4], [2, 0]]
    routes = [[3, 1], [], [4, 2, 0]]
    order, robot = decode(encode(routes, 5)[None, :], 3)
    assert routes_of(order[0], robot[0], 3) == routes


def test_swarm_costs_match_total_cost() -> None:
    """Vectorised costs of many particles equal the plan costs recomputed one by one."""
    rng = np.random.default_rng(0)
    costs = random_costs(rng, 4, 9)
    keys = rng.random((25, 9)) * 4
    order, robot = decode(keys, 4)
    got = swarm_costs(costs, order, robot)
    want = [costs.total_cost(routes_of(order[p], robot[p], 4)) for p in range(25)]
    assert got == pytest.approx(want)


def test_valid_plan_history_and_determinism() -> None:
    """A valid plan, a non-increasing history, and one seed giving one plan."""
    costs = euclidean_costs(paper_scenario(15, seed=3))
    a = PSO().solve(costs, QUICK, 5, Budget())
    b = PSO().solve(costs, QUICK, 5, Budget())
    c = PSO().solve(costs, QUICK, 6, Budget())
    assert_valid_routes(costs, a.routes)
    assert a.routes == b.routes and a.cost == b.cost
    assert a.cost == pytest.approx(costs.total_cost(a.routes))
    assert len(a.history) == QUICK.iterations
    assert all(y <= x for x, y in zip(a.history, a.history[1:], strict=False))
    assert a.history[-1] == pytest.approx(a.cost)
    assert c.history != a.history  # another seed, another search


def test_reaches_optimum_on_tiny_instance() -> None:
    """On 4 tasks a modest swarm finds the brute-force optimum."""
    costs = random_costs(np.random.default_rng(7), 2, 4)
    best, _ = brute_force_optimum(costs)
    out = PSO().solve(costs, PSOParams(particles=30, iterations=60), 0, Budget())
    assert out.cost == pytest.approx(best)


def test_greedy_start_is_never_worse_than_greedy() -> None:
    """With greedy_start the swarm starts from the greedy plan, so ends no worse."""
    from mrta.solvers.greedy import cheapest_insertion

    costs = euclidean_costs(paper_scenario(20, seed=1))
    greedy = costs.total_cost(cheapest_insertion(costs) or [])
    out = PSO().solve(costs, PSOParams(particles=8, iterations=5, greedy_start=True), 0, Budget())
    assert out.cost <= greedy + 1e-9


def test_infinite_costs_are_never_used() -> None:
    """Most moves impossible: random keys all fail, the greedy particle keeps it finite."""
    for seed in (0, 2, 3):  # instances on which greedy insertion does not get stuck
        costs = random_costs(np.random.default_rng(seed), 3, 12, inf_fraction=0.6)
        keys = np.random.default_rng(seed).random((QUICK.particles, 12)) * 3
        assert not np.isfinite(swarm_costs(costs, *decode(keys, 3))).any()
        out = PSO().solve(costs, QUICK, seed, Budget())
        assert math.isfinite(out.cost)
        assert_valid_routes(costs, out.routes)


def test_no_finite_plan_raises() -> None:
    """One robot, two tasks that cannot follow each other: NoSolutionError."""
    costs = CostMatrices(np.ones((1, 2)), np.full((2, 2), np.inf), np.ones(2))
    with pytest.raises(NoSolutionError, match="pso"):
        PSO().solve(costs, QUICK, 0, Budget())


def test_budget_stops_the_swarm() -> None:
    """A stop request before the first iteration returns the initial best, 'interrupted'."""
    costs = euclidean_costs(paper_scenario(10, seed=0))
    budget = Budget()
    budget.request_stop()
    out = PSO().solve(costs, QUICK, 0, budget)
    assert out.status == "interrupted" and out.num_iterations == 0
    assert_valid_routes(costs, out.routes)


def test_zero_tasks_and_bad_parameters() -> None:
    """No task gives empty routes; bad parameters name themselves."""
    out = PSO().solve(
        CostMatrices(np.zeros((2, 0)), np.zeros((0, 0)), np.zeros(0)), QUICK, 0, Budget()
    )
    assert out.routes == [[], []] and out.cost == 0.0
    with pytest.raises(InputError, match="'particles'"):
        PSOParams(particles=0)
    with pytest.raises(InputError, match="'velocity_clamp'"):
        PSOParams(velocity_clamp=0.0)
