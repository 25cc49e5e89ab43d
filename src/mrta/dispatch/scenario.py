"""Dynamic instances: tasks with release times and robots that fail and recover.

A dynamic instance is an instance file (see :mod:`mrta.problem`) whose tasks
may carry ``"release"`` (seconds, default 0) and with a top-level
``"events"`` list of robot failures and recoveries::

    {"robots": [...],
     "tasks": [{"id": "t0", "pickup": [1, 2], "dropoff": [3, 4], "release": 12.5}],
     "events": [{"time": 200, "robot": "r1", "type": "fail"},
                {"time": 400, "robot": "r1", "type": "recover"}]}

:func:`stream_scenario` draws one: Poisson arrivals at a rate, optionally on
a map and with robot failures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mrta.errors import InputError
from mrta.generate import PAPER_SIZE, PAPER_STARTS, check_seed
from mrta.limits import check_name, seconds, short_repr
from mrta.problem import (
    DEFAULT_SPEED_MPS,
    Problem,
    Robot,
    Task,
    problem_from_dict,
    problem_to_dict,
    read_json,
)

if TYPE_CHECKING:
    from mrta.maps import FreeSpace

#: Kinds of fleet event.
EVENT_TYPES = ("fail", "recover")


@dataclass(frozen=True)
class FleetEvent:
    """A robot fails or recovers at ``time`` seconds."""

    time: float
    robot: str
    type: str


@dataclass(frozen=True)
class DynamicInstance:
    """Robots, tasks with release times (``Task.release``), and fleet events.

    Attributes
    ----------
    problem
        Robots and every task of the run.
    events
        Failures and recoveries, in time order (checked: known robots, a
        robot fails only while up and recovers only while down).
    """

    problem: Problem
    events: tuple[FleetEvent, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "events", _check_events(self.problem, self.events))

    @property
    def name(self) -> str:
        """The instance name."""
        return self.problem.name

    @property
    def releases(self) -> dict[str, float]:
        """Release time (s) of each task id."""
        return {t.id: t.release for t in self.problem.tasks}

    def release_order(self) -> list[Task]:
        """Tasks by release time (file order among equal times)."""
        tasks = self.problem.tasks
        return [tasks[k] for k in sorted(range(len(tasks)), key=lambda k: (tasks[k].release, k))]


def _check_time(value: Any, where: str) -> float:
    """A time in seconds, checked as every time of an instance is (:func:`mrta.limits.seconds`)."""
    return seconds(value, where)


def _check_events(problem: Problem, events: Any) -> tuple[FleetEvent, ...]:
    for k, ev in enumerate(events):  # times first: they are sorted on
        _check_time(ev.time, f"events[{k}]: time")
    ordered = sorted(enumerate(events), key=lambda e: (e[1].time, e[0]))
    down: dict[str, bool] = {}
    for k, ev in ordered:
        where = f"events[{k}]"
        check_name(ev.robot, f"{where}: robot")
        try:
            problem.robot_index(ev.robot)
        except KeyError:
            raise InputError(f"{where}: unknown robot {ev.robot!r}") from None
        if not isinstance(ev.type, str) or ev.type not in EVENT_TYPES:
            raise InputError(
                f"{where}: type must be 'fail' or 'recover', got {short_repr(ev.type)}"
            )
        _check_time(ev.time, f"{where}: time")
        if ev.type == "fail" and down.get(ev.robot):
            raise InputError(
                f"{where}: robot {ev.robot!r} fails at {ev.time} s but has failed already"
            )
        if ev.type == "recover" and not down.get(ev.robot):
            raise InputError(
                f"{where}: robot {ev.robot!r} recovers at {ev.time} s but has not failed"
            )
        down[ev.robot] = ev.type == "fail"
    return tuple(ev for _, ev in ordered)


def dynamic_from_dict(data: Any) -> DynamicInstance:
    """Build a :class:`DynamicInstance` from parsed JSON (one-line errors)."""
    if not isinstance(data, Mapping):
        raise InputError(f"instance must be a JSON object, got {type(data).__name__}")
    data = dict(data)
    raw_events = data.pop("events", [])
    if not isinstance(raw_events, list):
        raise InputError("instance 'events' must be a list")
    problem = problem_from_dict(data)
    events = []
    for k, ed in enumerate(raw_events):
        where = f"events[{k}]"
        if not isinstance(ed, Mapping):
            raise InputError(f"{where}: expected an object, got {short_repr(ed)}")
        unknown = sorted(set(ed) - {"time", "robot", "type"})
        if unknown:
            raise InputError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}")
        for key in ("time", "robot", "type"):
            if key not in ed:
                raise InputError(f"{where}: missing field {key!r}")
        events.append(
            FleetEvent(_check_time(ed["time"], f"{where}: time"), ed["robot"], ed["type"])
        )
    return DynamicInstance(problem, tuple(events))


def dynamic_to_dict(instance: DynamicInstance) -> dict[str, Any]:
    """Inverse of :func:`dynamic_from_dict`."""
    out = problem_to_dict(instance.problem)
    out["events"] = [{"time": e.time, "robot": e.robot, "type": e.type} for e in instance.events]
    return out


def read_dynamic(path: str | Path) -> DynamicInstance:
    """Read a dynamic instance file (a plain instance file reads as all tasks released at 0)."""
    return dynamic_from_dict(read_json(path, "instance"))


def write_dynamic(instance: DynamicInstance, path: str | Path) -> None:
    """Write a dynamic instance file."""
    Path(path).write_text(json.dumps(dynamic_to_dict(instance), indent=2) + "\n", encoding="utf-8")


def stream_scenario(
    rate: float,
    duration: float,
    seed: int,
    *,
    num_robots: int = 3,
    grid: FreeSpace | None = None,
    failures: int = 0,
    downtime: float = 200.0,
    speed: float = DEFAULT_SPEED_MPS,
) -> DynamicInstance:
    """Tasks arriving as a Poisson stream while the fleet works.

    Parameters
    ----------
    rate
        Arrivals per second.
    duration
        Seconds during which tasks arrive (releases lie in ``[0, duration)``).
    seed
        Seed of the random generator.
    num_robots
        Fleet size. Three robots start at the paper's starts (0,0), (5,0),
        (0,4); other sizes start at uniform random free points.
    grid
        Optional inflated map: every point lies in its free space, in the
        region the robots can reach. Points are drawn in the paper's
        10 m x 15 m area (the map's extent when it is smaller).
    failures
        Number of distinct robots that fail once, at a uniform time in the
        first 70 % of ``duration``, and recover ``downtime`` seconds later.
    downtime
        Seconds a failed robot stays down.
    speed
        Speed of every robot in m/s.

    Raises
    ------
    InputError
        For a rate or duration that is not positive, more failures than robots,
        or a map without reachable free space.

    Examples
    --------
    >>> inst = stream_scenario(0.05, 400, seed=1, failures=1)
    >>> inst.problem.num_robots, len(inst.events)
    (3, 2)
    """
    for name, value in (("rate", rate), ("duration", duration), ("downtime", downtime)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{name} must be a positive number, got {value}")
    if num_robots < 1:
        raise InputError(f"need at least 1 robot, got {num_robots}")
    if not 0 <= failures <= num_robots:
        raise InputError(f"failures must lie in 0..{num_robots} (one per robot), got {failures}")
    rng = np.random.default_rng(check_seed(seed))
    width, height = PAPER_SIZE
    x0, y0 = 0.0, 0.0
    if grid is not None:
        gx0, gx1, gy0, gy1 = grid.grid.bounds
        x0, y0 = max(0.0, gx0), max(0.0, gy0)
        width, height = min(width, gx1 - x0), min(height, gy1 - y0)
    sample = _sampler(rng, (x0, y0, width, height), grid)
    if num_robots == 3:
        starts = [(float(x), float(y)) for x, y in PAPER_STARTS]
        if grid is not None:
            for k, s in enumerate(starts):
                grid.check_point(s, f"robot 'r{k}': start")
    else:
        starts = [(float(x), float(y)) for x, y in sample(num_robots, None)]
    robots = tuple(Robot(f"r{i}", s, speed) for i, s in enumerate(starts))
    gaps = rng.exponential(1.0 / rate, size=max(16, int(3 * rate * duration) + 16))
    times = np.cumsum(gaps)
    while times[-1] < duration:
        times = np.concatenate([times, times[-1] + np.cumsum(rng.exponential(1.0 / rate, 64))])
    times = np.round(times[times < duration], 3)
    pts = sample(2 * len(times), [r.start for r in robots]).reshape(-1, 4)
    tasks = tuple(
        Task(f"t{j}", (p[0], p[1]), (p[2], p[3]), release=float(at))
        for j, (p, at) in enumerate(zip(pts, times, strict=True))
    )
    events: list[FleetEvent] = []
    for k in sorted(rng.choice(num_robots, size=failures, replace=False).tolist()):
        at = round(float(rng.uniform(0.0, 0.7 * duration)), 3)
        events += [FleetEvent(at, f"r{k}", "fail"), FleetEvent(at + downtime, f"r{k}", "recover")]
    map_tag = "" if grid is None else "-map"
    name = f"stream-{num_robots}r-{rate:g}per_s-{duration:g}s-s{seed}{map_tag}"
    problem = Problem(robots, tasks, name)
    return DynamicInstance(problem, tuple(events))


def _sampler(
    rng: np.random.Generator, area: tuple[float, float, float, float], grid: FreeSpace | None
) -> Any:
    """``sample(k, anchors)``: ``k`` points uniform in ``area`` (free and reachable on a map)."""
    x0, y0, w, h = area

    def sample(k: int, anchors: list[tuple[float, float]] | None) -> np.ndarray:
        if grid is None:
            pts: np.ndarray = np.round(
                rng.random((k, 2)) * np.array([w, h]) + np.array([x0, y0]), 3
            )
            return pts
        labels = grid.components()
        g = grid.grid
        if anchors:
            allowed = {int(labels[g.cell_of(*a)]) for a in anchors}
        else:  # the largest free region
            lab, counts = np.unique(labels[labels > 0], return_counts=True)
            if len(lab) == 0:
                raise InputError("the map has no free space")
            allowed = {int(lab[np.argmax(counts)])}
        got: list[np.ndarray] = []
        num = 0
        for _ in range(1000):
            if num >= k:
                break
            cand = np.round(
                rng.random((max(64, 2 * k), 2)) * np.array([w, h]) + np.array([x0, y0]), 3
            )
            ok = grid.free_mask(cand)
            rc = np.floor(g.to_cells(cand[ok])).astype(np.int64)
            good = cand[ok][np.isin(labels[rc[:, 1], rc[:, 0]], list(allowed))]
            got.append(good)
            num += len(good)
        if num < k:
            raise InputError("the map has (almost) no free space reachable from the robots")
        out: np.ndarray = np.concatenate(got)[:k]
        return out

    return sample
