"""The online dispatcher: fleet state, open tasks, events in, plans out.

A :class:`Dispatcher` knows, for every robot, where it was last seen, whether
it is idle, driving to a pickup, carrying an item or failed, and the tasks
queued for it; for every task, whether it is open, assigned, picked,
delivered or rejected. Each event method (:meth:`~Dispatcher.release`,
:meth:`~Dispatcher.reached_pickup`, :meth:`~Dispatcher.delivered`,
:meth:`~Dispatcher.position`, :meth:`~Dispatcher.fail`,
:meth:`~Dispatcher.recover`, :meth:`~Dispatcher.tick`) checks the event, applies it
and returns an :class:`Update` with the plan of the open work.

Rules:

- an item a robot carries stays with it: the drop-off is the first stop of
  its route, and no re-plan moves it; a task not yet picked up may move;
- a robot that fails stops where it is. Its queued tasks return to the open
  pool; an item it carried is put down there and becomes a pickup at that
  point (same drop-off, same id), open to the others. A recovered robot is
  planned again from the next re-plan on;
- nothing is lost: a task no robot can ever do (no robot has its skills, a
  point a robot cannot reach) is rejected with the reason when it arrives,
  and :meth:`~Dispatcher.close` reports every task still undone with why.

Policies (what happens when tasks arrive or the fleet changes):

- ``replan`` (default): cheapest insertion of the new work, then a static
  solver (``aco``) re-optimises every open task, warm-started from that plan,
  within ``replan_budget`` seconds (or ``replan_iterations`` iterations, which
  makes runs reproducible); the better of the two plans is kept;
- ``insertion``: cheapest insertion of each new task, never re-optimised;
- ``nearest-idle``: first in, first out: the oldest open task goes to the
  nearest idle robot, one task per robot at a time;
- ``batch``: releases are collected for ``batch_window`` seconds, then the
  open tasks are solved together, as in ``replan``;
- ``cbba``, ``auction``, ``cbba-aco``: no central plan: each robot's agent
  plans with what it knows, over the ``comm`` network
  (:mod:`mrta.dispatch.decentral`); two robots that do not hear each other
  may drive to one pickup, and the later one learns there that it is gone.

The dispatcher knows no executor: whoever drives the robots (the kinematic
fleet, the simulator, a ROS 2 node) reports what they did.
"""

from __future__ import annotations

import math
import time as _time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from mrta.dispatch.frame import Frame, Routes
from mrta.dispatch.pointcosts import Metric, PointCosts, euclidean_metric
from mrta.dispatch.policies import DECENTRAL_POLICIES, POLICIES
from mrta.errors import InputError, MrtaError
from mrta.generate import check_seed
from mrta.limits import MAX_DURATION_S, as_float, bounded_float, short_repr
from mrta.objectives import parse_objective
from mrta.plan import Plan, TaskTimes
from mrta.problem import Problem, Robot, Task, _point

if TYPE_CHECKING:
    from mrta.comm import CommSpec
    from mrta.dispatch.decentral import DecentralPlanner
    from mrta.maps import FreeSpace, OccupancyGrid

Point = tuple[float, float]

#: Robot states reported by :meth:`Dispatcher.state`.
ROBOT_STATES = ("idle", "to_pickup", "carrying", "failed")
#: Task states reported by :meth:`Dispatcher.state`.
TASK_STATES = ("open", "assigned", "picked", "delivered", "rejected", "undelivered")
#: Iterations without improvement after which a re-plan's solver stops early.
REPLAN_PATIENCE = 10
_EPS = 1e-9


@dataclass(frozen=True)
class Update:
    """What one event changed.

    Attributes
    ----------
    plan
        Routes of the open work: a carried item first, then queued tasks.
    schedule
        Planned absolute times of every task in ``plan``.
    replanned
        True if the policy planned at this event.
    latency_s
        Wall time the dispatcher spent on the event, in seconds.
    reassigned
        Tasks that moved to another robot at this event.
    rejected
        ``(task id, reason)`` of tasks rejected at this event.
    time
        Time of the event (s).
    """

    plan: Plan
    schedule: dict[str, TaskTimes]
    replanned: bool
    latency_s: float
    reassigned: list[str]
    rejected: list[tuple[str, str]]
    time: float = 0.0


@dataclass(frozen=True)
class Stop:
    """Where a robot should drive next: ``kind`` is ``"pickup"`` or ``"dropoff"``."""

    task: str
    kind: str
    point: Point
    service_s: float


@dataclass
class _Robot:
    spec: Robot
    position: Point
    time: float
    failed: bool = False
    carrying: str | None = None
    route: list[str] = field(default_factory=list)
    failures: list[list[float | None]] = field(default_factory=list)
    heading: tuple[str, Point] | None = None  # (pickup it drives to, where it turned to it)

    @property
    def status(self) -> str:
        if self.failed:
            return "failed"
        if self.carrying is not None:
            return "carrying"
        return "to_pickup" if self.route else "idle"


@dataclass
class _Task:
    task: Task  # as released
    current: Task  # pickup moves where a failed robot put the item down
    release_s: float
    status: str = "open"
    robot: str | None = None
    pickup_s: float | None = None  # first pickup
    last_pickup_s: float | None = None
    dropoff_s: float | None = None
    reason: str | None = None
    reassignments: int = 0
    owner: str | None = None  # last robot it was planned on or carried by
    put_down: list[dict[str, Any]] = field(default_factory=list)


def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


class Dispatcher:
    """Online task allocation for a fleet, driven by events.

    Parameters
    ----------
    robots
        The fleet; each robot starts at its ``start``, idle, at time 0.
    objective
        What re-planning minimises: ``"delivery"`` (sum of delivery times,
        default), ``"distance"``, ``"makespan"`` or weights like
        ``"distance=1,delivery=0.5"``.
    policy
        One of :data:`POLICIES`.
    replan_budget
        Seconds one re-planning event may take (``replan`` and ``batch``); the
        solver gets what is left after building the sub-problem.
    replan_iterations
        Bound re-plans by solver iterations instead of time (reproducible).
    costs
        How distances are measured: ``None`` (straight lines), a map
        (:class:`~mrta.maps.OccupancyGrid` or inflated
        :class:`~mrta.maps.FreeSpace`: shortest paths around obstacles), or a
        function ``distances(sources, targets) -> (k, l) array``.
    seed
        Seed of the solver's random numbers (one draw per re-plan).
    batch_window
        Seconds between two solves of the ``batch`` policy.
    solver
        Static solver used by ``replan`` and ``batch``.
    comm
        The network of the decentralised policies (``cbba``, ``auction``,
        ``cbba-aco``): a spec such as ``"range=6,loss=0.1"`` (default:
        everyone hears everyone). Only those policies take one.

    Raises
    ------
    InputError
        For no robots, a repeated robot id or a bad option.

    Examples
    --------
    >>> d = Dispatcher([Robot("r0", (0, 0), speed=1.0)], policy="insertion")
    >>> u = d.release(Task("t0", (3, 4), (3, 0)), 0.0)
    >>> u.plan.route("r0"), u.schedule["t0"].dropoff_s
    (('t0',), 9.0)
    """

    def __init__(
        self,
        robots: Sequence[Robot],
        *,
        objective: str = "delivery",
        policy: str = "replan",
        replan_budget: float = 0.2,
        replan_iterations: int | None = None,
        costs: OccupancyGrid | FreeSpace | Metric | None = None,
        seed: int = 0,
        batch_window: float = 30.0,
        solver: str = "aco",
        comm: str | CommSpec | None = None,
    ) -> None:
        fleet = Problem(tuple(robots), ())  # validates robots and unique ids
        if policy not in POLICIES:
            raise InputError(
                f"unknown policy {short_repr(policy)}; choose from {', '.join(POLICIES)}"
            )
        if isinstance(replan_budget, bool) or not isinstance(replan_budget, (int, float)):
            raise InputError(
                f"replan budget must be a number of seconds, got {short_repr(replan_budget)}"
            )
        replan_budget = as_float(replan_budget, "replan budget")
        if not math.isfinite(replan_budget) or replan_budget <= 0:
            raise InputError(f"replan budget must be > 0 seconds, got {replan_budget}")
        if replan_budget > MAX_DURATION_S:
            raise InputError(
                f"replan budget must be at most {MAX_DURATION_S:g} s, got {replan_budget:g}"
            )
        if replan_iterations is not None and (
            isinstance(replan_iterations, bool)
            or not isinstance(replan_iterations, int)
            or replan_iterations < 1
        ):
            raise InputError(
                f"replan iterations must be an integer >= 1, got {replan_iterations!r}"
            )
        if isinstance(batch_window, bool) or not isinstance(batch_window, (int, float)):
            raise InputError(f"batch window must be > 0 seconds, got {short_repr(batch_window)}")
        batch_window = bounded_float(
            batch_window, "batch window (s)", low=0.0, high=MAX_DURATION_S, low_open=True
        )
        from mrta.solvers import get_solver

        get_solver(solver)
        self.objective = parse_objective(objective)
        self.policy = policy
        self.replan_budget = float(replan_budget)
        self.replan_iterations = replan_iterations
        self.batch_window = float(batch_window)
        self.solver = solver
        self.seed = check_seed(seed)
        self._rng = np.random.default_rng(self.seed)
        self._costs = _point_costs(costs)
        self._robots = {r.id: _Robot(r, r.start, 0.0) for r in fleet.robots}
        self._order = [r.id for r in fleet.robots]
        self._tasks: dict[str, _Task] = {}
        self._now = 0.0
        self._next_batch = 0.0
        self._schedule: dict[str, TaskTimes] = {}
        self.num_replans = 0
        self.latencies: list[float] = []
        self.num_reassignments = 0
        self._event_t0 = 0.0
        # Wall time an event takes beyond its solver's limit (recent maximum), so
        # that the whole event, not only the solver, keeps to the budget.
        self._overheads: deque[float] = deque([0.02], maxlen=20)
        self._solve_mark: tuple[float, float] | None = None
        self._planner: DecentralPlanner | None = None
        if policy in DECENTRAL_POLICIES:
            from mrta.dispatch.decentral import DecentralPlanner

            self._planner = DecentralPlanner(policy, comm, self._order, seed=self.seed)
        elif comm is not None:
            raise InputError(
                f"a communication model applies to the policies {', '.join(DECENTRAL_POLICIES)}, "
                f"not to {policy!r}"
            )

    # ----------------------------------------------------------------- queries
    @property
    def robots(self) -> tuple[Robot, ...]:
        """The fleet, in the order given."""
        return tuple(self._robots[r].spec for r in self._order)

    @property
    def now(self) -> float:
        """Time of the latest event (s)."""
        return self._now

    @property
    def plan(self) -> Plan:
        """Routes of the open work: a carried item first, then queued tasks."""
        routes = {}
        for rid in self._order:
            r = self._robots[rid]
            routes[rid] = ((r.carrying,) if r.carrying else ()) + tuple(r.route)
        return Plan(routes)

    @property
    def schedule(self) -> dict[str, TaskTimes]:
        """Planned absolute times of the tasks in :attr:`plan` (as of the last planning)."""
        return dict(self._schedule)

    def status(self, robot_id: str) -> str:
        """``idle``, ``to_pickup``, ``carrying`` or ``failed``."""
        return self._robot(robot_id).status

    def task(self, task_id: str) -> Task:
        """The task as it stands now (its pickup moves where a failed robot put it down)."""
        return self._task(task_id).current

    def next_stop(self, robot_id: str) -> Stop | None:
        """Where ``robot_id`` should drive now (``None``: stay where it is)."""
        r = self._robot(robot_id)
        if r.failed:
            return None
        if r.carrying is not None:
            t = self._tasks[r.carrying].current
            return Stop(t.id, "dropoff", t.dropoff, t.dropoff_service)
        if r.route:
            t = self._tasks[r.route[0]].current
            return Stop(t.id, "pickup", t.pickup, t.pickup_service)
        return None

    def next_wakeup(self) -> float | None:
        """Time at which the dispatcher wants :meth:`tick` called (``batch`` policy), if any."""
        if self.policy != "batch" or not self._waiting_tasks():
            return None
        return max(self._next_batch, self._now)

    def state(self) -> dict[str, Any]:
        """The fleet, every task and the metrics, as JSON-able data."""
        robots = []
        plan = self.plan
        for rid in self._order:
            r = self._robots[rid]
            current = r.carrying if r.carrying is not None else (r.route[0] if r.route else None)
            robots.append(
                {
                    "id": rid,
                    "position": list(r.position),
                    "status": r.status,
                    "task": current,
                    "route": list(plan.route(rid)),
                    "failures": [list(f) for f in r.failures],
                }
            )
        tasks = []
        for rec in self._tasks.values():
            entry: dict[str, Any] = {
                "id": rec.task.id,
                "status": rec.status,
                # who carries or delivered it; for a queued task, who it is planned on
                "robot": rec.robot or (rec.owner if rec.status == "assigned" else None),
                "release_s": rec.release_s,
                "pickup_s": rec.pickup_s,
                "dropoff_s": rec.dropoff_s,
                "reason": rec.reason,
                "reassignments": rec.reassignments,
            }
            if rec.put_down:
                entry["put_down"] = list(rec.put_down)
            tasks.append(entry)
        return {"time": self._now, "robots": robots, "tasks": tasks, "metrics": self.metrics()}

    def settings(self) -> dict[str, Any]:
        """The settings a run reports: re-plan budget and iterations, batch window, seed, solver."""
        return {
            "replan_budget_s": self.replan_budget,
            "replan_iterations": self.replan_iterations,
            "batch_window_s": self.batch_window,
            "seed": self.seed,
            "solver": self.solver,
        }

    def metrics(self) -> dict[str, Any]:
        """Counts by task state, re-plans, re-plan latency (p50, p95, max) and reassignments."""
        counts = dict.fromkeys(TASK_STATES, 0)
        for rec in self._tasks.values():
            counts[rec.status] += 1
        lat = self.latencies
        return {
            "num_released": len(self._tasks),
            **{f"num_{k}": v for k, v in counts.items()},
            "num_replans": self.num_replans,
            "replan_latency_s": {
                "p50": _percentile(lat, 50),
                "p95": _percentile(lat, 95),
                "max": max(lat) if lat else None,
            },
            "num_reassignments": self.num_reassignments,
            **({} if self._planner is None else {"decentral": self._planner.stats.to_dict()}),
        }

    # ------------------------------------------------------------------ events
    def release(self, task: Task, time: float) -> Update:
        """A task arrives at ``time``; it is planned (or rejected with the reason).

        Its release time (from which its delivery time counts) is the task's
        ``release`` when that is set (> 0, at most ``time``), else ``time``.

        Raises
        ------
        InputError
            If ``task`` is not a Task, its id was released before, or ``time``
            goes backwards or lies before the task's ``release``.
        """
        return self.release_many([task], time)

    def release_many(self, tasks: Sequence[Task], time: float) -> Update:
        """Several tasks arrive at ``time``; the policy plans once for all of them.

        Raises
        ------
        InputError
            As :meth:`release`, or if an id is repeated; nothing is released then.
        """
        t0 = _time.perf_counter()
        time = self._check_time(time)
        seen: set[str] = set()
        for task in tasks:
            if not isinstance(task, Task):
                raise InputError(f"release expects a Task, got {task!r}")
            if task.id in self._tasks or task.id in seen:
                raise InputError(f"task {task.id!r} was released already")
            seen.add(task.id)
            release = task.release
            if release > time + _EPS:
                raise InputError(
                    f"task {task.id!r} is released at {time} s, before its release {release} s"
                )
        self._now = time
        rejected = []
        for task in tasks:
            rec = _Task(task, task, task.release if task.release > 0 else time)
            self._tasks[task.id] = rec
            reason = self._admit(rec)
            if reason is not None:
                rec.status, rec.reason = "rejected", reason
                rejected.append((task.id, reason))
        return self._after_change(t0, release_event=True, rejected=rejected)

    def reached_pickup(self, robot_id: str, task_id: str, time: float) -> Update:
        """``robot_id`` has reached the pickup of ``task_id`` and holds the item.

        Raises
        ------
        InputError
            If the robot is failed or carries an item, or the task is not
            queued for it.
        """
        t0 = _time.perf_counter()
        time = self._check_time(time)
        r = self._robot(robot_id)
        rec = self._task(task_id)
        if r.failed:
            raise InputError(f"robot {robot_id!r} has failed; it cannot pick up {task_id!r}")
        if r.carrying is not None:
            raise InputError(
                f"robot {robot_id!r} carries {r.carrying!r}; it cannot pick up {task_id!r}"
            )
        if (
            self._planner is not None
            and task_id in r.route
            and rec.status in ("picked", "delivered")
            and rec.robot != robot_id
        ):  # another robot took it out of this one's hearing: a duplicate trip
            self._now = time
            r.route.remove(task_id)
            here = rec.current.pickup if rec.status == "picked" else rec.task.pickup
            start = r.heading[1] if r.heading and r.heading[0] == task_id else r.position
            r.position, r.time = here, time
            self._planner.record_duplicate(robot_id, task_id, math.dist(start, here), time)
            return self._after_change(t0, fleet_event=True)
        if task_id not in r.route:
            where = f"queued for {rec.owner!r}" if rec.status == "assigned" else rec.status
            raise InputError(f"task {task_id!r} is not queued for robot {robot_id!r} ({where})")
        self._now = time
        r.route.remove(task_id)
        r.carrying = task_id
        r.position, r.time = rec.current.pickup, time
        rec.status, rec.robot = "picked", robot_id
        rec.last_pickup_s = time
        if self._planner is not None:
            self._planner.learn_taken(robot_id, task_id, time)
        if rec.pickup_s is None:
            rec.pickup_s = time
        old = self._schedule.get(task_id)
        if old is not None:
            self._schedule[task_id] = replace(old, pickup_s=time)
        return self._after_change(t0, event_only=True)

    def delivered(self, robot_id: str, task_id: str, time: float) -> Update:
        """``robot_id`` has completed the drop-off of the item it carries.

        Raises
        ------
        InputError
            If the robot does not carry ``task_id``.
        """
        t0 = _time.perf_counter()
        time = self._check_time(time)
        r = self._robot(robot_id)
        rec = self._task(task_id)
        if r.carrying != task_id:
            held = "nothing" if r.carrying is None else repr(r.carrying)
            raise InputError(f"robot {robot_id!r} carries {held}, so it cannot deliver {task_id!r}")
        self._now = time
        r.carrying = None
        r.position, r.time = rec.current.dropoff, time
        rec.status, rec.dropoff_s = "delivered", time
        self._costs.remove(task_id)
        self._schedule.pop(task_id, None)
        return self._after_change(t0, freed=True)

    def position(self, robot_id: str, position: Sequence[float], time: float) -> Update:
        """Where ``robot_id`` is at ``time`` (only ``batch`` may plan on it, at its window)."""
        t0 = _time.perf_counter()
        time = self._check_time(time)
        r = self._robot(robot_id)
        point = _point(position, f"robot {robot_id!r}: position")
        self._now = time
        if not r.failed:
            r.position, r.time = point, time
        if self._planner is not None and self._working():
            # robots that meet pass on what they know; news of open work is a reason to plan
            live = {
                rec.task.id: rec.current.pickup
                for rec in self._tasks.values()
                if rec.status in ("open", "assigned")
            }
            positions = {rid: x.position for rid, x in self._robots.items()}
            working = [x.spec.id for x in self._working()]
            if self._planner.listen(live, positions, self._now, working):
                return self._after_change(t0, release_event=True)
        return self._after_change(t0, event_only=True)

    def replan(self, time: float) -> Update:
        """Let the policy plan now, as on a release (e.g. after changing :attr:`objective`).

        ``batch`` still waits for its window; ``nearest-idle`` assigns idle robots.
        """
        t0 = _time.perf_counter()
        self._now = self._check_time(time)
        return self._after_change(t0, release_event=True)

    def tick(self, time: float) -> Update:
        """Let time pass (``batch`` solves when its window has ended)."""
        t0 = _time.perf_counter()
        self._now = self._check_time(time)
        return self._after_change(t0, event_only=True)

    def fail(self, robot_id: str, time: float, position: Sequence[float] | None = None) -> Update:
        """``robot_id`` stops at ``position`` (default: where it was last seen).

        Its queued tasks become open; an item it carries is put down there
        and becomes a pickup at that point with the same drop-off.

        Raises
        ------
        InputError
            If the robot has failed already.
        """
        t0 = _time.perf_counter()
        time = self._check_time(time)
        r = self._robot(robot_id)
        if r.failed:
            raise InputError(f"robot {robot_id!r} has failed already")
        point = (
            r.position if position is None else _point(position, f"robot {robot_id!r}: position")
        )
        self._now = time
        r.failed = True
        r.position, r.time = point, time
        r.failures.append([time, None])
        for tid in r.route:
            if self._tasks[tid].status == "assigned":  # not one another robot took meanwhile
                self._tasks[tid].status = "open"
                self._schedule.pop(tid, None)
        r.route = []
        rejected: list[tuple[str, str]] = []
        if r.carrying is not None:
            rec = self._tasks[r.carrying]
            r.carrying = None
            rec.put_down.append({"robot": robot_id, "time": time, "at": list(point)})
            rec.current = replace(rec.current, pickup=point)
            rec.status, rec.robot = "open", None
            self._schedule.pop(rec.task.id, None)
            # where a robot stood, a robot can stand: no point check (on a map the
            # distances start from the nearest free cell if traffic pushed it aside)
            reason = self._admit(rec, check_points=False)
            if reason is not None:
                rec.status, rec.reason = "rejected", reason
                rejected.append((rec.task.id, reason))
        return self._after_change(t0, fleet_event=True, rejected=rejected)

    def recover(
        self, robot_id: str, time: float, position: Sequence[float] | None = None
    ) -> Update:
        """``robot_id`` works again from ``position`` (default: where it failed).

        Raises
        ------
        InputError
            If the robot has not failed.
        """
        t0 = _time.perf_counter()
        time = self._check_time(time)
        r = self._robot(robot_id)
        if not r.failed:
            raise InputError(f"robot {robot_id!r} has not failed, so it cannot recover")
        point = (
            r.position if position is None else _point(position, f"robot {robot_id!r}: position")
        )
        self._now = time
        r.failed = False
        r.position, r.time = point, time
        r.failures[-1][1] = time
        return self._after_change(t0, fleet_event=True)

    def close(self, time: float, reason: str | None = None) -> Update:
        """End of the run: every task not delivered is reported as ``undelivered``.

        ``reason`` (e.g. ``"run interrupted"``) is given to each; without it
        the dispatcher says why the task could not be done.
        """
        t0 = _time.perf_counter()
        self._now = self._check_time(time)
        undone = []
        for rec in self._tasks.values():
            if rec.status in ("delivered", "rejected"):
                continue
            why = reason or self._why_undone(rec)
            state = rec.status
            rec.status = "undelivered"
            rec.reason = f"{why} (it was {state} at {self._now:g} s)"
            undone.append((rec.task.id, rec.reason))
        return self._update(t0, False, undone)

    # ------------------------------------------------------------ persistence
    def snapshot(self) -> dict[str, Any]:
        """Everything this dispatcher knows, as JSON-able data, for :meth:`restore`.

        The robots' positions, states, carried items and routes, every task as
        released and as it stands (status, robot, times, put-downs), the
        schedule, the counters and the random generator's state. Whoever keeps
        it (a file, a database) is the caller's business: the dispatcher
        knows none.
        """
        robots = [
            {
                "id": rid,
                "position": list(r.position),
                "time": r.time,
                "failed": r.failed,
                "carrying": r.carrying,
                "route": list(r.route),
                "failures": [list(f) for f in r.failures],
            }
            for rid, r in ((rid, self._robots[rid]) for rid in self._order)
        ]
        tasks = [
            {
                "task": _task_dict(rec.task),
                "pickup": list(rec.current.pickup),
                "release_s": rec.release_s,
                "status": rec.status,
                "robot": rec.robot,
                "pickup_s": rec.pickup_s,
                "last_pickup_s": rec.last_pickup_s,
                "dropoff_s": rec.dropoff_s,
                "reason": rec.reason,
                "reassignments": rec.reassignments,
                "owner": rec.owner,
                "put_down": list(rec.put_down),
            }
            for rec in self._tasks.values()
        ]
        return {
            "time": self._now,
            "objective": self.objective.name,
            "next_batch": self._next_batch,
            "robots": robots,
            "tasks": tasks,
            "schedule": {t: [s.robot, s.pickup_s, s.dropoff_s] for t, s in self._schedule.items()},
            "num_replans": self.num_replans,
            "latencies": list(self.latencies),
            "num_reassignments": self.num_reassignments,
            "rng": self._rng.bit_generator.state,
            **({} if self._planner is None else {"decentral": self._planner.snapshot()}),
        }

    def restore(self, snapshot: Any) -> None:
        """Take up the state of :meth:`snapshot` (of a dispatcher with the same robots).

        The plan, schedule, task states and counters are those of the snapshot;
        nothing is re-planned. Call it on a new dispatcher, before any event.

        Raises
        ------
        InputError
            If the snapshot is not one of this fleet (other robot ids) or does
            not hold together (a route naming an unknown task, a bad status, ...).
        """
        if self._tasks or self._now > 0:
            raise InputError("restore needs a new dispatcher (this one has had events)")
        try:
            self._restore(snapshot)
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            why = f"{type(exc).__name__}: {exc}"
            raise InputError(f"the dispatcher state cannot be read: {why}") from None

    def _restore(self, snap: dict[str, Any]) -> None:
        ids = [r["id"] for r in snap["robots"]]
        if ids != self._order:
            raise InputError(f"the state is of robots {ids}, this fleet has {self._order}")
        tasks: dict[str, _Task] = {}
        for entry in snap["tasks"]:
            task = Task(**entry["task"])
            if task.id in tasks:
                raise InputError(f"the state holds task {task.id!r} twice")
            status = entry["status"]
            if status not in TASK_STATES:
                raise InputError(f"task {task.id!r}: unknown status {status!r}")
            rec = _Task(
                task,
                replace(task, pickup=_point(entry["pickup"], f"task {task.id!r}: pickup")),
                float(entry["release_s"]),
                status,
                entry["robot"],
                entry["pickup_s"],
                entry["last_pickup_s"],
                entry["dropoff_s"],
                entry["reason"],
                int(entry["reassignments"]),
                entry["owner"],
                [dict(p) for p in entry["put_down"]],
            )
            tasks[task.id] = rec
        for entry in snap["robots"]:
            r = self._robots[entry["id"]]
            r.position = _point(entry["position"], f"robot {r.spec.id!r}: position")
            r.time = float(entry["time"])
            r.failed = bool(entry["failed"])
            r.carrying = entry["carrying"]
            r.route = [str(t) for t in entry["route"]]
            r.failures = [list(f) for f in entry["failures"]]
            held = ([r.carrying] if r.carrying is not None else []) + r.route
            for tid in held:
                if tid not in tasks or tasks[tid].status not in ("assigned", "picked"):
                    raise InputError(f"robot {r.spec.id!r} holds task {tid!r}, which is not open")
        self.objective = parse_objective(snap["objective"])
        self._tasks = tasks
        for rec in tasks.values():  # distances of the work still to do
            if rec.status in ("open", "assigned", "picked"):
                self._costs.add(rec.task.id, rec.current.pickup, rec.current.dropoff)
        self._now = float(snap["time"])
        self._next_batch = float(snap["next_batch"])
        self._schedule = {
            t: TaskTimes(str(v[0]), float(v[1]), float(v[2])) for t, v in snap["schedule"].items()
        }
        self.num_replans = int(snap["num_replans"])
        self.latencies = [float(v) for v in snap["latencies"]]
        self.num_reassignments = int(snap["num_reassignments"])
        self._rng.bit_generator.state = snap["rng"]
        if self._planner is not None and "decentral" in snap:
            self._planner.restore(snap["decentral"])

    # ---------------------------------------------------------------- internals
    def _check_time(self, time: float) -> float:
        if isinstance(time, bool) or not isinstance(time, (int, float, np.number)):
            raise InputError(f"event time must be a number of seconds, got {time!r}")
        t = float(time)
        if not math.isfinite(t):
            raise InputError(f"event time must be finite, got {t}")
        if t < self._now - _EPS:
            raise InputError(
                f"event time {t} s goes backwards (the last event was at {self._now} s)"
            )
        return max(t, self._now)

    def _robot(self, robot_id: str) -> _Robot:
        try:
            return self._robots[robot_id]
        except (KeyError, TypeError):
            raise InputError(f"unknown robot {robot_id!r}") from None

    def _task(self, task_id: str) -> _Task:
        try:
            return self._tasks[task_id]
        except (KeyError, TypeError):
            raise InputError(f"unknown task {task_id!r}") from None

    def _admit(self, rec: _Task, *, check_points: bool = True) -> str | None:
        """Store a task's distances; the reason it can never be done, if so."""
        task = rec.current
        need = set(task.skills)
        if need and not any(need <= set(r.spec.skills) for r in self._robots.values()):
            return f"no robot has the skills {sorted(need)}"
        stops = (("pickup", task.pickup), ("drop-off", task.dropoff)) if check_points else ()
        for what, point in stops:
            why = self._costs.check_point(point, f"task {task.id!r}: {what}")
            if why is not None:
                return why
        leg = self._costs.add(task.id, task.pickup, task.dropoff)
        if not math.isfinite(leg):
            self._costs.remove(task.id)
            return f"its drop-off {task.dropoff} cannot be reached from its pickup {task.pickup}"
        points = np.array([r.position for r in self._robots.values()], float)
        if not np.isfinite(self._costs.from_points(points, [task.id])).any():
            self._costs.remove(task.id)
            return f"no robot can reach its pickup {task.pickup}"
        return None

    def _why_undone(self, rec: _Task) -> str:
        need = set(rec.current.skills)
        able = [r for r in self._robots.values() if need <= set(r.spec.skills)]
        if all(r.failed for r in able):
            names = ", ".join(r.spec.id for r in able)
            return f"every robot that can do it ({names}) has failed"
        return "not delivered when the run ended"

    def _working(self) -> list[_Robot]:
        return [self._robots[rid] for rid in self._order if not self._robots[rid].failed]

    def _waiting_tasks(self) -> list[_Task]:
        """Open tasks that a working robot can do, oldest first."""
        skills = {frozenset(r.spec.skills) for r in self._working()}
        return [
            rec
            for rec in self._tasks.values()
            if rec.status == "open" and any(set(rec.current.skills) <= s for s in skills)
        ]

    def _after_change(
        self,
        t0: float,
        *,
        release_event: bool = False,
        fleet_event: bool = False,
        freed: bool = False,
        event_only: bool = False,
        rejected: list[tuple[str, str]] | None = None,
    ) -> Update:
        """Let the policy act on the event, then report."""
        self._event_t0 = t0
        plan_now = False
        if self._planner is not None:
            plan_now = release_event or fleet_event or freed
        elif self.policy == "nearest-idle":
            plan_now = not event_only
        elif self.policy in ("replan", "insertion"):
            plan_now = release_event or fleet_event
        elif self.policy == "batch" and self._now >= self._next_batch - _EPS:
            # The window ending at _next_batch has closed: solve what it collected.
            closed = self._next_batch + _EPS
            plan_now = any(rec.release_s <= closed for rec in self._waiting_tasks())
            self._next_batch = (math.floor(self._now / self.batch_window) + 1) * self.batch_window
        replanned = False
        if plan_now:
            replanned = self._plan()
        elif freed or fleet_event:
            self._refresh_schedule()
        reassigned = self._note_owners()
        return self._update(t0, replanned, rejected or [], reassigned)

    def _note_owners(self) -> list[str]:
        """Record who holds each task now; return the tasks that moved."""
        moved = []
        for rid, r in self._robots.items():
            for tid in ([r.carrying] if r.carrying else []) + r.route:
                rec = self._tasks[tid]
                if tid != r.carrying and rec.status in ("picked", "delivered"):
                    continue  # taken by another robot out of this one's hearing
                if rec.status == "open":
                    rec.status = "assigned"
                if rec.owner is not None and rec.owner != rid:
                    moved.append(tid)
                    rec.reassignments += 1
                rec.owner = rid
        self.num_reassignments += len(moved)
        return moved

    def _update(
        self,
        t0: float,
        replanned: bool,
        rejected: list[tuple[str, str]],
        reassigned: list[str] | None = None,
    ) -> Update:
        for tid, _ in rejected:
            if tid in self._costs:
                self._costs.remove(tid)
        end = _time.perf_counter()
        latency = end - t0
        if self._solve_mark is not None:
            limit, started = self._solve_mark
            self._overheads.append(max(0.0, end - started - limit))
            self._solve_mark = None
        if replanned:
            self.num_replans += 1
            self.latencies.append(latency)
        for r in self._robots.values():
            first = r.route[0] if r.route and r.carrying is None and not r.failed else None
            if first is None:
                r.heading = None
            elif r.heading is None or r.heading[0] != first:
                r.heading = (first, r.position)
        return Update(
            self.plan, self.schedule, replanned, latency, reassigned or [], rejected, self._now
        )

    # ---------------------------------------------------------------- planning
    def _frame(self, task_ids: list[str]) -> Frame:
        """Freeze the working fleet and ``task_ids`` into a static sub-problem."""
        robots = self._working()
        now = self._now
        m = len(task_ids)
        S = np.zeros((len(robots), m))
        loose = [k for k, r in enumerate(robots) if r.carrying is None]
        if loose and m:
            points = np.array([robots[k].position for k in loose], float)
            S[loose] = self._costs.from_points(points, task_ids)
        specs = []
        for k, r in enumerate(robots):
            if r.carrying is None:
                ready = max(0.0, r.spec.ready - now)  # busy until its ready time
                specs.append(replace(r.spec, start=r.position, ready=ready))
                continue
            rec = self._tasks[r.carrying]
            S[k] = self._costs.from_dropoff(r.carrying, task_ids)
            ready = self._carry_done(r, rec) - now
            specs.append(replace(r.spec, start=rec.current.dropoff, ready=ready))
        tasks = tuple(self._tasks[t].current for t in task_ids)
        problem = Problem(tuple(specs), tasks, "dispatch")
        return Frame.build(now, problem, self._costs.matrices(S, task_ids), self.objective)

    def _carry_done(self, r: _Robot, rec: _Task) -> float:
        """When ``r`` will have completed the drop-off it carries (absolute s, not before now).

        The robot leaves the pickup when its service ends and drives the loaded
        leg at its speed (the time rule of :mod:`mrta.objectives`).
        """
        assert rec.last_pickup_s is not None
        task = rec.current
        leave = rec.last_pickup_s + task.pickup_service
        leg = self._costs.loaded_leg(rec.task.id)
        return max(self._now, leave + leg / r.spec.speed + task.dropoff_service)

    def _current_routes(self, frame: Frame) -> Routes:
        col = {t: j for j, t in enumerate(frame.task_ids)}
        return [[col[t] for t in self._robots[rid].route if t in col] for rid in frame.robot_ids]

    def _plan(self) -> bool:
        """Apply the policy; True if it planned."""
        if self.policy == "nearest-idle":
            return self._assign_nearest_idle()
        if not self._working():
            return False
        if self._planner is not None:
            return self._plan_decentral()
        planned = [t for r in self._working() for t in r.route]
        waiting = [rec.task.id for rec in self._waiting_tasks()]
        frame = self._frame(planned + waiting)
        routes = frame.insert(self._current_routes(frame), range(len(planned), frame.num_tasks))
        if self.policy in ("replan", "batch"):
            routes = self._optimise(frame, routes)
        self._apply(frame, routes)
        return True

    def _plan_decentral(self) -> bool:
        """The robots' agents plan with what each knows (see :mod:`mrta.dispatch.decentral`)."""
        planner = self._planner
        assert planner is not None
        working = self._working()
        positions = {rid: r.position for rid, r in self._robots.items()}
        live = [rec for rec in self._tasks.values() if rec.status in ("open", "assigned")]
        planner.announce({rec.task.id: rec.current.pickup for rec in live}, positions, self._now)
        planner.gossip(positions, self._now, [r.spec.id for r in working])
        planned = [t for r in working for t in r.route if self._tasks[t].status == "assigned"]
        planned = list(dict.fromkeys(planned))
        waiting = [rec.task.id for rec in self._waiting_tasks() if rec.task.id not in planned]
        frame = self._frame(planned + waiting)
        routes = planner.plan(frame, positions, self._now)
        for i, rid in enumerate(frame.robot_ids):
            r = self._robots[rid]
            stale = [
                t
                for t in r.route
                if self._tasks[t].status in ("picked", "delivered")
                and self._tasks[t].robot != rid
                and planner.believes_open(rid, t)
            ]
            r.route = stale + [frame.task_ids[j] for j in routes[i]]
        placed = {frame.task_ids[j] for r in routes for j in r}
        for tid in frame.task_ids:
            if tid not in placed:
                self._tasks[tid].status = "open"
        self._set_schedule(frame, routes)
        return True

    def _optimise(self, frame: Frame, routes: Routes) -> Routes:
        """Re-optimise the frame's open tasks with the static solver, warm-started."""
        placed = sorted(j for r in routes for j in r)
        if len(placed) == 1:  # one task: its cheapest insertion is the best plan
            return frame.insert([[] for _ in routes], placed)
        if len(placed) < 2:
            return routes
        # Solve only the tasks that are placed (others wait for a robot with their skills).
        sub = frame.restrict(placed)
        remap = {j: k for k, j in enumerate(placed)}
        initial = [[remap[j] for j in r] for r in routes]
        seed = int(self._rng.integers(2**31 - 1))
        limit = None
        if self.replan_iterations is None:
            spent = _time.perf_counter() - self._event_t0
            limit = max(0.1 * self.replan_budget, self.replan_budget - spent - max(self._overheads))
            self._solve_mark = (limit, _time.perf_counter())
        candidate = _solve_frame(sub, self.solver, initial, seed, limit, self.replan_iterations)
        if candidate is None or not sub.feasible(candidate):
            return routes
        if sub.evaluator.better(sub.key(candidate), sub.key(initial)):
            return [[placed[j] for j in r] for r in candidate]
        return routes

    def _assign_nearest_idle(self) -> bool:
        """Oldest open task to the nearest idle robot, while both exist."""
        idle = [r for r in self._working() if r.carrying is None and not r.route]
        waiting = self._waiting_tasks()
        if not idle or not waiting:
            return False
        ids = [rec.task.id for rec in waiting]
        D = self._costs.from_points(np.array([r.position for r in idle], float), ids)
        free = np.ones(len(idle), dtype=bool)
        for j, rec in enumerate(waiting):
            need = set(rec.current.skills)
            able = np.array([need <= set(r.spec.skills) for r in idle])
            ok = free & able & np.isfinite(D[:, j])
            if not ok.any():
                continue
            k = int(np.argmin(np.where(ok, D[:, j], np.inf)))
            idle[k].route = [rec.task.id]
            free[k] = False
            if not free.any():
                break
        self._refresh_schedule()
        return True

    def _apply(self, frame: Frame, routes: Routes) -> None:
        for i, rid in enumerate(frame.robot_ids):
            self._robots[rid].route = [frame.task_ids[j] for j in routes[i]]
        placed = {frame.task_ids[j] for r in routes for j in r}
        for tid in frame.task_ids:
            if tid not in placed:
                self._tasks[tid].status = "open"
        self._set_schedule(frame, routes)

    def _refresh_schedule(self) -> None:
        if not self._working():
            self._schedule = {}
            return
        planned = [
            t for r in self._working() for t in r.route if self._tasks[t].status == "assigned"
        ]
        frame = self._frame(list(dict.fromkeys(planned)))
        self._set_schedule(frame, self._current_routes(frame))

    def _set_schedule(self, frame: Frame, routes: Routes) -> None:
        schedule: dict[str, TaskTimes] = {}
        arrive, done = frame.times(routes)
        for i, robot in enumerate(frame.problem.robots):
            r = self._robots[robot.id]
            if r.carrying is not None:
                rec = self._tasks[r.carrying]
                assert rec.last_pickup_s is not None
                schedule[r.carrying] = TaskTimes(
                    robot.id, rec.last_pickup_s, frame.now + robot.ready
                )
            for j in routes[i]:
                schedule[frame.task_ids[j]] = TaskTimes(robot.id, float(arrive[j]), float(done[j]))
        self._schedule = schedule


def _task_dict(task: Task) -> dict[str, Any]:
    """A task's fields as keyword arguments of :class:`~mrta.problem.Task`."""
    return {
        "id": task.id,
        "pickup": list(task.pickup),
        "dropoff": list(task.dropoff),
        "skills": list(task.skills),
        "pickup_service": task.pickup_service,
        "dropoff_service": task.dropoff_service,
        "release": task.release,
    }


def _solve_frame(
    frame: Frame,
    solver: str,
    initial: Routes,
    seed: int,
    time_limit: float | None,
    iterations: int | None,
) -> Routes | None:
    """Solve a frame with a registered static solver, warm-started; ``None`` if it fails."""
    from mrta.result import solve

    params: dict[str, Any] = {"patience": REPLAN_PATIENCE}
    if iterations is not None:
        params["iterations"] = iterations
    try:
        result = solve(
            frame.problem,
            solver,
            seed=seed,
            time_limit=time_limit,
            params=params,
            costs=frame.evaluator.costs,
            objective=frame.evaluator.objective,
            initial=Plan.from_indices(frame.problem, initial),
        )
    except MrtaError:
        return None
    return result.plan.to_indices(frame.problem)


def _point_costs(costs: OccupancyGrid | FreeSpace | Metric | None) -> PointCosts:
    """The distance store for the ``costs`` option of :class:`Dispatcher`."""
    from mrta.maps import FreeSpace, OccupancyGrid, as_free_space

    if costs is None:
        return PointCosts(euclidean_metric, "euclidean")
    if isinstance(costs, (OccupancyGrid, FreeSpace)):
        from mrta.dispatch.pointcosts import GeodesicCosts

        space = as_free_space(costs, None, None) if isinstance(costs, OccupancyGrid) else costs
        return GeodesicCosts(space)
    if callable(costs):
        return PointCosts(costs, getattr(costs, "__name__", "custom"))
    raise InputError(f"costs must be None, a map or a distance function, got {costs!r}")


__all__ = ["POLICIES", "Dispatcher", "Stop", "TaskTimes", "Update"]
