"""Robots, tasks and problems; reading and writing instance JSON.

An instance file looks like::

    {"name": "optional",
     "robots": [{"id": "r0", "start": [0.0, 0.0], "speed": 0.22}],
     "tasks":  [{"id": "t0", "pickup": [3.1, 4.9], "dropoff": [0.5, 1.2]}]}

Parsing (``dict -> Problem``) is kept apart from file I/O, as in vrplib.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrta.errors import InputError, MrtaWarning
from mrta.io import read_json as read_json  # re-exported: read_json moved to mrta.io
from mrta.io import read_text as read_text
from mrta.io import write_json
from mrta.limits import (
    MAX_COORDINATE_M,
    MAX_SPEED_MPS,
    MIN_SPEED_MPS,
    as_float,
    check_name,
    coordinate,
    seconds,
    short_repr,
)

#: Maximum linear speed of a TurtleBot3 Burger, in metres per second.
DEFAULT_SPEED_MPS = 0.22

Point = tuple[float, float]

_TOP_LEVEL_KEYS = {"name", "robots", "tasks", "partitions"}  # partitions: mrta.comm
_ROBOT_KEYS = {"id", "start", "speed", "skills", "ready"}
_TASK_KEYS = {"id", "pickup", "dropoff", "skills", "pickup_service", "dropoff_service", "release"}


def _point(value: Any, where: str) -> Point:
    """Return ``value`` as a finite 2-D point or raise naming ``where``."""
    if type(value) in (list, tuple) and len(value) == 2:  # the common case, checked fast
        x, y = value
        plain = type(x) is float and type(y) is float
        if plain and abs(x) <= MAX_COORDINATE_M and abs(y) <= MAX_COORDINATE_M:  # not NaN
            return x, y
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise InputError(f"{where}: expected a point [x, y], got {short_repr(value)}")
    if len(value) != 2:
        raise InputError(f"{where}: expected 2 coordinates [x, y], got {len(value)}")
    for c in value:
        if isinstance(c, bool) or not isinstance(c, (int, float, np.integer, np.floating)):
            raise InputError(f"{where}: coordinate {short_repr(c)} is not a number")
    x, y = as_float(value[0], f"{where}: x"), as_float(value[1], f"{where}: y")
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{where}: ({x}, {y}) is not a finite point")
    if abs(x) > MAX_COORDINATE_M or abs(y) > MAX_COORDINATE_M:  # coordinate() names it
        return coordinate(x, f"{where}: x"), coordinate(y, f"{where}: y")
    return x, y


def _seconds(value: Any, where: str) -> float:
    """Return ``value`` as a finite number of seconds >= 0 or raise naming ``where``."""
    return seconds(value, where)


def _skills(value: Any, where: str) -> tuple[str, ...]:
    """Return ``value`` as a sorted tuple of distinct non-empty strings."""
    if type(value) in (list, tuple) and not value:  # the common case: no skills
        return ()
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, set, frozenset)):
        raise InputError(f"{where}: skills must be a list of strings, got {short_repr(value)}")
    out = set()
    for s in value:
        if not isinstance(s, str) or not s:
            raise InputError(f"{where}: skill {short_repr(s)} is not a non-empty string")
        out.add(check_name(s, f"{where}: skill"))
    return tuple(sorted(out))


def _check_id(value: Any, where: str) -> str:
    return check_name(value, f"{where}: 'id'")


def _check_instance_name(value: Any) -> str:
    if not isinstance(value, str):
        raise InputError(f"instance 'name' must be a string, got {short_repr(value)}")
    if value == "":
        return value
    return check_name(value, "instance 'name'")


@dataclass(frozen=True)
class Robot:
    """A robot with an id, a start position (x, y in metres) and a speed.

    Parameters
    ----------
    id
        Unique, non-empty name of the robot.
    start
        Start position ``(x, y)`` in metres.
    speed
        Travel speed in metres per second, used to turn distance into time
        (default 0.22, the TurtleBot3 Burger's maximum).
    skills
        What the robot can do (e.g. ``("lift",)``); a task that lists skills
        may only go to a robot that has all of them.
    ready
        Seconds from the plan's start at which the robot is free at ``start``
        (default 0; the dispatcher uses it for a robot finishing a carried item).
    """

    id: str
    start: Point
    speed: float = DEFAULT_SPEED_MPS
    skills: tuple[str, ...] = ()
    ready: float = 0.0

    def __post_init__(self) -> None:
        _check_id(self.id, f"robot {short_repr(self.id)}")
        where = f"robot {self.id!r}"
        object.__setattr__(self, "start", _point(self.start, f"{where}: start"))
        speed = as_float(self.speed, f"{where}: speed")
        if not (math.isfinite(speed) and MIN_SPEED_MPS <= speed <= MAX_SPEED_MPS):
            raise InputError(
                f"{where}: speed must be positive and finite, from {MIN_SPEED_MPS:g} to "
                f"{MAX_SPEED_MPS:g} m/s, got {speed:g}"
            )
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "skills", _skills(self.skills, where))
        object.__setattr__(self, "ready", _seconds(self.ready, f"{where}: ready"))


@dataclass(frozen=True)
class Task:
    """A pickup-and-delivery task: drive to ``pickup``, then to ``dropoff``.

    Parameters
    ----------
    id
        Unique, non-empty name of the task.
    pickup, dropoff
        Points ``(x, y)`` in metres.
    skills
        Skills a robot needs to do this task (all of them).
    pickup_service, dropoff_service
        Seconds spent at the pickup and at the drop-off (default 0). A
        drop-off is complete at its arrival plus ``dropoff_service``.
    release
        Seconds at which the task becomes known (online dispatch); static
        solvers plan every task from time 0.
    """

    id: str
    pickup: Point
    dropoff: Point
    skills: tuple[str, ...] = ()
    pickup_service: float = 0.0
    dropoff_service: float = 0.0
    release: float = 0.0

    def __post_init__(self) -> None:
        _check_id(self.id, f"task {short_repr(self.id)}")
        where = f"task {self.id!r}"
        object.__setattr__(self, "pickup", _point(self.pickup, f"{where}: pickup"))
        object.__setattr__(self, "dropoff", _point(self.dropoff, f"{where}: dropoff"))
        object.__setattr__(self, "skills", _skills(self.skills, where))
        for name in ("pickup_service", "dropoff_service", "release"):
            object.__setattr__(self, name, _seconds(getattr(self, name), f"{where}: {name}"))


@dataclass(frozen=True)
class Problem:
    """An immutable, validated multi-robot pickup-and-delivery instance.

    Parameters
    ----------
    robots
        At least one robot; ids must be unique.
    tasks
        Zero or more tasks; ids must be unique.
    name
        Free-form instance name.

    Raises
    ------
    InputError
        If there is no robot or an id is repeated.

    Examples
    --------
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (1, 0), (1, 2))])
    >>> p.num_robots, p.num_tasks
    (1, 1)
    """

    robots: tuple[Robot, ...]
    tasks: tuple[Task, ...]
    name: str = "unnamed"
    _robot_index: dict[str, int] = field(init=False, repr=False, compare=False)
    _task_index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        tasks = tuple(self.tasks)
        if not robots:
            raise InputError("instance has no robots; at least one is needed")
        for r in robots:
            if not isinstance(r, Robot):
                raise InputError(f"robots must be Robot objects, got {r!r}")
        for t in tasks:
            if not isinstance(t, Task):
                raise InputError(f"tasks must be Task objects, got {t!r}")
        _check_instance_name(self.name)
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "tasks", tasks)
        object.__setattr__(self, "_robot_index", _index(robots, "robot"))
        object.__setattr__(self, "_task_index", _index(tasks, "task"))
        if any(t.skills for t in tasks):
            have = [set(r.skills) for r in robots]
            for t in tasks:
                if not any(set(t.skills) <= h for h in have):
                    raise InputError(
                        f"task {t.id!r} needs skills {list(t.skills)} that no robot has"
                    )

    @property
    def num_robots(self) -> int:
        """Number of robots."""
        return len(self.robots)

    @property
    def num_tasks(self) -> int:
        """Number of tasks."""
        return len(self.tasks)

    def robot_index(self, robot_id: str) -> int:
        """Position of robot ``robot_id``; ``KeyError`` if unknown."""
        return self._robot_index[robot_id]

    def task_index(self, task_id: str) -> int:
        """Position of task ``task_id``; ``KeyError`` if unknown."""
        return self._task_index[task_id]

    def starts(self) -> np.ndarray:
        """Robot start positions as an ``(n, 2)`` array."""
        return np.array([r.start for r in self.robots], dtype=float).reshape(-1, 2)

    def pickups(self) -> np.ndarray:
        """Pickup positions as an ``(m, 2)`` array."""
        return np.array([t.pickup for t in self.tasks], dtype=float).reshape(-1, 2)

    def dropoffs(self) -> np.ndarray:
        """Drop-off positions as an ``(m, 2)`` array."""
        return np.array([t.dropoff for t in self.tasks], dtype=float).reshape(-1, 2)

    def speeds(self) -> np.ndarray:
        """Robot speeds in m/s as an ``(n,)`` array."""
        return np.array([r.speed for r in self.robots], dtype=float)

    def allowed(self) -> np.ndarray:
        """``(n, m)`` bool array: may robot ``i`` do task ``j`` (it has the skills)?"""
        out = np.ones((self.num_robots, self.num_tasks), dtype=bool)
        for j, t in enumerate(self.tasks):
            if t.skills:
                need = set(t.skills)
                out[:, j] = [need <= set(r.skills) for r in self.robots]
        return out


def _index(items: Sequence[Robot | Task], kind: str) -> dict[str, int]:
    index: dict[str, int] = {}
    for k, item in enumerate(items):
        if item.id in index:
            raise InputError(f"duplicate {kind} id {item.id!r}")
        index[item.id] = k
    return index


def _check_keys(data: Mapping[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        warnings.warn(
            f"{where}: ignoring unknown key(s) {', '.join(map(short_repr, unknown[:10]))}"
            + (f" and {len(unknown) - 10} more" if len(unknown) > 10 else ""),
            MrtaWarning,
            stacklevel=3,
        )


def _require(data: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in data:
        raise InputError(f"{where}: missing field {key!r}")
    return data[key]


def problem_from_dict(data: Any) -> Problem:
    """Build a :class:`Problem` from parsed instance JSON.

    Unknown keys are ignored with a :class:`~mrta.errors.MrtaWarning` (so
    files with extra metadata still load); everything else that is wrong
    raises :class:`~mrta.errors.InputError` naming the item and field.
    """
    if not isinstance(data, Mapping):
        raise InputError(f"instance must be a JSON object, got {type(data).__name__}")
    _check_keys(data, _TOP_LEVEL_KEYS, "instance")
    name = _check_instance_name(data.get("name", "unnamed"))
    raw_robots = _require(data, "robots", "instance")
    raw_tasks = _require(data, "tasks", "instance")
    if not isinstance(raw_robots, list):
        raise InputError("instance 'robots' must be a list")
    if not isinstance(raw_tasks, list):
        raise InputError("instance 'tasks' must be a list")
    robots = []
    for k, rd in enumerate(raw_robots):
        where = f"robots[{k}]"
        if not isinstance(rd, Mapping):
            raise InputError(f"{where}: expected an object, got {rd!r}")
        rid = _check_id(_require(rd, "id", where), where)
        where = f"robot {rid!r}"
        _check_keys(rd, _ROBOT_KEYS, where)
        start = _require(rd, "start", where)
        robots.append(
            Robot(
                rid,
                start,
                rd.get("speed", DEFAULT_SPEED_MPS),
                rd.get("skills", ()),
                rd.get("ready", 0.0),
            )
        )
    tasks = []
    for k, td in enumerate(raw_tasks):
        where = f"tasks[{k}]"
        if not isinstance(td, Mapping):
            raise InputError(f"{where}: expected an object, got {td!r}")
        tid = _check_id(_require(td, "id", where), where)
        where = f"task {tid!r}"
        _check_keys(td, _TASK_KEYS, where)
        tasks.append(
            Task(
                tid,
                _require(td, "pickup", where),
                _require(td, "dropoff", where),
                td.get("skills", ()),
                td.get("pickup_service", 0.0),
                td.get("dropoff_service", 0.0),
                td.get("release", 0.0),
            )
        )
    return Problem(tuple(robots), tuple(tasks), name)


def problem_to_dict(problem: Problem) -> dict[str, Any]:
    """Inverse of :func:`problem_from_dict`; optional fields only when not default."""
    robots = []
    for r in problem.robots:
        rd: dict[str, Any] = {"id": r.id, "start": list(r.start), "speed": r.speed}
        if r.skills:
            rd["skills"] = list(r.skills)
        if r.ready:
            rd["ready"] = r.ready
        robots.append(rd)
    tasks = []
    for t in problem.tasks:
        td: dict[str, Any] = {"id": t.id, "pickup": list(t.pickup), "dropoff": list(t.dropoff)}
        if t.skills:
            td["skills"] = list(t.skills)
        for name in ("pickup_service", "dropoff_service", "release"):
            if getattr(t, name):
                td[name] = getattr(t, name)
        tasks.append(td)
    return {"name": problem.name, "robots": robots, "tasks": tasks}


def read_instance(path: str | Path) -> Problem:
    """Read an instance JSON file.

    Raises
    ------
    InputError
        If the file cannot be read, is not JSON, or describes an invalid problem.
    """
    return problem_from_dict(read_json(path, "instance"))


def write_instance(problem: Problem, path: str | Path) -> None:
    """Write ``problem`` as instance JSON (read back by :func:`read_instance`)."""
    write_json(path, problem_to_dict(problem), "instance")
