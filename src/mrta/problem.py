"""Robots, tasks and problems; reading and writing instance JSON.

An instance file looks like::

    {"name": "optional",
     "robots": [{"id": "r0", "start": [0.0, 0.0], "speed": 0.22}],
     "tasks":  [{"id": "t0", "pickup": [3.1, 4.9], "dropoff": [0.5, 1.2]}]}

The full pickup-and-delivery model adds loads (task ``demand``, robot
``capacity``), time windows (``pickup_window``, ``dropoff_window``), a robot
``end`` point and a ``shift``. With all of them at their defaults the problem
is today's (:attr:`Problem.is_classic`): one item at a time, open routes.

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

#: ``source``: free-form provenance (e.g. the Li & Lim node ids kept by ``mrta import lilim``).
_TOP_LEVEL_KEYS = {"name", "robots", "tasks", "source", "partitions"}  # partitions: mrta.comm
_ROBOT_KEYS = {"id", "start", "speed", "skills", "ready", "capacity", "end", "shift"}
_TASK_KEYS = {
    "id",
    "pickup",
    "dropoff",
    "skills",
    "pickup_service",
    "dropoff_service",
    "release",
    "demand",
    "pickup_window",
    "dropoff_window",
}

#: Largest demand or capacity accepted (a load of any unit: items, kg, litres).
MAX_LOAD = 1e12

Window = tuple[float, float]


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


def _load(value: Any, where: str, *, positive: bool) -> float:
    """A demand (>= 0) or a capacity (> 0), finite and at most :data:`MAX_LOAD`."""
    if (
        type(value) in (float, int)
        and (value > 0 if positive else value >= 0)
        and value <= MAX_LOAD
    ):
        return float(value)  # the common case (NaN fails every comparison)
    x = as_float(value, where)
    if not math.isfinite(x) or (x <= 0 if positive else x < 0) or x > MAX_LOAD:
        bound = "> 0" if positive else ">= 0"
        raise InputError(
            f"{where} must be a finite number {bound} and at most {MAX_LOAD:g}, got {x}"
        )
    return x


def _window(value: Any, where: str) -> Window | None:
    """``None`` or ``[earliest, latest]`` seconds with ``earliest <= latest``."""
    if value is None:
        return None
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2:
        raise InputError(f"{where} must be [earliest, latest] in seconds, got {value!r}")
    early = _seconds(value[0], f"{where}: earliest")
    late = _seconds(value[1], f"{where}: latest")
    if early > late:
        raise InputError(f"{where}: earliest {early:g} s is after latest {late:g} s")
    return early, late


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
    capacity
        Largest load it carries at once, in the unit of the tasks' ``demand``
        (default 1: with every demand 1, one item at a time).
    end
        Point ``(x, y)`` where its route must end (a depot, a charger); ``None``
        (default): the route ends at its last drop-off (an open route). A
        robot that gets no task stays where it is.
    shift
        ``(start, end)`` seconds: the robot leaves no earlier than ``start``
        (nor before ``ready``) and must be at ``end`` (or done, on an open
        route) by the shift's end; ``None`` (default): no shift.
    """

    id: str
    start: Point
    speed: float = DEFAULT_SPEED_MPS
    skills: tuple[str, ...] = ()
    ready: float = 0.0
    capacity: float = 1.0
    end: Point | None = None
    shift: Window | None = None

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
        cap = _load(self.capacity, f"{where}: capacity", positive=True)
        object.__setattr__(self, "capacity", cap)
        if self.end is not None:
            object.__setattr__(self, "end", _point(self.end, f"{where}: end"))
        object.__setattr__(self, "shift", _window(self.shift, f"{where}: shift"))

    @property
    def is_classic(self) -> bool:
        """True when capacity, end and shift are at their defaults."""
        return self.capacity == 1.0 and self.end is None and self.shift is None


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
    demand
        Load the item puts on the robot from pickup to drop-off (>= 0,
        default 1), in the unit of the robots' ``capacity``.
    pickup_window, dropoff_window
        ``(earliest, latest)`` seconds from time 0 within which service at
        the pickup (drop-off) must start; a robot that arrives early waits for
        ``earliest``; ``latest`` is hard. ``None`` (default): any time.
    """

    id: str
    pickup: Point
    dropoff: Point
    skills: tuple[str, ...] = ()
    pickup_service: float = 0.0
    dropoff_service: float = 0.0
    release: float = 0.0
    demand: float = 1.0
    pickup_window: Window | None = None
    dropoff_window: Window | None = None

    def __post_init__(self) -> None:
        _check_id(self.id, f"task {short_repr(self.id)}")
        where = f"task {self.id!r}"
        object.__setattr__(self, "pickup", _point(self.pickup, f"{where}: pickup"))
        object.__setattr__(self, "dropoff", _point(self.dropoff, f"{where}: dropoff"))
        object.__setattr__(self, "skills", _skills(self.skills, where))
        for name in ("pickup_service", "dropoff_service", "release"):
            object.__setattr__(self, name, _seconds(getattr(self, name), f"{where}: {name}"))
        object.__setattr__(self, "demand", _load(self.demand, f"{where}: demand", positive=False))
        for name in ("pickup_window", "dropoff_window"):
            object.__setattr__(self, name, _window(getattr(self, name), f"{where}: {name}"))

    @property
    def is_classic(self) -> bool:
        """True when demand and both windows are at their defaults."""
        return self.demand == 1.0 and self.pickup_window is None and self.dropoff_window is None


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
    _is_classic: bool = field(init=False, repr=False, compare=False)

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
        classic = all(r.is_classic for r in robots) and all(t.is_classic for t in tasks)
        object.__setattr__(self, "_is_classic", classic)
        if not classic:
            _check_loads(robots, tasks)

    @property
    def is_classic(self) -> bool:
        """True when every robot and task field of the full model is at its default.

        That is today's model: each robot carries one item at a time (every
        demand and capacity 1), no time windows, open routes, no shifts.
        Solvers may then take their fast capacity-1 path.
        """
        return self._is_classic

    def full_model_fields(self) -> list[str]:
        """Fields of the full model set off their default, one example each.

        E.g. ``["capacity (robot 'r0': 200)", "pickup_window (task 't1': [0, 50])"]``;
        empty for a classic problem. Solvers that do not model a field name it
        when they refuse.
        """
        found: dict[str, str] = {}
        for r in self.robots:
            for name, off in (
                ("capacity", r.capacity != 1.0),
                ("end", r.end is not None),
                ("shift", r.shift is not None),
            ):
                if off and name not in found:
                    found[name] = f"{name} (robot {r.id!r}: {_show(getattr(r, name))})"
        for t in self.tasks:
            for name, off in (
                ("demand", t.demand != 1.0),
                ("pickup_window", t.pickup_window is not None),
                ("dropoff_window", t.dropoff_window is not None),
            ):
                if off and name not in found:
                    found[name] = f"{name} (task {t.id!r}: {_show(getattr(t, name))})"
        return list(found.values())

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


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{x:g}" for x in value) + "]"
    return f"{value:g}"


def _check_loads(robots: Sequence[Robot], tasks: Sequence[Task]) -> None:
    """Every task fits on some robot that has its skills."""
    for t in tasks:
        fits = [r.capacity for r in robots if set(t.skills) <= set(r.skills)]
        if t.demand > max(fits):
            raise InputError(
                f"task {t.id!r}: demand {t.demand:g} is more than any robot that may do it "
                f"carries (largest capacity {max(fits):g})"
            )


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
                rd.get("capacity", 1.0),
                rd.get("end"),
                rd.get("shift"),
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
                td.get("demand", 1.0),
                td.get("pickup_window"),
                td.get("dropoff_window"),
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
        if r.capacity != 1.0:
            rd["capacity"] = r.capacity
        if r.end is not None:
            rd["end"] = list(r.end)
        if r.shift is not None:
            rd["shift"] = list(r.shift)
        robots.append(rd)
    tasks = []
    for t in problem.tasks:
        td: dict[str, Any] = {"id": t.id, "pickup": list(t.pickup), "dropoff": list(t.dropoff)}
        if t.skills:
            td["skills"] = list(t.skills)
        for name in ("pickup_service", "dropoff_service", "release"):
            if getattr(t, name):
                td[name] = getattr(t, name)
        if t.demand != 1.0:
            td["demand"] = t.demand
        for name in ("pickup_window", "dropoff_window"):
            if getattr(t, name) is not None:
                td[name] = list(getattr(t, name))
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
