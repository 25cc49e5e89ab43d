"""Play a dynamic instance: releases and fleet events in simulated time, plans executed.

:func:`run_dispatch` merges the instance's task releases, its fleet events
and the dispatcher's own wake-ups (the ``batch`` policy) into one timeline.
Before each of them the executor drives the fleet up to that time, feeding
the dispatcher the arrivals and deliveries it sees; after the last one it
drives on until every robot stands still. Tasks still undone then are
reported with the reason (:meth:`~mrta.dispatch.Dispatcher.close`), so no
task is ever lost silently.

The executor is a seam: anything with ``advance_to``, ``next_event_time``,
``positions``, ``distances`` and ``busy_times`` (the kinematic fleet, the
ir-sim fleet) runs the same loop.
"""

from __future__ import annotations

import csv
import json
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mrta.dispatch.dispatcher import Dispatcher
from mrta.dispatch.scenario import DynamicInstance

Point = tuple[float, float]


class Executor(Protocol):
    """What :func:`run_dispatch` needs of whoever drives the robots."""

    def advance_to(self, t: float) -> list[dict[str, Any]]:
        """Drive to time ``t``, reporting events to the dispatcher; return them."""
        ...  # pragma: no cover - protocol

    def next_event_time(self) -> float | None:
        """When the next arrival or delivery happens, if any robot is busy."""
        ...  # pragma: no cover - protocol

    def positions(self) -> dict[str, Point]:
        """Every robot's position now."""
        ...  # pragma: no cover - protocol

    def distances(self) -> dict[str, float]:
        """Metres driven by each robot."""
        ...  # pragma: no cover - protocol

    def busy_times(self) -> dict[str, float]:
        """Seconds each robot spent driving or at a stop."""
        ...  # pragma: no cover - protocol


@dataclass
class Snapshot:
    """Positions and task states at one time, for pictures."""

    time: float
    positions: dict[str, Point]
    waiting: list[Point]  # pickups of tasks released but not picked
    carrying: dict[str, str]


@dataclass
class RunResult:
    """What happened in a dispatch run, as written to RUN.json."""

    instance: str
    policy: str
    objective: str
    executor: str
    settings: dict[str, Any]
    tasks: list[dict[str, Any]]
    robots: list[dict[str, Any]]
    stops: list[dict[str, Any]]
    end_time_s: float
    wall_s: float
    interrupted: bool
    num_unreleased: int
    dispatcher_metrics: dict[str, Any]
    executor_report: dict[str, Any] = field(default_factory=dict)
    snapshots: list[Snapshot] = field(default_factory=list, repr=False)

    def metrics(self) -> dict[str, Any]:
        """Delivery and wait times, makespan, distance, re-plans, latency, losses."""
        done = [t for t in self.tasks if t["status"] == "delivered"]
        delivery = [t["dropoff_s"] - t["release_s"] for t in done]
        waits = [t["pickup_s"] - t["release_s"] for t in self.tasks if t["pickup_s"] is not None]
        lost = [t["id"] for t in self.tasks if t["status"] != "delivered" and not t.get("reason")]
        dm = self.dispatcher_metrics

        def stat(values: Sequence[float], fn: Callable[[Any], Any]) -> float | None:
            return float(fn(values)) if len(values) else None

        return {
            "num_tasks": len(self.tasks) + self.num_unreleased,
            "num_released": len(self.tasks),
            "num_delivered": len(done),
            "num_rejected": sum(t["status"] == "rejected" for t in self.tasks),
            "num_undelivered": sum(t["status"] == "undelivered" for t in self.tasks),
            "num_unreleased": self.num_unreleased,
            "lost_tasks": len(lost),
            "mean_delivery_s": stat(delivery, np.mean),
            "p95_delivery_s": stat(delivery, lambda v: np.percentile(v, 95)),
            "mean_wait_s": stat(waits, np.mean),
            "makespan_s": max((t["dropoff_s"] for t in done), default=0.0),
            "total_distance_m": float(sum(r["distance_m"] for r in self.robots)),
            "num_replans": dm["num_replans"],
            "replan_latency_s": dm["replan_latency_s"],
            "num_reassignments": dm["num_reassignments"],
            # decentralised policies: rounds and messages per event, duplicate trips
            **({"decentral": dm["decentral"]} if "decentral" in dm else {}),
        }

    def to_dict(self) -> dict[str, Any]:
        """RUN.json content."""
        return {
            "instance": self.instance,
            "policy": self.policy,
            "objective": self.objective,
            "executor": self.executor,
            "settings": self.settings,
            "interrupted": self.interrupted,
            "end_time_s": self.end_time_s,
            "wall_s": self.wall_s,
            "metrics": self.metrics(),
            "executor_report": self.executor_report,
            "robots": self.robots,
            "tasks": self.tasks,
            "stops": self.stops,
        }

    def write(self, path: str | Path) -> None:
        """Write RUN.json."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    def write_csv(self, path: str | Path) -> None:
        """One row per task: id, status, robot, release/pickup/drop-off times, delivery, reason."""
        cols = ["id", "status", "robot", "release_s", "pickup_s", "dropoff_s", "delivery_s"]
        with Path(path).open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([*cols, "reassignments", "reason"])
            for t in self.tasks:
                delivery = t["dropoff_s"] - t["release_s"] if t["dropoff_s"] is not None else None
                row = {**t, "delivery_s": delivery}
                w.writerow([_cell(row[c]) for c in cols] + [t["reassignments"], t["reason"] or ""])


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.3f}"
    return "" if v is None else v


def run_dispatch(
    instance: DynamicInstance,
    dispatcher: Dispatcher,
    executor: Executor,
    *,
    executor_name: str = "kinematic",
    on_progress: Callable[[float, int, int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    snapshot_every: float | None = None,
) -> RunResult:
    """Play ``instance`` through ``dispatcher``, with ``executor`` driving the robots.

    Parameters
    ----------
    instance
        Robots, tasks with release times, fleet events.
    dispatcher, executor
        A fresh dispatcher for ``instance.problem.robots`` and its executor.
    executor_name
        Written into the result.
    on_progress
        Called as ``on_progress(sim_time, num_settled, num_tasks)``.
    should_stop
        Polled between events; when it returns True the run stops and every
        task not yet done is reported as interrupted (Ctrl-C).
    snapshot_every
        Record positions every this many simulated seconds (for a GIF).

    Examples
    --------
    >>> from mrta.dispatch import Dispatcher, KinematicFleet
    >>> from mrta.dispatch.scenario import stream_scenario
    >>> inst = stream_scenario(0.02, 300, seed=2)
    >>> d = Dispatcher(inst.problem.robots, policy="insertion")
    >>> run = run_dispatch(inst, d, KinematicFleet(d))
    >>> run.metrics()["lost_tasks"], run.metrics()["num_delivered"] == len(inst.problem.tasks)
    (0, True)
    """
    wall0 = _time.perf_counter()
    releases = instance.release_order()
    events = list(instance.events)
    total = len(releases)
    k_rel = k_ev = 0
    stops: list[dict[str, Any]] = []
    snapshots: list[Snapshot] = []
    next_snap = 0.0 if snapshot_every else math.inf
    interrupted = False
    now = 0.0
    idle_ticks = 0

    def settled() -> int:
        m = dispatcher.metrics()
        return int(m["num_delivered"] + m["num_rejected"])

    def drive(t: float) -> None:
        nonlocal next_snap
        while next_snap <= t:
            stops.extend(executor.advance_to(next_snap))
            snapshots.append(_snapshot(dispatcher, executor, next_snap))
            assert snapshot_every is not None
            next_snap += snapshot_every
        stops.extend(executor.advance_to(t))

    while True:
        if should_stop is not None and should_stop():
            interrupted = True
            break
        t_rel = releases[k_rel].release if k_rel < total else math.inf
        t_ev = events[k_ev].time if k_ev < len(events) else math.inf
        wake = dispatcher.next_wakeup()
        if wake is not None and t_rel == t_ev == math.inf and idle_ticks >= 1:
            wake = None  # a batch solve left the fleet standing: nothing more will happen
        t_next = min(t_rel, t_ev, math.inf if wake is None else wake)
        if t_next == math.inf:
            t_exec = executor.next_event_time()
            if t_exec is None:
                break
            drive(t_exec)
            now = t_exec
            idle_ticks = 0
        else:
            t_next = max(t_next, now)
            drive(t_next)
            now = t_next
            if t_ev <= t_next and t_ev <= t_rel:  # failures before releases at one time
                idle_ticks = 0
                ev = events[k_ev]
                k_ev += 1
                pos = executor.positions()[ev.robot]
                down = dispatcher.status(ev.robot) == "failed"
                if ev.type == "fail" and not down:
                    dispatcher.fail(ev.robot, now, pos)
                elif ev.type == "recover" and down:
                    dispatcher.recover(ev.robot, now, pos)
                # else: the executor reported the robot failed (stuck) before the event
                stops.append({"time": now, "robot": ev.robot, "task": None, "type": ev.type})
            elif t_rel <= t_next:
                idle_ticks = 0
                group = []
                while k_rel < total and releases[k_rel].release <= now:
                    group.append(releases[k_rel])
                    k_rel += 1
                dispatcher.release_many(group, now)
            else:
                dispatcher.tick(now)
                idle_ticks = idle_ticks + 1 if executor.next_event_time() is None else 0
        if on_progress is not None:
            on_progress(now, settled(), total)
    if interrupted:
        dispatcher.close(now, f"run interrupted at {now:.1f} s")
    else:
        dispatcher.close(now)
    if snapshot_every:
        snapshots.append(_snapshot(dispatcher, executor, now))
    state = dispatcher.state()
    dist, busy = executor.distances(), executor.busy_times()
    report = getattr(executor, "report", None)
    robots = []
    for r in state["robots"]:
        rid = r["id"]
        robots.append(
            {
                "id": rid,
                "distance_m": dist[rid],
                "busy_s": busy[rid],
                "tasks_delivered": sum(
                    1 for s in stops if s["robot"] == rid and s["type"] == "dropoff"
                ),
                "failures": r["failures"],
            }
        )
    d = dispatcher
    return RunResult(
        instance=instance.name,
        policy=d.policy,
        objective=d.objective.name,
        executor=executor_name,
        settings=d.settings(),
        tasks=state["tasks"],
        robots=robots,
        stops=stops,
        end_time_s=now,
        wall_s=_time.perf_counter() - wall0,
        interrupted=interrupted,
        num_unreleased=total - k_rel,
        dispatcher_metrics=state["metrics"],
        executor_report=report() if callable(report) else {},
        snapshots=snapshots,
    )


def _snapshot(dispatcher: Dispatcher, executor: Executor, t: float) -> Snapshot:
    st = dispatcher.state()
    waiting = [
        dispatcher.task(task["id"]).pickup
        for task in st["tasks"]
        if task["status"] in ("open", "assigned")
    ]
    carrying = {r["id"]: r["task"] for r in st["robots"] if r["status"] == "carrying"}
    return Snapshot(t, dict(executor.positions()), waiting, carrying)
