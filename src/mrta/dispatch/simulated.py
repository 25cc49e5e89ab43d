"""Execution in the ir-sim fleet simulator: bodies, acceleration limits, traffic.

:class:`SimulatedFleet` is the second executor of a
:class:`~mrta.dispatch.Dispatcher`. Every step (``SimConfig.dt``) each robot
follows the shortest collision-free path to the stop the dispatcher names,
with the simulator's follower and traffic rules (:mod:`mrta.sim.engine`:
waiting in its lane, yielding, driving around standing robots); ir-sim
integrates the motion and counts contacts. A robot reports
``reached_pickup`` when it is within the goal tolerance of the pickup and
``delivered`` when the drop-off's service time has passed. A robot that
makes no progress for ``stuck_time`` seconds is reported to the dispatcher
as failed, so its work moves to the others.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from mrta.errors import UnreachableError
from mrta.geodesic import shortest_path
from mrta.sim.config import SimConfig
from mrta.sim.engine import (
    _advance,
    _count_contacts,
    _step_world,
    _traffic_commands,
    obstacles_from_grid,
)
from mrta.sim.follower import Leg
from mrta.sim.result import SimEvent
from mrta.sim.traffic import MOVING, Agent, Fleet
from mrta.sim.world import IrsimWorld

if TYPE_CHECKING:
    from mrta.dispatch.dispatcher import Dispatcher, Stop
    from mrta.maps import FreeSpace

Point = tuple[float, float]


class SimulatedFleet:
    """Drive a dispatcher's plans in ir-sim on a map.

    Parameters
    ----------
    dispatcher
        The dispatcher whose plans are driven.
    space
        The inflated map: walls for the simulator, paths around them.
    config
        Simulator settings (TurtleBot3 Burger defaults; its dwell times are
        not used, the tasks' service times are).
    """

    def __init__(
        self, dispatcher: Dispatcher, space: FreeSpace, config: SimConfig | None = None
    ) -> None:
        self.dispatcher = dispatcher
        self.space = space
        self.cfg = config if config is not None else SimConfig()
        self.time = dispatcher.now
        robots = dispatcher.robots
        self._agents = [
            Agent(k, r.id, [], r.speed if self.cfg.max_speed is None else self.cfg.max_speed)
            for k, r in enumerate(robots)
        ]
        for a in self._agents:
            a.mode, a.completion = "done", 0.0
        self._stops: list[Stop | None] = [None] * len(robots)
        self._deliver: list[str | None] = [None] * len(robots)  # drop-off in service
        self._busy = [0.0] * len(robots)
        self.obstacles = obstacles_from_grid(space)
        x0, x1, y0, y1 = space.grid.bounds
        self._world = IrsimWorld(
            [(r.start[0], r.start[1], self.cfg.start_yaw or 0.0) for r in robots],
            [a.vmax for a in self._agents],
            radius=self.cfg.radius,
            max_angular=self.cfg.max_angular,
            accel=self.cfg.accel,
            angular_accel=self.cfg.angular_accel,
            dt=self.cfg.dt,
            bounds=(x0 - 1.0, x1 + 1.0, y0 - 1.0, y1 + 1.0),
            obstacles=self.obstacles,
        )
        self._fleet = Fleet(self._agents, self.cfg, self.obstacles)
        self._state = self._world.states()
        self._contacts: list[set[str]] = [set() for _ in robots]
        self.collisions = 0
        self.stuck: list[dict[str, Any]] = []

    # ------------------------------------------------------------------ queries
    def positions(self) -> dict[str, Point]:
        """Where every robot is now."""
        return {
            a.rid: (float(self._state[a.k, 0]), float(self._state[a.k, 1])) for a in self._agents
        }

    def distances(self) -> dict[str, float]:
        """Metres each robot has driven."""
        return {a.rid: a.distance for a in self._agents}

    def busy_times(self) -> dict[str, float]:
        """Seconds each robot spent driving, waiting in traffic or at a stop."""
        return {a.rid: self._busy[a.k] for a in self._agents}

    def report(self) -> dict[str, Any]:
        """Collisions, waiting and robots reported stuck, for RUN.json."""
        return {
            "collisions": self.collisions,
            "waiting_s": {a.rid: round(a.waiting_time, 6) for a in self._agents},
            "stuck": list(self.stuck),
        }

    def next_event_time(self) -> float | None:
        """The next step while any robot drives or serves (``None``: all stand)."""
        self._sync()
        if any(a.mode not in ("done", "stuck") for a in self._agents):
            return self.time + self.cfg.dt
        return None

    def close(self) -> None:
        """End the simulator."""
        self._world.close()

    # ------------------------------------------------------------------- stepping
    def advance_to(self, t: float) -> list[dict[str, Any]]:
        """Step the simulator up to time ``t``; return the pickups and drop-offs seen."""
        events: list[dict[str, Any]] = []
        dt = self.cfg.dt
        while self.time + dt <= t + 1e-9:
            self._sync()
            self._step(events)
        self._sync()
        for a in self._agents:
            if a.mode == MOVING:
                x, y = self._state[a.k, :2]
                self.dispatcher.position(a.rid, (float(x), float(y)), self.time)
        return events

    def _step(self, events: list[dict[str, Any]]) -> None:
        cfg, d, t = self.cfg, self.dispatcher, self.time
        xy, yaw = self._state[:, :2], self._state[:, 2]
        for a in self._agents:
            if a.mode in ("done", "stuck"):
                continue
            stop = self._stops[a.k]
            assert stop is not None
            svc = stop.service_s
            before = a.mode
            seen: list[SimEvent] = []
            _advance(a, t, xy, yaw, {"pickup": svc, "dropoff": svc}, cfg, seen, self._agents)
            if seen:  # arrived at the stop
                if stop.kind == "pickup":
                    d.reached_pickup(a.rid, stop.task, t)
                    events.append({"time": t, "robot": a.rid, "task": stop.task, "type": "pickup"})
                else:
                    self._deliver[a.k] = stop.task
            if self._deliver[a.k] is not None and a.mode == "done" and before != "done":
                task = self._deliver[a.k]
                assert task is not None
                self._deliver[a.k] = None
                d.delivered(a.rid, task, t)
                events.append({"time": t, "robot": a.rid, "task": task, "type": "dropoff"})
            if a.mode == MOVING and t - a.last_progress > cfg.stuck_time:
                block = self._fleet.block_report(a.k, xy)
                self.stuck.append({"robot": a.rid, "time": t, "task": stop.task, **block})
                a.mode = "stuck"
                d.fail(a.rid, t, (float(xy[a.k, 0]), float(xy[a.k, 1])))
            self._sync()
        commands, _ = _traffic_commands(self._fleet, t, xy, yaw, cfg)
        for a in self._agents:
            if a.mode not in ("done", "stuck"):
                self._busy[a.k] += cfg.dt
        self._state = _step_world(self._world, self._agents, self._state, commands)
        self._contacts, self.collisions = _count_contacts(
            self._world, self._agents, self._contacts, self.collisions
        )
        self.time = round(t + cfg.dt, 9)

    def _sync(self) -> None:
        """Follow the dispatcher: new stops, failures, recoveries."""
        d = self.dispatcher
        for a in self._agents:
            status = d.status(a.rid)
            if status == "failed":
                a.mode, a.detour, a.detour_kind = "stuck", [], None
                self._stops[a.k], self._deliver[a.k] = None, None
                continue
            if a.mode == "dwell" or self._deliver[a.k] is not None:
                continue  # at a stop: its service ends first
            stop = d.next_stop(a.rid)
            if a.mode == "stuck" or stop != self._stops[a.k]:
                self._start(a, stop)

    def _start(self, a: Agent, stop: Stop | None) -> None:
        self._stops[a.k] = stop
        a.detour, a.detour_kind, a.hold_for = [], None, None
        a.rejoin, a.rejoin_via = None, []  # the new leg starts where it stands
        if stop is None:
            a.mode, a.completion = "done", self.time
            return
        here = (float(self._state[a.k, 0]), float(self._state[a.k, 1]))
        try:
            pts = [tuple(map(float, p)) for p in shortest_path(self.space, here, stop.point)]
        except UnreachableError:
            pts = [here, stop.point]
        except ValueError:  # pushed off the free space by traffic: head straight back
            pts = [here, stop.point]
        a.legs = [Leg.through([(p[0], p[1]) for p in pts], stop.kind, stop.task)]
        a.rest = [0.0]
        a.leg, a.s = 0, 0.0
        a.mode, a.completion = MOVING, None
        a.best_remaining, a.last_progress = math.inf, self.time
