"""Tests of plans and their evaluation."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import brute_force_optimum, cost_from_coordinates
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta.costs import euclidean_costs
from mrta.errors import InputError
from mrta.generate import random_scenario
from mrta.plan import Plan, check_plan, evaluate, plan_from_dict, read_plan
from mrta.problem import Problem, Robot, Task
from mrta.result import solve


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 4),
    m=st.integers(0, 9),
    seed=st.integers(0, 2**31),
)
def test_evaluation_equals_brute_force_recomputation(n: int, m: int, seed: int) -> None:
    """Total and per-robot distances equal a point-by-point recomputation."""
    problem = random_scenario(n, m, 20.0, 10.0, seed)
    rng = np.random.default_rng(seed)
    owner = rng.integers(0, n, size=m)
    order = rng.permutation(m)
    routes = [[int(j) for j in order if owner[j] == i] for i in range(n)]
    e = evaluate(problem, Plan.from_indices(problem, routes))
    per_robot = cost_from_coordinates(
        problem.starts(), problem.pickups(), problem.dropoffs(), routes
    )
    assert e.total_distance == pytest.approx(sum(per_robot))
    for robot, d in zip(problem.robots, per_robot, strict=True):
        assert e.robots[robot.id].distance == pytest.approx(d)
        assert e.robots[robot.id].time == pytest.approx(d / robot.speed)
    assert e.makespan == pytest.approx(
        max(d / r.speed for r, d in zip(problem.robots, per_robot, strict=True))
    )


def test_known_optimum_by_brute_force() -> None:
    """On a hand-made case the plan evaluation calls optimal is the brute-force optimum.

    Two robots at the ends of a line, four tasks each near one end: the
    optimum gives each robot the two tasks on its side, nearest first.
    """
    problem = Problem(
        (Robot("west", (0.0, 0.0)), Robot("east", (10.0, 0.0))),
        (
            Task("a", (1.0, 0.0), (2.0, 0.0)),
            Task("b", (3.0, 0.0), (4.0, 0.0)),
            Task("c", (9.0, 0.0), (8.0, 0.0)),
            Task("d", (7.0, 0.0), (6.0, 0.0)),
        ),
    )
    expected = Plan({"west": ["a", "b"], "east": ["c", "d"]})
    claimed = evaluate(problem, expected).total_distance
    assert claimed == pytest.approx(8.0)
    costs = euclidean_costs(problem)
    # Every plan: each task to a robot, each robot's tasks in every order.
    tasks = [t.id for t in problem.tasks]
    cheapest = np.inf
    for owners in itertools.product(range(2), repeat=4):
        groups = [[t for t, o in zip(tasks, owners, strict=True) if o == i] for i in range(2)]
        for p0 in itertools.permutations(groups[0]):
            for p1 in itertools.permutations(groups[1]):
                plan = Plan({"west": p0, "east": p1})
                cheapest = min(cheapest, evaluate(problem, plan, costs).total_distance)
    assert cheapest == pytest.approx(claimed)
    assert brute_force_optimum(costs)[0] == pytest.approx(claimed)


@pytest.mark.parametrize(
    ("routes", "words"),
    [
        ({"r0": ["t0", "t1", "t2", "t3"]}, "misses task(s) 't4'"),
        ({"r0": ["t0", "t1", "t2", "t3", "t4", "t0"]}, "task 't0' is done twice"),
        ({"r0": ["t0", "t1", "t2", "t3", "t4"], "rX": []}, "unknown robot 'rX'"),
        ({"r0": ["t0", "t1", "t2", "t3", "t4", "t9"]}, "unknown task 't9'"),
    ],
)
def test_invalid_plans_rejected(paper5: Problem, routes: dict[str, list[str]], words: str) -> None:
    """A plan that misses, repeats or invents a task or robot is rejected."""
    with pytest.raises(InputError) as info:
        evaluate(paper5, Plan(routes))
    assert words in str(info.value)


def test_plan_shape_errors() -> None:
    """Malformed plan JSON is rejected clearly."""
    with pytest.raises(InputError, match="missing field 'routes'"):
        plan_from_dict({"total_distance": 3})
    with pytest.raises(InputError, match="list of task ids"):
        Plan({"r0": "t0"})
    with pytest.raises(InputError, match="not a string"):
        Plan({"r0": [3]})


def test_plan_json_round_trip(tmp_path: Path, paper5: Problem) -> None:
    """solve -> write -> read gives the same plan, with the documented fields."""
    result = solve(paper5, "aco-paper", seed=3, params={"iterations": 5})
    result.write(paper5, tmp_path / "plan.json")
    data = json.loads((tmp_path / "plan.json").read_text())
    for key in (
        "instance",
        "solver",
        "seed",
        "routes",
        "total_distance",
        "robots",
        "makespan",
        "runtime_s",
    ):
        assert key in data
    assert set(data["routes"]) == {"r0", "r1", "r2"}
    assert data["total_distance"] == pytest.approx(result.cost)
    plan = read_plan(tmp_path / "plan.json")
    assert plan.routes == result.plan.routes
    check_plan(paper5, plan)


def test_plan_with_impossible_leg_is_rejected() -> None:
    """A plan that uses an infinite-cost move is invalid, naming robot and leg."""
    from mrta.costs import CostMatrices

    problem = random_scenario(1, 2, 10.0, 10.0, 0)
    c = euclidean_costs(problem)
    T = np.array(c.T)
    T[0, 1] = np.inf
    costs = CostMatrices(c.S, T, c.L, metric="geodesic")
    with pytest.raises(
        InputError,
        match=r"robot 'r0' cannot drive from the drop-off of 't0' "
        r"to the pickup of 't1' \(geodesic\)",
    ):
        evaluate(problem, Plan({"r0": ["t0", "t1"]}), costs)
    assert np.isfinite(evaluate(problem, Plan({"r0": ["t1", "t0"]}), costs).total_distance)


def test_negative_seed_rejected() -> None:
    """Seeds must be integers >= 0, in the API as in the CLI."""
    problem = random_scenario(1, 2, 10.0, 10.0, 0)
    with pytest.raises(InputError, match="seed must be an integer >= 0, got -1"):
        solve(problem, "greedy", seed=-1)
    with pytest.raises(InputError, match="seed must be an integer >= 0"):
        random_scenario(1, 2, 10.0, 10.0, -3)
