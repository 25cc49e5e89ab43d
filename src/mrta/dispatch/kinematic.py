"""Exact kinematic execution: robots drive their routes at their own speed.

:class:`KinematicFleet` is one executor of a :class:`~mrta.dispatch.Dispatcher`
(the dispatcher knows none): it moves each robot along a path to the stop
the dispatcher names (:meth:`~mrta.dispatch.Dispatcher.next_stop`) at the
robot's constant speed, dwells for the stop's service time, and reports
``reached_pickup`` on arrival at a pickup and ``delivered`` once the drop-off
service has ended. Events are computed exactly (no time step) and fed to the
dispatcher in time order, so a run is fast and reproducible.

Paths are straight lines, or whatever ``paths(a, b)`` returns (e.g. the
shortest collision-free path on a map, :func:`mrta.geodesic.shortest_path`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mrta.errors import InputError
from mrta.problem import _point

if TYPE_CHECKING:
    from mrta.dispatch.dispatcher import Dispatcher, Stop

Point = tuple[float, float]
#: ``paths(a, b)``: points from ``a`` to ``b`` (both included) that a robot drives through.
PathFunction = Callable[[Point, Point], Sequence[Sequence[float]]]


@dataclass
class _Mover:
    rid: str
    speed: float
    position: Point
    free_at: float = 0.0  # the robot's ready time: it stands until then
    stop: Stop | None = None
    path: list[Point] = field(default_factory=list)  # points still to drive through
    dwell_end: float | None = None
    dwell_kind: str | None = None
    failed: bool = False
    distance: float = 0.0
    busy_s: float = 0.0

    def remaining(self) -> float:
        pts = [self.position, *self.path]
        return float(sum(math.dist(a, b) for a, b in itertools.pairwise(pts)))


class KinematicFleet:
    """Drive a dispatcher's plans exactly, robot by robot, at each robot's speed.

    Parameters
    ----------
    dispatcher
        The dispatcher whose plans are driven and that receives the events.
    starts
        Start position of each robot (default: the robots' ``start``).
    paths
        ``paths(a, b)`` giving the points a robot drives through from ``a``
        to ``b`` (default: a straight line).
    driven
        Metres each robot has driven already (default 0), e.g. when a fleet
        is taken up again from a stored state.

    Examples
    --------
    >>> from mrta.dispatch import Dispatcher
    >>> from mrta.problem import Robot, Task
    >>> d = Dispatcher([Robot("r0", (0, 0), speed=1.0)], policy="insertion")
    >>> fleet = KinematicFleet(d)
    >>> _ = d.release(Task("t0", (3, 4), (3, 0)), 0.0)
    >>> [(e["time"], e["type"]) for e in fleet.advance_to(20.0)]
    [(5.0, 'pickup'), (9.0, 'dropoff')]
    """

    def __init__(
        self,
        dispatcher: Dispatcher,
        starts: Mapping[str, Sequence[float]] | None = None,
        paths: PathFunction | None = None,
        driven: Mapping[str, float] | None = None,
    ) -> None:
        self.dispatcher = dispatcher
        self._paths = paths
        self.time = dispatcher.now
        starts = dict(starts or {})
        known = {r.id for r in dispatcher.robots}
        unknown = sorted(set(starts) - known)
        if unknown:
            raise InputError(f"starts name unknown robot(s) {', '.join(map(repr, unknown))}")
        self._movers = {
            r.id: _Mover(
                r.id, r.speed, _point(starts.get(r.id, r.start), f"robot {r.id!r}: start"), r.ready
            )
            for r in dispatcher.robots
        }
        for rid, metres in (driven or {}).items():
            if rid not in self._movers:
                raise InputError(f"driven names unknown robot {rid!r}")
            self._movers[rid].distance = float(metres)
        for r in dispatcher.robots:  # tell the dispatcher where robots start elsewhere
            here = self._movers[r.id].position
            if here != r.start and dispatcher.status(r.id) != "failed":
                dispatcher.position(r.id, here, self.time)

    def positions(self) -> dict[str, Point]:
        """Where every robot is now."""
        return {rid: m.position for rid, m in self._movers.items()}

    def distances(self) -> dict[str, float]:
        """Metres each robot has driven."""
        return {rid: m.distance for rid, m in self._movers.items()}

    def busy_times(self) -> dict[str, float]:
        """Seconds each robot has spent driving or at a stop."""
        return {rid: m.busy_s for rid, m in self._movers.items()}

    def next_event_time(self) -> float | None:
        """When the next arrival or end of service happens (``None``: all robots stand)."""
        self._sync()
        times = [t for m in self._movers.values() if (t := self._event_time(m)) is not None]
        return min(times) if times else None

    def advance_to(self, t: float) -> list[dict[str, Any]]:
        """Move the fleet to time ``t``, feeding arrivals and deliveries to the dispatcher.

        Returns the events that happened, in time order, as dicts with
        ``time``, ``robot``, ``task`` and ``type`` (``pickup`` or ``dropoff``).
        At the end the dispatcher gets the position of every driving robot.

        Raises
        ------
        InputError
            If ``t`` lies before the fleet's current time.
        """
        if not math.isfinite(t) or t < self.time - 1e-9:
            raise InputError(f"cannot advance the fleet to {t} s: it is at {self.time} s already")
        events: list[dict[str, Any]] = []
        while True:
            self._sync()
            due = [
                (et, k, m)
                for k, m in enumerate(self._movers.values())
                if (et := self._event_time(m)) is not None and et <= t
            ]
            if not due:
                break
            et, _, mover = min(due, key=lambda e: (e[0], e[1]))
            self._move_all(et)
            event = self._handle(mover, et)
            if event is not None:
                events.append(event)
        self._move_all(t)
        self._sync()
        for m in self._movers.values():
            if m.stop is not None and m.dwell_end is None and not m.failed:
                self.dispatcher.position(m.rid, m.position, self.time)
        return events

    # ---------------------------------------------------------------- internals
    def _event_time(self, m: _Mover) -> float | None:
        if m.failed:
            return None
        if m.dwell_end is not None:
            return m.dwell_end
        if m.stop is None:
            return None
        return max(self.time, m.free_at) + m.remaining() / m.speed

    def _sync(self) -> None:
        """Follow the dispatcher: new stops, failures, recoveries."""
        d = self.dispatcher
        for m in self._movers.values():
            failed = d.status(m.rid) == "failed"
            if failed:
                m.failed, m.stop, m.path = True, None, []
                m.dwell_end = m.dwell_kind = None
                continue
            m.failed = False
            if m.dwell_end is not None:
                if m.dwell_kind == "dropoff" or d.status(m.rid) == "carrying":
                    continue  # mid-service: the stop cannot change
                m.dwell_end = m.dwell_kind = None
            stop = d.next_stop(m.rid)
            if stop == m.stop:
                continue
            m.stop = stop
            m.path = [] if stop is None else self._path(m.position, stop.point)

    def _path(self, a: Point, b: Point) -> list[Point]:
        if self._paths is None or a == b:
            return [b]
        pts = [(float(p[0]), float(p[1])) for p in self._paths(a, b)]
        return [*pts[1:-1], b]

    def _move_all(self, t: float) -> None:
        dt = t - self.time
        if dt <= 0:
            return
        for m in self._movers.values():
            if m.failed:
                continue
            if m.dwell_end is not None:
                m.busy_s += dt
                continue
            if m.stop is None:
                continue
            drive = t - max(self.time, m.free_at)
            if drive > 0:
                m.busy_s += drive
                self._drive(m, m.speed * drive)
        self.time = t

    @staticmethod
    def _drive(m: _Mover, length: float) -> None:
        while m.path and length > 0:
            nxt = m.path[0]
            seg = math.dist(m.position, nxt)
            if seg <= length + 1e-12:
                m.distance += seg
                length -= seg
                m.position = nxt
                m.path.pop(0)
            else:
                f = length / seg
                x = m.position[0] + f * (nxt[0] - m.position[0])
                y = m.position[1] + f * (nxt[1] - m.position[1])
                m.distance += length
                m.position = (x, y)
                length = 0.0

    def _handle(self, m: _Mover, t: float) -> dict[str, Any] | None:
        """An arrival or an end of service of robot ``m`` at ``t``; the event to report."""
        d = self.dispatcher
        stop = m.stop
        assert stop is not None
        if m.dwell_end is None and stop.kind == "listen":  # an idle robot at its post
            m.path, m.position, m.stop = [], stop.point, None
            d.position(m.rid, stop.point, t)
            return None
        if m.dwell_end is None:  # arrival
            m.path = []
            m.position = stop.point
            m.dwell_end, m.dwell_kind = t + stop.service_s, stop.kind
            if stop.kind == "pickup":
                d.reached_pickup(m.rid, stop.task, t)
                if stop.service_s <= 0:
                    m.dwell_end = m.dwell_kind = m.stop = None
                return {"time": t, "robot": m.rid, "task": stop.task, "type": "pickup"}
            if stop.service_s > 0:
                return None
        # end of service
        kind = m.dwell_kind
        m.dwell_end = m.dwell_kind = m.stop = None
        if kind == "dropoff":
            d.delivered(m.rid, stop.task, t)
            return {"time": t, "robot": m.rid, "task": stop.task, "type": "dropoff"}
        return None


__all__ = ["KinematicFleet", "PathFunction"]
