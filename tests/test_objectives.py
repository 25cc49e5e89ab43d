"""Objectives and the cost evaluator, checked against brute force on tiny instances."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import mrta
from mrta.costs import euclidean_costs
from mrta.errors import InputError
from mrta.objectives import CostEvaluator, Objective, evaluator_for, parse_objective
from mrta.problem import Problem, Robot, Task


def _hetero(seed: int, n: int = 3, m: int = 6) -> Problem:
    """Robots of different speeds and skills, tasks with service times."""
    rng = np.random.default_rng(seed)
    skills = [("lift",), (), ("lift", "cold")]
    robots = [
        Robot(f"r{i}", tuple(rng.uniform(0, 10, 2)), float(rng.uniform(0.2, 1.0)),
              skills[i % 3], float(rng.uniform(0, 5) if i == 1 else 0.0))
        for i in range(n)
    ]  # fmt: skip
    need = [(), ("lift",), ("cold",), ()]
    tasks = [
        Task(f"t{j}", tuple(rng.uniform(0, 10, 2)), tuple(rng.uniform(0, 10, 2)),
             need[j % 4], float(rng.uniform(0, 3)), float(rng.uniform(0, 3)))
        for j in range(m)
    ]  # fmt: skip
    return Problem(tuple(robots), tuple(tasks), f"hetero-{seed}")


def _plans(n: int, m: int):  # type: ignore[no-untyped-def]
    """Every plan: each task to a robot, each robot's tasks in every order."""
    for assign in itertools.product(range(n), repeat=m):
        groups = [[j for j in range(m) if assign[j] == i] for i in range(n)]
        for orders in itertools.product(*(itertools.permutations(g) for g in groups)):
            yield [list(o) for o in orders]


def _slow_times(problem: Problem, routes: list[list[int]]) -> tuple[float, float, float]:
    """Distance, makespan, delivery sum straight from the definitions (no evaluator)."""
    dist = mk = total = 0.0
    for robot, route in zip(problem.robots, routes, strict=True):
        t, pos = robot.ready, robot.start
        for j in route:
            task = problem.tasks[j]
            leg = math.dist(pos, task.pickup)
            loaded = math.dist(task.pickup, task.dropoff)
            dist += leg + loaded
            t += leg / robot.speed + task.pickup_service + loaded / robot.speed
            t += task.dropoff_service
            total += t
            pos = task.dropoff
        if route:
            mk = max(mk, t)
    return dist, mk, total


def _brute(problem: Problem, objective: str) -> tuple[float, float]:
    ev = evaluator_for(problem, euclidean_costs(problem), objective)
    best = (math.inf, math.inf)
    for routes in _plans(problem.num_robots, problem.num_tasks):
        if ev.feasible(routes):
            key = ev.key(routes)
            if ev.better(key, best):
                best = key
    return best


def test_parse_objective_names_weights_and_errors() -> None:
    assert parse_objective("makespan") == Objective({"makespan": 1.0})
    assert parse_objective(None).name == "distance"
    weighted = parse_objective("distance=1, makespan=0.5")
    assert weighted.weights == {"distance": 1.0, "makespan": 0.5}
    assert weighted.name == "distance=1,makespan=0.5"
    assert parse_objective({"delivery": 3}).weights == {"delivery": 1.0}
    for bad, words in (
        ("speed", "unknown objective 'speed'"),
        ("distance=x", "is not a number"),
        ("distance=-1", ">= 0"),
        ("distance=0", "at least one weight"),
        ("distance=1,distance=2", "given twice"),
        ("makespan=nan", ">= 0"),
        ("", "empty"),
    ):
        with pytest.raises(InputError, match=words):
            parse_objective(bad)


@pytest.mark.parametrize("seed", range(3))
def test_evaluator_matches_the_definitions(seed: int) -> None:
    problem = _hetero(seed)
    ev = evaluator_for(problem, euclidean_costs(problem), "distance=1,makespan=2,delivery=0.5")
    rng = np.random.default_rng(seed)
    for _ in range(20):
        assign = rng.integers(0, problem.num_robots, problem.num_tasks)
        routes = [rng.permutation(np.flatnonzero(assign == i)).tolist() for i in range(3)]
        d, mk, s = _slow_times(problem, routes)
        assert ev.components(routes) == pytest.approx((d, mk, s))
        assert ev.value(routes) == pytest.approx(d + 2 * mk + 0.5 * s)
        arrive, done = ev.schedule(routes)
        assert float(done.sum()) == pytest.approx(s)
        assert (arrive <= done).all()


def test_evaluate_reports_schedule_and_rejects_missing_skills() -> None:
    problem = _hetero(0)
    routes = [[j for j in range(6) if problem.allowed()[i, j] and j % 3 == i] for i in range(3)]
    leftover = [j for j in range(6) if all(j not in r for r in routes)]
    for j in leftover:
        routes[int(np.flatnonzero(problem.allowed()[:, j])[0])].append(j)
    plan = mrta.Plan.from_indices(problem, routes)
    ev = mrta.evaluate(problem, plan, objective="delivery")
    _, mk, s = _slow_times(problem, routes)
    assert ev.makespan == pytest.approx(mk)
    assert ev.total_delivery_time == pytest.approx(s)
    assert ev.mean_delivery_time == pytest.approx(s / 6)
    assert ev.objective_value == pytest.approx(s)
    assert set(ev.schedule) == {t.id for t in problem.tasks}
    # t1 needs "lift": r1 has no skills
    bad = {r: list(v) for r, v in plan.routes.items()}
    owner = next(r for r, v in bad.items() if "t1" in v)
    bad[owner].remove("t1")
    bad["r1"].append("t1")
    with pytest.raises(InputError, match="lacks skill"):
        mrta.evaluate(problem, mrta.Plan(bad))


def test_a_task_no_robot_can_do_is_an_error() -> None:
    with pytest.raises(InputError, match="task 't0' needs skills \\['x'\\] that no robot has"):
        Problem((Robot("r0", (0, 0)),), (Task("t0", (1, 1), (2, 2), ("x",)),))


@pytest.mark.parametrize("objective", ["distance", "makespan", "delivery", "distance=1,makespan=3"])
@pytest.mark.parametrize("seed", range(3))
def test_aco_finds_the_brute_force_optimum(objective: str, seed: int) -> None:
    problem = _hetero(seed, n=3, m=5)
    best = _brute(problem, objective)
    result = mrta.solve(problem, "aco", objective=objective, seed=seed, params={"iterations": 60})
    ev = result.evaluation
    assert ev.objective_value == pytest.approx(best[0], rel=1e-9)
    if objective == "makespan":  # ties broken by distance
        assert ev.total_distance == pytest.approx(best[1], rel=1e-9)


@pytest.mark.parametrize("solver", ["greedy", "pso", "aco-paper"])
@pytest.mark.parametrize("objective", ["makespan", "delivery"])
def test_every_heuristic_returns_a_valid_plan_scored_by_the_objective(
    solver: str, objective: str
) -> None:
    problem = _hetero(1, n=3, m=7)
    params = {"greedy": {}, "pso": {"iterations": 20}, "aco-paper": {"iterations": 20}}[solver]
    result = mrta.solve(problem, solver, objective=objective, params=params)
    assert result.objective.name == objective
    best = _brute(problem, objective)[0]
    assert result.value >= best - 1e-9
    assert result.value == pytest.approx(result.evaluation.objective_value)


def test_milp_refuses_objectives_it_cannot_optimise() -> None:
    problem = mrta.paper_scenario(4, seed=0)
    with pytest.raises(InputError, match="milp"):
        mrta.solve(problem, "milp", objective="makespan")


def test_warm_start_is_used_and_kept_valid() -> None:
    problem = mrta.paper_scenario(12, seed=3)
    first = mrta.solve(problem, "aco", objective="delivery", params={"iterations": 5})
    again = mrta.solve(
        problem, "aco", objective="delivery", params={"iterations": 1}, initial=first.plan
    )
    assert again.value <= first.value + 1e-9
    dist = mrta.solve(problem, "aco", params={"iterations": 1}, initial=first.plan)
    assert dist.cost <= first.cost + 1e-9


def test_weighted_objective_balances_distance_and_finish() -> None:
    problem = mrta.paper_scenario(10, seed=0)
    d = mrta.solve(problem, "aco", params={"iterations": 50})
    mk = mrta.solve(problem, "aco", objective="makespan", params={"iterations": 50})
    assert mk.evaluation.makespan < d.evaluation.makespan
    assert d.cost <= mk.cost + 1e-9


def test_evaluator_shapes_are_checked() -> None:
    problem = mrta.paper_scenario(3, seed=0)
    costs = euclidean_costs(problem)
    with pytest.raises(InputError, match="speed must have shape"):
        CostEvaluator(costs, speed=[1.0])
    with pytest.raises(InputError, match="positive"):
        CostEvaluator(costs, speed=[1.0, 0.0, 1.0])


def test_instance_fields_round_trip_and_bad_values() -> None:
    problem = _hetero(2)
    again = mrta.problem_from_dict(mrta.problem_to_dict(problem))
    assert again == problem
    base = mrta.problem_to_dict(mrta.paper_scenario(2, seed=0))
    for where, key, value, words in (
        ("tasks", "pickup_service", -1, "finite number of seconds >= 0"),
        ("tasks", "dropoff_service", "x", "must be a number of seconds"),
        ("tasks", "release", float("inf"), "finite number of seconds"),
        ("tasks", "skills", "lift", "list of strings"),
        ("robots", "skills", [""], "non-empty string"),
        ("robots", "ready", 10**400, "too large"),
    ):
        data = {**base, where: [dict(x) for x in base[where]]}
        data[where][0][key] = value
        with pytest.raises(InputError, match=words):
            mrta.problem_from_dict(data)
