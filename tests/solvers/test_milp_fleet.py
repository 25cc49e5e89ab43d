"""The MILP on time objectives and heterogeneous fleets: proven optima equal brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import mrta
from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, NoSolutionError
from mrta.generate import fleet_scenario, paper_scenario
from mrta.objectives import CostEvaluator, evaluator_for
from mrta.problem import Problem, Robot, Task
from mrta.solvers.base import Budget, make_params
from mrta.solvers.milp import MILP, MILPParams
from mrta.solvers.milp_fleet import FleetModel, LabelColumns, RouteColumns, simple_bound

OBJECTIVES = [
    "makespan",
    "delivery",
    "distance",
    "distance=1,makespan=0.5",
    "distance=0.2,delivery=1",
    "makespan=1,delivery=0.1",
]
#: enumerate_max_tasks: 12 picks set partitioning, 0 the arc-flow model.
MODELS = {"partition": 12, "arc-flow": 0}


def brute_force(ev: CostEvaluator) -> tuple[tuple[float, float], list[list[int]]]:
    """The lexicographically best (value, distance) over every plan, and that plan."""
    n, m = ev.costs.num_robots, ev.costs.num_tasks
    best, best_routes = (math.inf, math.inf), [[] for _ in range(n)]
    for assign in itertools.product(range(n), repeat=m):
        groups = [[j for j in range(m) if assign[j] == i] for i in range(n)]
        for orders in itertools.product(*(itertools.permutations(g) for g in groups)):
            routes = [list(o) for o in orders]
            if ev.feasible(routes):
                key = ev.key(routes)
                if ev.better(key, best):
                    best, best_routes = key, routes
    return best, best_routes


def hetero(seed: int, n: int = 3, m: int = 5) -> Problem:
    """Different speeds, skills that restrict, one robot ready late, service times."""
    rng = np.random.default_rng(seed)
    skills = [("lift",), (), ("cold", "lift")]
    robots = [
        Robot(f"r{i}", tuple(rng.uniform(0, 10, 2)), float(rng.uniform(0.2, 1.0)),
              skills[i % 3], float(rng.uniform(0, 8)) if i == 1 else 0.0)
        for i in range(n)
    ]  # fmt: skip
    need = [(), ("lift",), (), ("cold",)]
    tasks = [
        Task(f"t{j}", tuple(rng.uniform(0, 10, 2)), tuple(rng.uniform(0, 10, 2)),
             need[j % 4], float(rng.uniform(0, 4)), float(rng.uniform(0, 4)))
        for j in range(m)
    ]  # fmt: skip
    return Problem(tuple(robots), tuple(tasks), f"hetero-{seed}")


def run(ev: CostEvaluator, budget: Budget | None = None, **params: object):  # type: ignore[no-untyped-def]
    """Solve with the MILP for ``ev``'s objective."""
    prm = make_params(MILPParams, params)
    return MILP().solve(ev.costs, prm, 0, budget or Budget(), ev)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("objective", OBJECTIVES)
@pytest.mark.parametrize("seed", range(3))
def test_equals_brute_force_on_heterogeneous_fleets(model: str, objective: str, seed: int) -> None:
    """Speeds, skills, ready times, services: the proven optimum is brute force's, tie-break too."""
    problem = hetero(seed)
    ev = evaluator_for(problem, euclidean_costs(problem), objective)
    (value, dist), _ = brute_force(ev)
    out = run(ev, enumerate_max_tasks=MODELS[model])
    assert out.status == "optimal"
    assert ev.feasible(out.routes)
    assert out.cost == pytest.approx(ev.value(out.routes))
    assert out.cost == pytest.approx(value, rel=1e-7)
    assert out.lower_bound is not None and out.lower_bound <= out.cost + 1e-9
    assert out.lower_bound == pytest.approx(value, rel=1e-5)
    if objective == "makespan":
        assert ev.components(out.routes)[0] == pytest.approx(dist, rel=1e-7)
    assert simple_bound(ev) <= value + 1e-9


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("objective", ["makespan", "delivery", "distance=1,makespan=1"])
def test_equals_brute_force_on_random_costs_with_impossible_moves(
    model: str, objective: str
) -> None:
    """Asymmetric random costs with a fifth of all moves impossible, uniform fleet."""
    rng = np.random.default_rng(7)
    for _ in range(3):
        S = rng.uniform(1, 10, (2, 5))
        T = rng.uniform(1, 10, (5, 5))
        S[rng.random(S.shape) < 0.2] = np.inf
        T[rng.random(T.shape) < 0.2] = np.inf
        costs = CostMatrices(S, T, rng.uniform(0.5, 2, 5))
        ev = CostEvaluator(costs, objective, speed=[0.5, 0.5])
        (value, _), _ = brute_force(ev)
        if not math.isfinite(value):
            with pytest.raises(NoSolutionError):
                run(ev, enumerate_max_tasks=MODELS[model])
            continue
        out = run(ev, enumerate_max_tasks=MODELS[model])
        assert out.status == "optimal"
        assert out.cost == pytest.approx(value, rel=1e-7)


def test_makespan_ties_go_to_the_shortest_plan() -> None:
    """One slow robot bounds the makespan; the others' tasks go where distance is least."""
    robots = (
        Robot("slow", (0.0, 0.0), 0.01, ("heavy",)),
        Robot("a", (10.0, 0.0), 1.0),
        Robot("b", (20.0, 0.0), 1.0),
    )
    tasks = (
        Task("big", (1.0, 0.0), (2.0, 0.0), ("heavy",)),
        Task("near-a", (11.0, 0.0), (11.0, 1.0)),
        Task("near-b", (21.0, 0.0), (21.0, 1.0)),
    )
    problem = Problem(robots, tasks)
    for model, limit in MODELS.items():
        result = mrta.solve(
            problem, "milp", objective="makespan", params={"enumerate_max_tasks": limit}
        )
        assert result.status == "optimal", model
        assert result.plan.routes == {"slow": ("big",), "a": ("near-a",), "b": ("near-b",)}, model
        assert result.evaluation.makespan == pytest.approx(200.0)


def test_time_limit_returns_incumbent_and_bound() -> None:
    """Stopped at once on the arc-flow model: the warm start comes back with a valid bound."""
    problem = paper_scenario(14, seed=2)
    ev = evaluator_for(problem, euclidean_costs(problem), "makespan")
    out = run(ev, Budget(0.05))
    assert out.status == "time_limit"
    assert ev.feasible(out.routes)
    assert out.lower_bound is not None and 0 < out.lower_bound < out.cost


def test_partition_bisection_stopped_keeps_its_bound() -> None:
    """The bisection's bound is a proven one when the clock stops it mid-way."""
    problem = paper_scenario(10, seed=4)
    ev = evaluator_for(problem, euclidean_costs(problem), "makespan")
    full = run(ev)
    assert full.status == "optimal"

    class Rounds(Budget):
        """Allows a fixed number of HiGHS runs."""

        def __init__(self, runs: int) -> None:
            super().__init__()
            self.left = runs

        def remaining(self) -> float:
            self.left -= 1
            return math.inf if self.left >= 0 else 0.0

        def exhausted(self) -> bool:
            return self.left < 0

    out = run(ev, Rounds(2))
    assert out.status == "time_limit"
    assert out.lower_bound is not None
    assert out.lower_bound <= full.cost + 1e-9 <= out.cost + 2e-9


def test_initial_plan_is_a_warm_start() -> None:
    """A given plan is used: with no time at all, it is what comes back."""
    problem = fleet_scenario(4, 9, seed=3)
    ev = evaluator_for(problem, euclidean_costs(problem), "delivery")
    allowed = problem.allowed()
    initial: list[list[int]] = [[] for _ in range(4)]
    for j in range(9):
        initial[int(np.flatnonzero(allowed[:, j])[-1])].append(j)
    out = MILP().solve(ev.costs, MILPParams(warm_start=False), 0, Budget(1e-9), ev, initial)
    assert out.status == "time_limit"
    assert sorted(map(sorted, out.routes)) == sorted(map(sorted, initial))


def test_presolve_on_never_claims_a_wrong_optimum() -> None:
    """With HiGHS' presolve on, 'optimal' still means the optimum (see milp_fleet._highs)."""
    problem = paper_scenario(10, seed=0)
    ev = evaluator_for(problem, euclidean_costs(problem), "delivery")
    reference = run(ev)
    on = run(ev, presolve=True)
    assert reference.status == "optimal"
    if on.status == "optimal":
        assert on.cost == pytest.approx(reference.cost, rel=1e-7)
    assert on.lower_bound is not None and on.lower_bound <= reference.cost + 1e-6


@pytest.mark.parametrize("seed", range(3))
def test_route_columns_are_the_best_orders(seed: int) -> None:
    """Each column's order is the best permutation of its subset for its robot."""
    problem = hetero(seed, m=4)
    ev = evaluator_for(problem, euclidean_costs(problem), "delivery")
    cols = RouteColumns(ev, 0.3, 1.0)
    for k in range(len(cols.cost)):
        i, u = int(cols.robot[k]), int(cols.subset[k])
        tasks = [j for j in range(4) if u >> j & 1]
        best = min(
            0.3 * ev.route_stats(i, p)[0] + ev.route_stats(i, p)[2]
            for p in itertools.permutations(tasks)
        )
        assert cols.cost[k] == pytest.approx(best)
        d, _, s = ev.route_stats(i, cols.route(k))
        assert 0.3 * d + s == pytest.approx(best)


def test_uniform_delivery_shares_task_arcs() -> None:
    """Delivery on a uniform fleet without skills needs no robot-indexed task arcs."""
    problem = paper_scenario(6, seed=1)
    costs = euclidean_costs(problem)
    assert not FleetModel(evaluator_for(problem, costs, "delivery")).indexed
    assert FleetModel(evaluator_for(problem, costs, "makespan")).indexed
    assert FleetModel(
        evaluator_for(fleet_scenario(3, 4, 0), euclidean_costs(fleet_scenario(3, 4, 0)), "delivery")
    ).indexed


def test_bad_enumerate_max_tasks_is_an_input_error() -> None:
    """The parameter is range-checked with a one-line message."""
    with pytest.raises(InputError, match="enumerate_max_tasks"):
        make_params(MILPParams, {"enumerate_max_tasks": "40"})


def test_fleet_scenario_is_seeded_and_feasible() -> None:
    """Same seed, same fleet; every task has some robot with its skills."""
    a, b = fleet_scenario(4, 9, seed=5), fleet_scenario(4, 9, seed=5)
    assert a == b
    assert a != fleet_scenario(4, 9, seed=6)
    assert a.allowed().any(axis=0).all()
    assert len({r.speed for r in a.robots}) > 1
    assert all(t.pickup_service > 0 for t in a.tasks)
    with pytest.raises(InputError, match="speeds"):
        fleet_scenario(2, 2, 0, speeds=(0.0, 1.0))


def test_too_large_a_time_model_is_a_clear_error() -> None:
    """500 tasks x 20 robots on makespan: refused before any memory is spent."""
    problem = mrta.random_scenario(20, 500, 100.0, 100.0, 0)
    with pytest.raises(InputError, match="arc variables"):
        mrta.solve(problem, "milp", objective="makespan", time_limit=5)


@pytest.mark.parametrize("seed", range(2))
def test_label_columns_are_the_pareto_orders(seed: int) -> None:
    """Per robot and subset: exactly the non-dominated (distance, delivery) orders."""
    problem = hetero(seed, m=4)
    ev = evaluator_for(problem, euclidean_costs(problem), "delivery")
    cols = LabelColumns(ev)
    found: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for k in range(len(cols.robot)):
        i, u = int(cols.robot[k]), int(cols.subset[k])
        d, finish, q = ev.route_stats(i, cols.route(k))
        assert (d, q, finish) == pytest.approx((cols.distance[k], cols.delivery[k], cols.finish[k]))
        found.setdefault((i, u), []).append((d, q))
    for i in range(problem.num_robots):
        for u in range(1, 16):
            tasks = [j for j in range(4) if u >> j & 1]
            if not problem.allowed()[i, tasks].all():
                assert (i, u) not in found
                continue
            stats = [ev.route_stats(i, p) for p in itertools.permutations(tasks)]
            front = [
                (d, q)
                for d, _, q in stats
                if not any(d2 <= d and q2 <= q and (d2, q2) != (d, q) for d2, _, q2 in stats)
            ]
            got = [v for pair in sorted(found[(i, u)]) for v in pair]
            assert got == pytest.approx([v for pair in sorted(set(front)) for v in pair])
