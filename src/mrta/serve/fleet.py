"""Live fleets: a :class:`~mrta.dispatch.Dispatcher` driven by a :class:`KinematicFleet`.

A :class:`LiveFleet` is one simulated shift. Its clock only runs while the
shift is started, ``speed`` simulated seconds per wall-clock second, so a
person can watch robots drive; tasks released, failures and recoveries
happen at the shift's current time. All planning is the dispatcher's; all
driving the kinematic executor's. This module only keeps the two in step,
checks requests with the library's own validation and formats the state.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Mapping
from typing import Any

from mrta.dispatch import POLICIES, Dispatcher, KinematicFleet
from mrta.errors import InputError
from mrta.generate import PAPER_STARTS
from mrta.objectives import parse_objective
from mrta.problem import DEFAULT_SPEED_MPS, Problem, Robot, Task, problem_from_dict, problem_to_dict
from mrta.serve.config import ServeConfig
from mrta.serve.errors import invalid, not_found, queue_full, too_large
from mrta.serve.requests import check_fields, library_errors, parse_map_name
from mrta.serve.service import ServerMap
from mrta.store import Store, StoredFleet, StoreError

Point = tuple[float, float]

#: Fields of a ``POST /fleets`` body.
FLEET_FIELDS = ("robots", "tasks", "map", "objective", "policy", "speed", "seed", "replan_budget")
#: Fields of a task released into a fleet.
TASK_FIELDS = ("id", "pickup", "dropoff", "skills", "pickup_service", "dropoff_service")
#: Longest wall-clock step of the shift clock (a stalled server does not jump ahead).
MAX_WALL_STEP_S = 0.5
#: Most simulated seconds per wall-clock second.
MAX_SPEED = 1000.0
#: ``kind`` of the fleets this service keeps in a store.
STORE_KIND = "serve"
#: Wall seconds between two commits of a running shift in which nothing but positions changed.
POSITION_COMMIT_S = 1.0


def _paper_robots() -> list[dict[str, Any]]:
    return [
        {"id": f"r{i}", "start": list(s), "speed": DEFAULT_SPEED_MPS}
        for i, s in enumerate(PAPER_STARTS)
    ]


def _speed(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise invalid(f"speed must be a number of simulated seconds per second, got {value!r}")
    if not 0 < value <= MAX_SPEED:
        raise invalid(f"speed must lie in (0, {MAX_SPEED:g}], got {value}")
    return float(value)


def parse_task(data: Any, default_id: str) -> Task:
    """A task from JSON (``id`` optional), checked by :func:`mrta.problem_from_dict`."""
    if not isinstance(data, Mapping):
        raise invalid(f"a task must be a JSON object, got {data!r}")
    check_fields(data, TASK_FIELDS, "task")
    entry = {**data, "id": default_id if data.get("id") is None else data["id"]}
    placeholder = {"id": "_", "start": [0.0, 0.0]}  # problem_from_dict needs a robot
    with library_errors():
        return problem_from_dict({"robots": [placeholder], "tasks": [entry]}).tasks[0]


def _finite(data: Any) -> Any:
    """``data`` with every number JSON cannot hold (an ETA of inf: never) as ``None``."""
    if isinstance(data, float) and not math.isfinite(data):
        return None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_finite(v) for v in data]
    return data


class LiveFleet:
    """One simulated shift of a fleet; every method is safe to call from any thread.

    Parameters
    ----------
    fleet_id
        Its id in URLs.
    robots
        The fleet.
    server_map
        The map robots drive on (paths and distances around its walls), or
        ``None`` for straight lines.
    objective, policy, seed, replan_budget
        As for :class:`~mrta.dispatch.Dispatcher`.
    speed
        Simulated seconds per wall-clock second while the shift runs.
    max_tasks
        Most tasks released over the shift (413 beyond).
    store
        Where every change is committed before the method that made it
        returns (``None``: nowhere).
    """

    def __init__(
        self,
        fleet_id: str,
        robots: list[Robot],
        server_map: ServerMap | None,
        *,
        objective: Any = "delivery",
        policy: str = "replan",
        seed: int = 0,
        replan_budget: float = 0.2,
        speed: float = 10.0,
        max_tasks: int = 1000,
        store: Store | None = None,
    ) -> None:
        self.id = fleet_id
        self.map = server_map
        self.store = store
        self._spec = {
            "robots": problem_to_dict(Problem(tuple(robots), ()))["robots"],
            "map": None if server_map is None else server_map.name,
            "objective": objective if isinstance(objective, str) else str(objective),
            "policy": policy,
            "seed": seed,
            "replan_budget": replan_budget,
        }
        space = None if server_map is None else server_map.space
        with library_errors():
            self.dispatcher = Dispatcher(
                robots,
                objective=objective,
                policy=policy,
                replan_budget=replan_budget,
                costs=space,
                seed=seed,
            )
        self._paths = None
        if space is not None:
            from mrta.geodesic import shortest_path

            def paths(a: Point, b: Point) -> Any:
                return shortest_path(space, a, b)

            self._paths = paths
        self.executor = KinematicFleet(self.dispatcher, paths=self._paths)
        self.speed = speed
        self.max_tasks = max_tasks
        self.running = False
        self.time = 0.0
        self.version = 0
        self.subscribers = 0
        self.error: str | None = None
        self.touched = time.monotonic()
        self._wall: float | None = None
        self._lock = threading.RLock()
        self._num_added = 0
        self._events: list[dict[str, Any]] = []
        self._legs: OrderedDict[tuple[Point, Point], list[list[float]]] = OrderedDict()
        self._snapshot: tuple[int, dict[str, Any]] | None = None
        self._saved_at = time.monotonic()

    @classmethod
    def restore(
        cls,
        stored: StoredFleet,
        maps: Mapping[str, ServerMap],
        *,
        max_tasks: int = 1000,
        store: Store | None = None,
    ) -> LiveFleet:
        """The fleet ``stored`` as it was committed, its shift clock paused.

        Raises
        ------
        StoreError
            If its map is not offered by this server or its state does not
            fit its robots.
        """
        spec, state = stored.spec, stored.state
        where = f"fleet {stored.id!r} in store {'' if store is None else store.path}"
        try:
            name = spec["map"]
            if name is not None and name not in maps:
                raise StoreError(
                    f"{where} drives on map {name!r}, which this server does not offer "
                    f"(give --map for it)"
                )
            robots = list(problem_from_dict({"robots": spec["robots"], "tasks": []}).robots)
            fleet = cls(
                stored.id,
                robots,
                None if name is None else maps[name],
                objective=spec["objective"],
                policy=spec["policy"],
                seed=spec["seed"],
                replan_budget=spec["replan_budget"],
                speed=float(state["speed"]),
                max_tasks=max_tasks,
            )
            fleet.dispatcher.restore(state["dispatcher"])
            fleet.executor = KinematicFleet(
                fleet.dispatcher,
                starts={k: tuple(v) for k, v in state["positions"].items()},
                paths=fleet._paths,
                driven=state["distances"],
            )
            fleet.time = float(state["time"])
            fleet._num_added = int(state["num_added"])
            fleet._events = list(state["events"])
            fleet.error = state["error"]
        except StoreError:
            raise
        except (InputError, KeyError, TypeError, ValueError) as exc:
            detail = getattr(exc, "detail", None) or str(exc)
            raise StoreError(f"{where} cannot be restored: {detail}") from None
        fleet.store = store
        return fleet

    def stored_state(self) -> dict[str, Any]:
        """What :meth:`restore` needs beside the spec: the dispatcher's snapshot and the shift's."""
        with self._lock:
            return {
                "dispatcher": self.dispatcher.snapshot(),
                "time": self.time,
                "speed": self.speed,
                "positions": {k: list(v) for k, v in self.executor.positions().items()},
                "distances": self.executor.distances(),
                "num_added": self._num_added,
                "events": list(self._events),
                "error": self.error,
            }

    def save(self) -> None:
        """Commit the fleet to its store (if any) now; the caller answers only after this."""
        if self.store is None:
            return
        with self._lock:
            self.store.save_fleet(self.id, STORE_KIND, self._spec, self.stored_state())
            self._saved_at = time.monotonic()

    # --- events -----------------------------------------------------------------------
    def release(self, tasks: list[Any]) -> dict[str, Any]:
        """Release tasks (JSON) now; the dispatcher plans them (or rejects each with why)."""
        with self._lock:
            parsed: list[Task] = []
            taken = {t["id"] for t in self.dispatcher.state()["tasks"]}
            if len(taken) + len(tasks) > self.max_tasks:
                raise too_large(
                    f"the fleet has {len(taken)} tasks; this server keeps at most "
                    f"{self.max_tasks} per fleet (--max-tasks)"
                )
            for data in tasks:
                while f"c{self._num_added + 1}" in taken:
                    self._num_added += 1
                task = parse_task(data, f"c{self._num_added + 1}")
                taken.add(task.id)
                parsed.append(task)
            with library_errors():
                update = self.dispatcher.release_many(parsed, self.time)
            self._changed()
            self.save()
            return {
                "released": [t.id for t in parsed],
                "rejected": [{"task": t, "reason": why} for t, why in update.rejected],
                "state": self.state(),
            }

    def fail(self, robot_id: str) -> dict[str, Any]:
        """``robot_id`` stops where it is now; its tasks go to the others."""
        with self._lock:
            self._check_robot(robot_id)
            with library_errors():
                update = self.dispatcher.fail(robot_id, self.time, self._position(robot_id))
            self.executor.advance_to(self.time)  # the executor stops the robot
            self._changed()
            self.save()
            return {"reassigned": update.reassigned, "state": self.state()}

    def recover(self, robot_id: str) -> dict[str, Any]:
        """``robot_id`` works again from where it stopped."""
        with self._lock:
            self._check_robot(robot_id)
            with library_errors():
                self.dispatcher.recover(robot_id, self.time)
            self.executor.advance_to(self.time)
            self._changed()
            self.save()
            return {"state": self.state()}

    def configure(self, changes: Mapping[str, Any]) -> dict[str, Any]:
        """Change ``speed``, ``running`` or ``objective`` (null: unchanged; re-plans at once)."""
        check_fields(changes, ("speed", "running", "objective"), "fleet")
        changes = {k: v for k, v in changes.items() if v is not None}  # null: unchanged
        with self._lock:
            speed = _speed(changes["speed"]) if "speed" in changes else self.speed
            running = changes.get("running", self.running)
            if not isinstance(running, bool):
                raise invalid(f"running must be true or false, got {running!r}")
            if "objective" in changes:
                self._set_objective(changes["objective"])
            self.speed = speed
            self.set_running(running)
            self._changed()
            self.save()
            return self.state()

    def _set_objective(self, objective: Any) -> None:
        with library_errors():
            parsed = parse_objective(objective)
        self.dispatcher.objective = parsed  # a public attribute, read at each re-plan
        self._spec["objective"] = parsed.name
        with library_errors():
            self.dispatcher.replan(self.time)

    def set_running(self, running: bool) -> None:
        """Start or pause the shift clock."""
        with self._lock:
            if running and not self.running:
                self._wall = time.monotonic()
            self.running = running
            self._changed()

    def step(self) -> None:
        """Advance the shift by the wall time since the last step, times ``speed``.

        A step that fails (which would be a bug) pauses the shift and keeps
        the reason in ``error`` rather than killing the clock of every fleet.
        """
        with self._lock:
            if not self.running:
                return
            now = time.monotonic()
            wall = min(MAX_WALL_STEP_S, now - (self._wall or now))
            self._wall = now
            target = self.time + wall * self.speed
            try:
                events = self.executor.advance_to(target)
                self.dispatcher.tick(target)
            except Exception as exc:
                self.running, self.error = False, f"{type(exc).__name__}: {exc}"
                self._changed()
                return
            self.time = target
            self._events = (self._events + events)[-50:]
            self._changed()
            # a pickup or delivery is committed before any answer can show it
            if events or now - self._saved_at >= POSITION_COMMIT_S:
                try:
                    self.save()
                except Exception as exc:  # a full disk: stop the shift, say why
                    self.running = False
                    self.error = f"the store cannot be written: {type(exc).__name__}: {exc}"
                    self._changed()

    # --- state ------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """The shift as JSON: robots, tasks with points and ETAs, paths, plan and metrics."""
        with self._lock:
            if self._snapshot is not None and self._snapshot[0] == self.version:
                return self._snapshot[1]
            d = self.dispatcher
            raw = d.state()
            plan = d.plan
            schedule = d.schedule
            positions = self.executor.positions()
            planned_robot = {t: rid for rid, route in plan.routes.items() for t in route}
            tasks = []
            for entry in raw["tasks"]:
                task = d.task(entry["id"])
                times = schedule.get(task.id)
                tasks.append(
                    {
                        **entry,
                        "robot": entry["robot"] or planned_robot.get(task.id),
                        "pickup": list(task.pickup),
                        "dropoff": list(task.dropoff),
                        "eta_pickup_s": None if times is None else times.pickup_s,
                        "eta_dropoff_s": None if times is None else times.dropoff_s,
                    }
                )
            robots = []
            for entry in raw["robots"]:
                rid = entry["id"]
                robots.append({**entry, "position": list(positions[rid])})
            delivered = [
                t["dropoff_s"] - t["release_s"]
                for t in tasks
                if t["status"] == "delivered" and t["dropoff_s"] is not None
            ]
            metrics = {
                **raw["metrics"],
                "mean_delivery_s": sum(delivered) / len(delivered) if delivered else None,
                "distance_m": float(sum(self.executor.distances().values())),
            }
            out = {
                "id": self.id,
                "version": self.version,
                "map": None if self.map is None else self.map.name,
                "objective": d.objective.name,
                "policy": d.policy,
                "speed": self.speed,
                "running": self.running,
                "time": self.time,
                "error": self.error,
                "robots": robots,
                "tasks": tasks,
                "paths": {rid: self._path_of(rid, plan.route(rid)) for rid in positions},
                "plan": {
                    "routes": {rid: list(r) for rid, r in plan.routes.items()},
                    "schedule": {
                        t: {"robot": s.robot, "pickup_s": s.pickup_s, "dropoff_s": s.dropoff_s}
                        for t, s in schedule.items()
                    },
                },
                "events": list(self._events),
                "metrics": metrics,
            }
            clean: dict[str, Any] = _finite(out)
            self._snapshot = (self.version, clean)
            return clean

    def _path_of(self, rid: str, route: tuple[str, ...]) -> list[list[float]]:
        """The polyline ``rid`` will drive: the rest of its current leg, then its stops."""
        d = self.dispatcher
        if d.status(rid) == "failed":
            return []
        here = self._position(rid)
        stops: list[Point] = []
        for k, tid in enumerate(route):
            task = d.task(tid)
            if not (k == 0 and d.status(rid) == "carrying"):
                stops.append(task.pickup)
            stops.append(task.dropoff)
        if not stops:
            return []
        out = [list(here), *self._current_leg(rid, stops[0])]
        for a, b in itertools.pairwise(stops):
            out.extend(self._leg(a, b)[1:])
        return out

    def _current_leg(self, rid: str, stop: Point) -> list[list[float]]:
        """What is left of the leg ``rid`` drives now (the executor's own path)."""
        mover = getattr(self.executor, "_movers", {}).get(rid)
        rest = getattr(mover, "path", None)
        if rest:
            return [list(p) for p in rest]
        return [list(stop)]

    def _leg(self, a: Point, b: Point) -> list[list[float]]:
        key = (a, b)
        if key not in self._legs:
            pts = [list(a), list(b)] if self._paths is None else self._paths(a, b).tolist()
            self._legs[key] = pts
            if len(self._legs) > 4096:
                self._legs.popitem(last=False)
        return self._legs[key]

    def _position(self, rid: str) -> Point:
        return self.executor.positions()[rid]

    def _check_robot(self, rid: str) -> None:
        if rid not in self.executor.positions():
            raise not_found(f"fleet {self.id!r} has no robot {rid!r}")

    def _changed(self) -> None:
        self.version += 1
        self.touched = time.monotonic()


class FleetStore:
    """Live fleets by id, at most ``config.max_fleets`` (idle ones are forgotten first)."""

    def __init__(
        self, maps: dict[str, ServerMap], config: ServeConfig, store: Store | None = None
    ) -> None:
        self._maps = maps
        self._config = config
        self._max = config.max_fleets
        self._fleets: dict[str, LiveFleet] = {}
        self._lock = threading.Lock()
        self._store = store
        #: Fleets and tasks taken up from the store at start-up.
        self.restored = {"fleets": 0, "tasks": 0}

    def restore(self) -> None:
        """Take up every fleet of the store, paused (its shift clock waits for a start).

        Raises
        ------
        StoreError
            If a stored fleet cannot be rebuilt (see :meth:`LiveFleet.restore`).
        """
        if self._store is None:
            return
        for stored in self._store.fleets(STORE_KIND):
            fleet = LiveFleet.restore(
                stored, self._maps, max_tasks=self._config.max_tasks, store=self._store
            )
            self._fleets[fleet.id] = fleet
            self.restored["fleets"] += 1
            self.restored["tasks"] += stored.num_tasks

    def create(self, body: Mapping[str, Any]) -> LiveFleet:
        """A fleet from a ``POST /fleets`` body; its ``tasks`` are released at time 0."""
        check_fields(body, FLEET_FIELDS, "fleet")
        config = self._config
        names = tuple(self._maps)
        name = parse_map_name(body["map"], names) if "map" in body else names[0]
        raw_robots = body.get("robots")
        if raw_robots is None:  # null is the schema's default: the paper's robots
            raw_robots = _paper_robots()
        if isinstance(raw_robots, list) and len(raw_robots) > config.max_robots:
            raise too_large(
                f"the fleet has {len(raw_robots)} robots; this server accepts at most "
                f"{config.max_robots} (--max-robots)"
            )
        raw_tasks = body.get("tasks", [])
        if not isinstance(raw_tasks, list):
            raise invalid("fleet 'tasks' must be a list of tasks")

        with library_errors():
            robots = list(problem_from_dict({"robots": raw_robots, "tasks": []}).robots)
            if name is not None:  # a robot must stand where it can drive
                for r in robots:
                    self._maps[name].space.check_point(r.start, f"robot {r.id!r}: start")
        with library_errors():
            objective = parse_objective(body.get("objective", "delivery")).name
        budget = body.get("replan_budget", 0.2)
        if isinstance(budget, (int, float)) and budget > config.max_time_limit:
            raise invalid(
                f"replan_budget {budget:g} s exceeds this server's limit of "
                f"{config.max_time_limit:g} s (--max-time-limit)"
            )
        policy = body.get("policy", "replan")
        if not isinstance(policy, str) or policy not in POLICIES:
            raise invalid(f"unknown policy {policy!r}; choose from {', '.join(POLICIES)}")
        fleet = LiveFleet(
            uuid.uuid4().hex[:12],
            robots,
            None if name is None else self._maps[name],
            objective=objective,
            policy=policy,
            seed=body.get("seed", 0),
            replan_budget=budget,
            speed=_speed(body.get("speed", 10.0)),
            max_tasks=config.max_tasks,
        )
        if raw_tasks:
            fleet.release(raw_tasks)
        with self._lock:
            self._make_room()
            self._fleets[fleet.id] = fleet
        fleet.store = self._store
        try:
            fleet.save()
        except BaseException:
            with self._lock:
                self._fleets.pop(fleet.id, None)
            raise
        return fleet

    def _make_room(self) -> None:
        while len(self._fleets) >= self._max:
            idle = [f for f in self._fleets.values() if not f.running and f.subscribers == 0]
            if not idle:
                raise queue_full(
                    f"this server runs at most {self._max} fleets and all are in use; "
                    "delete one (DELETE /fleets/{id}) or retry later"
                )
            gone = min(idle, key=lambda f: f.touched).id
            if self._store is not None:
                self._store.delete_fleet(gone)
            del self._fleets[gone]

    def get(self, fleet_id: str) -> LiveFleet:
        """The fleet ``fleet_id`` (404 if unknown)."""
        with self._lock:
            fleet = self._fleets.get(fleet_id)
        if fleet is None:
            raise not_found(f"unknown fleet {fleet_id!r}")
        return fleet

    def delete(self, fleet_id: str) -> None:
        """Forget a fleet."""
        fleet = self.get(fleet_id)
        fleet.set_running(False)
        if self._store is not None:
            self._store.delete_fleet(fleet_id)
        with self._lock:
            self._fleets.pop(fleet_id, None)

    def running(self) -> list[LiveFleet]:
        """The fleets whose shift clock runs."""
        with self._lock:
            return [f for f in self._fleets.values() if f.running]

    def __len__(self) -> int:
        with self._lock:
            return len(self._fleets)


__all__ = ["FleetStore", "LiveFleet", "parse_task"]
