"""Random instances: the paper's scenario and a general uniform one."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mrta.errors import InputError
from mrta.limits import MAX_COORDINATE_M, check_memory
from mrta.problem import DEFAULT_SPEED_MPS, Problem, Robot, Task

if TYPE_CHECKING:
    from mrta.maps import FreeSpace, OccupancyGrid

#: Robot starts of the paper's experiment (section 4), in metres.
#: Peak bytes per generated robot or task (measured: 635 for 200 000 tasks), rounded up.
BYTES_PER_ITEM = 1000.0
PAPER_STARTS = ((0.0, 0.0), (5.0, 0.0), (0.0, 4.0))
#: Width (x) and height (y) of the paper's environment, in metres.
PAPER_SIZE = (10.0, 15.0)


def _tasks(rng: np.random.Generator, num_tasks: int, width: float, height: float) -> list[Task]:
    pts = rng.random((num_tasks, 4)) * np.array([width, height, width, height])
    pts = np.round(pts, 3)
    return [Task(f"t{j}", (p[0], p[1]), (p[2], p[3])) for j, p in enumerate(pts)]


def paper_scenario(
    num_tasks: int,
    seed: int,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    robot_radius: float | None = None,
    safety_margin: float | None = None,
) -> Problem:
    """The paper's scenario: 3 robots at (0,0), (5,0), (0,4); tasks uniform in 10 x 15 m.

    Parameters
    ----------
    num_tasks
        Number of tasks.
    seed
        Seed of the random generator.
    grid
        Optional map (e.g. :func:`mrta.maps.default_map`). Pickups and
        drop-offs are then drawn uniformly from the free space of the
        10 m x 15 m area after inflation by ``robot_radius + safety_margin``
        (default 0.105 m, no margin), in a region a robot can reach
        (rejection sampling, same seed same tasks). Without a map, tasks are
        uniform in the whole area.
    robot_radius, safety_margin
        Inflation of the map in metres.

    Raises
    ------
    InputError
        If a robot start is not in free space on ``grid``, or the area holds
        no reachable free space.

    Examples
    --------
    >>> p = paper_scenario(5, seed=3)
    >>> p.num_robots, p.num_tasks
    (3, 5)
    """
    _check_counts(3, num_tasks)
    rng = np.random.default_rng(check_seed(seed))
    robots = [Robot(f"r{i}", s, DEFAULT_SPEED_MPS) for i, s in enumerate(PAPER_STARTS)]
    name = f"paper-{num_tasks}-s{seed}"
    if grid is None:
        if robot_radius is not None or safety_margin is not None:
            raise InputError("robot_radius and safety_margin apply only with a map")
        tasks = _tasks(rng, num_tasks, *PAPER_SIZE)
    else:
        tasks = _tasks_in_free_space(rng, num_tasks, robots, grid, robot_radius, safety_margin)
        name += "-map"
    return Problem(tuple(robots), tuple(tasks), name)


def _tasks_in_free_space(
    rng: np.random.Generator,
    num_tasks: int,
    robots: list[Robot],
    grid: OccupancyGrid | FreeSpace,
    robot_radius: float | None,
    safety_margin: float | None,
) -> list[Task]:
    """Tasks with pickups and drop-offs uniform over the reachable free part of the area."""
    from mrta.maps import as_free_space

    space = as_free_space(grid, robot_radius, safety_margin)
    for r in robots:
        space.check_point(r.start, f"robot {r.id!r}: start")
    labels = space.components()
    g = space.grid
    reachable = {int(labels[g.cell_of(*r.start)]) for r in robots}
    width, height = PAPER_SIZE
    need = 2 * num_tasks
    if need == 0:
        return []
    accepted: list[np.ndarray] = []
    num_accepted = 0
    for _ in range(1000):
        if num_accepted >= need:
            break
        cand = np.round(rng.random((max(64, 2 * need), 2)) * np.array([width, height]), 3)
        ok = space.free_mask(cand)
        rc = np.floor(g.to_cells(cand[ok])).astype(np.int64)
        lab = labels[rc[:, 1], rc[:, 0]]
        good = cand[ok][np.isin(lab, list(reachable))]
        accepted.append(good)
        num_accepted += len(good)
    if num_accepted < need:
        raise InputError(
            f"the paper's {width:g} m x {height:g} m area has (almost) no free space "
            "reachable from the robots on this map"
        )
    pts = np.concatenate(accepted)[:need].reshape(num_tasks, 4)
    return [Task(f"t{j}", (p[0], p[1]), (p[2], p[3])) for j, p in enumerate(pts)]


def random_scenario(
    num_robots: int, num_tasks: int, width: float, height: float, seed: int
) -> Problem:
    """Robots, pickups and drop-offs all uniform in a ``width`` x ``height`` area."""
    _check_counts(num_robots, num_tasks)
    if not (np.isfinite(width) and np.isfinite(height) and width > 0 and height > 0):
        raise InputError(f"area must be positive and finite, got {width} x {height}")
    if max(width, height) > MAX_COORDINATE_M:
        raise InputError(
            f"area {width:g} m x {height:g} m is larger than the largest coordinate, "
            f"{MAX_COORDINATE_M:g} m"
        )
    rng = np.random.default_rng(check_seed(seed))
    starts = np.round(rng.random((num_robots, 2)) * np.array([width, height]), 3)
    robots = [Robot(f"r{i}", (s[0], s[1])) for i, s in enumerate(starts)]
    tasks = _tasks(rng, num_tasks, width, height)
    return Problem(
        tuple(robots),
        tuple(tasks),
        f"random-{num_robots}x{num_tasks}-{width:g}x{height:g}-s{seed}",
    )


def check_seed(seed: object) -> int:
    """Return ``seed`` if it is an integer in [0, 2**63), else raise ``InputError``.

    (Solvers pass the seed to compiled code as a 64-bit integer.)
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    if seed >= 2**63:
        raise InputError(f"seed must be below 2**63, got {seed}")
    return int(seed)


def _check_counts(num_robots: int, num_tasks: int) -> None:
    if num_robots < 1:
        raise InputError(f"need at least 1 robot, got {num_robots}")
    if num_tasks < 0:
        raise InputError(f"number of tasks must be >= 0, got {num_tasks}")
    check_memory(
        BYTES_PER_ITEM * (num_robots + num_tasks),
        f"generating {num_robots} robots and {num_tasks} tasks",
        "generate fewer tasks or robots",
    )
