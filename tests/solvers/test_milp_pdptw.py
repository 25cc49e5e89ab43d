"""Tests of the exact model of the full pickup-and-delivery problem (``milp`` on loads, windows)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mrta.costs import euclidean_costs
from mrta.errors import InputError, NoSolutionError
from mrta.objectives import CostEvaluator, evaluator_for
from mrta.problem import Problem, Robot, Task
from mrta.result import solve
from mrta.solvers.milp_pdptw import FULL_MAX_TASKS


def _orders(tasks: list[int], m: int) -> list[list[int]]:
    """Every stop sequence of ``tasks`` with each pickup before its drop-off."""
    nodes = [*tasks, *(m + j for j in tasks)]
    out = []
    for perm in itertools.permutations(nodes):
        pos = {k: i for i, k in enumerate(perm)}
        if all(pos[j] < pos[m + j] for j in tasks):
            out.append(list(perm))
    return out


def _brute_force(ev: CostEvaluator) -> tuple[float, ...]:
    """The best feasible key over every assignment and order (tiny instances only)."""
    n, m = ev.costs.num_robots, ev.costs.num_tasks
    best: tuple[float, ...] | None = None
    for assign in itertools.product(range(n), repeat=m):
        groups = [[j for j in range(m) if assign[j] == i] for i in range(n)]
        if any(not ev.allowed[i, j] for i in range(n) for j in groups[i]):
            continue
        options = [
            [o for o in _orders(g, m) if ev.stop_route(i, o).is_feasible]
            for i, g in enumerate(groups)
        ]
        for combo in itertools.product(*options):
            key = ev.stop_key(list(combo))
            if best is None or key < best:
                best = key
    assert best is not None
    return best


def _instance(seed: int, num_tasks: int, num_robots: int, *, end: bool, tight: bool) -> Problem:
    rng = np.random.default_rng(seed)
    robots = tuple(
        Robot(
            f"r{i}",
            tuple(rng.uniform(0, 10, 2)),
            speed=1.0,
            capacity=float(rng.integers(2, 4)),
            end=(5.0, 5.0) if end else None,
            shift=(0.0, 80.0) if tight else None,
        )
        for i in range(num_robots)
    )
    tasks = []
    for j in range(num_tasks):
        e = float(rng.uniform(0, 30)) if tight else 0.0
        tasks.append(
            Task(
                f"t{j}",
                tuple(rng.uniform(0, 10, 2)),
                tuple(rng.uniform(0, 10, 2)),
                demand=float(rng.integers(1, 3)),
                pickup_service=1.0,
                pickup_window=(e, e + 25.0) if tight else None,
                dropoff_window=(0.0, e + 60.0) if tight else None,
            )
        )
    return Problem(robots, tuple(tasks), f"rand-{seed}")


@pytest.mark.parametrize(
    ("seed", "objective", "end", "tight"),
    [
        (0, "distance", False, False),
        (1, "robots,distance", True, True),
        (2, "makespan", True, False),
        (3, "delivery", False, True),
        (4, "distance=1,makespan=0.5", True, True),
    ],
)
def test_milp_matches_brute_force(seed: int, objective: str, end: bool, tight: bool) -> None:
    """On 3 tasks and 2 robots, milp's plan is as good as the best of every plan."""
    p = _instance(seed, 3, 2, end=end, tight=tight)
    ev = evaluator_for(p, euclidean_costs(p), objective)
    best = _brute_force(ev)
    r = solve(p, "milp", objective=objective, time_limit=60)
    assert r.status == "optimal" and r.evaluation.is_feasible
    got = ev.stop_key(r.plan.to_stop_indices(p))
    levels = len(best) - 1
    for a, b in zip(got[:levels], best[:levels], strict=True):
        assert math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)


def test_lexicographic_uses_fewest_robots() -> None:
    """robots,distance: one robot when one can do everything, though two would drive less."""
    robots = tuple(Robot(f"r{i}", (10.0 * i, 0.0), speed=1.0, capacity=2) for i in range(2))
    tasks = (Task("a", (1, 0), (2, 0)), Task("b", (11, 0), (12, 0)))
    p = Problem(robots, tasks)
    lex = solve(p, "milp", objective="robots,distance")
    assert lex.evaluation.num_robots_used == 1 and lex.status == "optimal"
    dist = solve(p, "milp", objective="distance")
    assert dist.evaluation.num_robots_used == 2
    assert dist.cost < lex.cost


def test_capacity_forces_two_robots_and_windows_force_waiting() -> None:
    """Loads that do not fit together go on two robots; an early arrival waits."""
    robots = tuple(Robot(f"r{i}", (0.0, 0.0), speed=1.0, capacity=3) for i in range(2))
    tasks = (
        Task("a", (1, 0), (5, 0), demand=2, dropoff_window=(0, 5)),
        Task("b", (1, 0), (5, 0), demand=2, dropoff_window=(0, 5)),
    )
    r = solve(Problem(robots, tasks), "milp", objective="robots,distance")
    assert r.evaluation.num_robots_used == 2 and r.evaluation.is_feasible
    w = Problem(robots[:1], (Task("a", (1, 0), (2, 0), pickup_window=(10, 20)),))
    r = solve(w, "milp", objective="makespan")
    assert r.evaluation.schedule["a"].pickup_s == 10.0 and r.evaluation.makespan == 11.0


def test_infeasible_instance_is_an_error() -> None:
    """A window no robot can reach in time: NoSolutionError."""
    p = Problem(
        (Robot("r0", (0.0, 0.0), speed=1.0, capacity=2),),
        (Task("a", (100, 0), (101, 0), pickup_window=(0, 5)),),
    )
    with pytest.raises(NoSolutionError, match="no plan keeps every window"):
        solve(p, "milp")


def test_too_large_is_refused() -> None:
    """Past its size, one line pointing to aco."""
    p = _instance(0, FULL_MAX_TASKS + 1, 2, end=False, tight=False)
    with pytest.raises(InputError, match=f"{FULL_MAX_TASKS + 1} tasks is more than its limit"):
        solve(p, "milp")


def test_robots_term_on_a_classic_instance() -> None:
    """The classic model with the robots term goes through the same model, one item at a time."""
    robots = tuple(Robot(f"r{i}", (float(i), 0.0), speed=1.0) for i in range(3))
    tasks = tuple(Task(f"t{j}", (j, 1.0), (j, 2.0)) for j in range(3))
    p = Problem(robots, tasks)
    assert p.is_classic
    r = solve(p, "milp", objective="robots,distance")
    assert r.evaluation.num_robots_used == 1 and not r.plan.is_interleaved
