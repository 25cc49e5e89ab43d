"""Random instances: the paper's scenario, a general uniform one and a heterogeneous fleet."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mrta.errors import InputError
from mrta.limits import MAX_COORDINATE_M, check_memory, short_repr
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


#: Skills handed out by :func:`fleet_scenario`.
FLEET_SKILLS = ("lift", "cold")


def fleet_scenario(
    num_robots: int = 4,
    num_tasks: int = 9,
    seed: int = 0,
    *,
    width: float = 10.0,
    height: float = 15.0,
    speeds: tuple[float, float] = (0.15, 0.45),
    service: tuple[float, float] = (5.0, 30.0),
    skill_share: float = 0.3,
) -> Problem:
    """A heterogeneous fleet: robots of different speeds and skills, tasks with service times.

    Robot starts, pickups and drop-offs are uniform in ``width`` x ``height``
    metres; speeds uniform in ``speeds`` (m/s, rounded to 0.01). Each robot
    has each skill of :data:`FLEET_SKILLS` with probability 1/2, and every
    skill is held by some robot. Each task needs each skill of one randomly
    chosen robot with probability ``skill_share`` (so some robot may do it);
    its pickup and drop-off service times are uniform in ``service``
    (seconds, rounded to 0.1).

    Raises
    ------
    InputError
        For counts below 1 robot / 0 tasks, a bad area, speed or service range.

    Examples
    --------
    >>> p = fleet_scenario(4, 9, seed=1)
    >>> p.num_robots, p.num_tasks, [r.speed for r in p.robots]
    (4, 9, [0.31, 0.16, 0.38, 0.31])
    """
    _check_counts(num_robots, num_tasks)
    if not (np.isfinite(width) and np.isfinite(height) and width > 0 and height > 0):
        raise InputError(f"area must be positive and finite, got {width} x {height}")
    lo_v, hi_v = speeds
    if not (np.isfinite(hi_v) and 0 < lo_v <= hi_v):
        raise InputError(f"speeds must be a range 0 < low <= high, got {speeds}")
    lo_s, hi_s = service
    if not (np.isfinite(hi_s) and 0 <= lo_s <= hi_s):
        raise InputError(f"service times must be a range 0 <= low <= high, got {service}")
    if not 0 <= skill_share <= 1:
        raise InputError(f"skill_share must lie in [0, 1], got {skill_share}")
    rng = np.random.default_rng(check_seed(seed))
    area = np.array([width, height])
    starts = np.round(rng.random((num_robots, 2)) * area, 3)
    speed = np.maximum(np.round(rng.uniform(lo_v, hi_v, num_robots), 2), 0.01)
    has = rng.random((num_robots, len(FLEET_SKILLS))) < 0.5
    for k in range(len(FLEET_SKILLS)):
        if not has[:, k].any():
            has[rng.integers(num_robots), k] = True
    robots = [
        Robot(
            f"r{i}",
            (starts[i, 0], starts[i, 1]),
            float(speed[i]),
            skills=tuple(s for s, h in zip(FLEET_SKILLS, has[i], strict=True) if h),
        )
        for i in range(num_robots)
    ]
    pts = np.round(rng.random((num_tasks, 4)) * np.array([width, height, width, height]), 3)
    serv = np.round(rng.uniform(lo_s, hi_s, (num_tasks, 2)), 1)
    tasks = []
    for j in range(num_tasks):
        model = robots[int(rng.integers(num_robots))]
        need = tuple(s for s in model.skills if rng.random() < skill_share)
        tasks.append(
            Task(
                f"t{j}",
                (pts[j, 0], pts[j, 1]),
                (pts[j, 2], pts[j, 3]),
                skills=need,
                pickup_service=float(serv[j, 0]),
                dropoff_service=float(serv[j, 1]),
            )
        )
    return Problem(tuple(robots), tuple(tasks), f"fleet-{num_robots}x{num_tasks}-s{seed}")


def check_seed(seed: object) -> int:
    """Return ``seed`` if it is an integer in [0, 2**63), else raise ``InputError``.

    (Solvers pass the seed to compiled code as a 64-bit integer.)
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {short_repr(seed)}")
    if seed >= 2**63:
        raise InputError(f"seed must be below 2**63, got {short_repr(int(seed))}")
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
