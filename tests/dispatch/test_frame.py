"""A frame's times, its cheapest insertion and its restriction to some tasks."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.costs import euclidean_costs
from mrta.dispatch.frame import Frame
from mrta.objectives import parse_objective
from mrta.problem import Problem, Robot, Task


def _frame(rng: np.random.Generator, n: int, m: int, objective: str) -> Frame:
    robots = tuple(
        Robot(
            f"r{i}",
            tuple(rng.random(2) * 10),
            float(rng.uniform(0.2, 1.0)),
            ("lift",) if i == 0 else (),
            float(rng.uniform(0, 20)),
        )
        for i in range(n)
    )
    tasks = tuple(
        Task(
            f"t{j}",
            tuple(rng.random(2) * 10),
            tuple(rng.random(2) * 10),
            ("lift",) if j % 4 == 0 else (),
            float(rng.uniform(0, 3)),
            float(rng.uniform(0, 3)),
        )
        for j in range(m)
    )
    problem = Problem(robots, tasks)
    return Frame.build(100.0, problem, euclidean_costs(problem), parse_objective(objective))


def test_times_by_hand() -> None:
    """ready + S/v to the pickup; + services + L/v to the drop-off; from now."""
    problem = Problem(
        (Robot("r", (0, 0), speed=0.5, ready=10.0),),
        (Task("a", (2, 0), (2, 3), pickup_service=1.0), Task("b", (2, 9), (2, 14))),
    )
    f = Frame.build(50.0, problem, euclidean_costs(problem), parse_objective("delivery"))
    arrive, done = f.times([[0, 1]])
    assert arrive.tolist() == [64.0, 83.0]
    assert done.tolist() == [71.0, 93.0]


@pytest.mark.parametrize(
    "objective", ["delivery", "distance", "makespan", "distance=1,makespan=0.5"]
)
def test_insertion_is_the_cheapest_by_brute_force(objective: str) -> None:
    """Each inserted task goes where the objective rises least, on a robot with its skills."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        f = _frame(rng, 3, 7, objective)
        routes = f.insert([[], [], []], range(6))
        got = f.insert(routes, [6])
        best = None
        for i in range(3):
            if not f.evaluator.allowed[i, 6]:
                continue
            for k in range(len(routes[i]) + 1):
                trial = [list(r) for r in routes]
                trial[i].insert(k, 6)
                best = f.key(trial) if best is None else min(best, f.key(trial))
        assert best is not None
        assert f.key(got)[0] == pytest.approx(best[0], rel=1e-9, abs=1e-9)
        assert all(f.evaluator.allowed[i, j] for i, r in enumerate(got) for j in r)


def test_restrict_keeps_times_and_objective() -> None:
    """A restricted frame prices the kept tasks as the full frame does."""
    f = _frame(np.random.default_rng(3), 3, 8, "delivery")
    keep = [1, 2, 5, 6]
    sub = f.restrict(keep)
    assert sub.task_ids == tuple(f.task_ids[j] for j in keep)
    routes = [[0, 2], [1], [3]]
    full = [[keep[j] for j in r] for r in routes]
    assert sub.times(routes)[1].tolist() == [t for t in f.times(full)[1][keep].tolist()]
    assert sub.evaluator.objective == f.evaluator.objective
