"""Random instances: the paper's scenario and a general uniform one."""

from __future__ import annotations

import numpy as np

from mrta.errors import InputError
from mrta.problem import DEFAULT_SPEED_MPS, Problem, Robot, Task

#: Robot starts of the paper's experiment (section 4), in metres.
PAPER_STARTS = ((0.0, 0.0), (5.0, 0.0), (0.0, 4.0))
#: Width (x) and height (y) of the paper's environment, in metres.
PAPER_SIZE = (10.0, 15.0)


def _tasks(rng: np.random.Generator, num_tasks: int, width: float, height: float) -> list[Task]:
    pts = rng.random((num_tasks, 4)) * np.array([width, height, width, height])
    pts = np.round(pts, 3)
    return [Task(f"t{j}", (p[0], p[1]), (p[2], p[3])) for j, p in enumerate(pts)]


def paper_scenario(num_tasks: int, seed: int) -> Problem:
    """The paper's scenario: 3 robots at (0,0), (5,0), (0,4); tasks uniform in 10 x 15 m.

    Examples
    --------
    >>> p = paper_scenario(5, seed=3)
    >>> p.num_robots, p.num_tasks
    (3, 5)
    """
    _check_counts(3, num_tasks)
    rng = np.random.default_rng(seed)
    robots = [Robot(f"r{i}", s, DEFAULT_SPEED_MPS) for i, s in enumerate(PAPER_STARTS)]
    return Problem(
        tuple(robots), tuple(_tasks(rng, num_tasks, *PAPER_SIZE)), f"paper-{num_tasks}-s{seed}"
    )


def random_scenario(
    num_robots: int, num_tasks: int, width: float, height: float, seed: int
) -> Problem:
    """Robots, pickups and drop-offs all uniform in a ``width`` x ``height`` area."""
    _check_counts(num_robots, num_tasks)
    if not (np.isfinite(width) and np.isfinite(height) and width > 0 and height > 0):
        raise InputError(f"area must be positive and finite, got {width} x {height}")
    rng = np.random.default_rng(seed)
    starts = np.round(rng.random((num_robots, 2)) * np.array([width, height]), 3)
    robots = [Robot(f"r{i}", (s[0], s[1])) for i, s in enumerate(starts)]
    tasks = _tasks(rng, num_tasks, width, height)
    return Problem(
        tuple(robots),
        tuple(tasks),
        f"random-{num_robots}x{num_tasks}-{width:g}x{height:g}-s{seed}",
    )


def _check_counts(num_robots: int, num_tasks: int) -> None:
    if num_robots < 1:
        raise InputError(f"need at least 1 robot, got {num_robots}")
    if num_tasks < 0:
        raise InputError(f"number of tasks must be >= 0, got {num_tasks}")
