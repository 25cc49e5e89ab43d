"""``mrta vda5050 run``: the online dispatcher as a VDA 5050 2.1.0 master control over MQTT.

The master holds no planning logic: it turns VDA 5050 messages into
:class:`~mrta.dispatch.Dispatcher` events (as :mod:`mrta.ros.node` does for
ROS 2 topics) and the dispatcher's plan into orders
(:mod:`mrta.vda5050.orders`). Topics, for manufacturer ``M`` and every
vehicle ``S`` (serial number = robot id of the instance):

===================================  ===  ===============  =======================
topic                                dir  QoS, retained    what
===================================  ===  ===============  =======================
``uagv/v2/M/S/state``                in   0                progress, position, errors
``uagv/v2/M/S/connection``           in   1, retained      ONLINE / OFFLINE / CONNECTIONBROKEN
``uagv/v2/M/S/order``                out  0, never         orders and order updates
``uagv/v2/M/S/instantActions``       out  0, never         ``cancelOrder``
``mrta/v1/task_requests``            in   1                task JSON (as ``mrta ros``)
``mrta/v1/task_responses``           out  1                ``{"task_id", "accepted", "error"}``
===================================  ===  ===============  =======================

Events: ``pick`` FINISHED -> reached pickup; ``drop`` FINISHED -> delivered;
``agvPosition`` -> position; CONNECTIONBROKEN / OFFLINE, a FATAL error, or
a FAILED pick or drop -> failure; ONLINE and then a state without a FATAL
error -> recovery (a failure by a FATAL error also ends when the error is
gone). An order counts as accepted only when the vehicle's state echoes its
``orderId`` and ``orderUpdateId``; until then it is re-sent every
``resend_s`` seconds, at most ``max_sends`` times (then the vehicle is taken
as failed). A message that cannot be read is logged in one line and dropped.

With a store (``db``, see :mod:`mrta.store`) every event is committed, task
responses go out only once their task is committed, an order only once it
(and its pick/drop action ids) is, and positions at most once a second. A
master restarted on the same store takes up the open tasks once every vehicle
has reported a state: the picks and drops that the vehicles finished while it
was away (in the state of the order it had sent) become events, then it
re-plans from where the vehicles are and sends new orders (cancelling the old
ones). The dispatcher knows nothing of the store.
"""

from __future__ import annotations

import math
import sys
import time
import uuid
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from mrta.dispatch import Dispatcher, Update
from mrta.dispatch.run import RunResult
from mrta.dispatch.scenario import DynamicInstance
from mrta.errors import InputError, MrtaError, UnreachableError
from mrta.limits import coordinate
from mrta.problem import Point, Task
from mrta.store import Store, StoredFleet, StoreError, open_store
from mrta.vda5050.fake_agv import DEFAULT_MAP_ID
from mrta.vda5050.messages import (
    DEFAULT_INTERFACE,
    Headers,
    check_id,
    encode,
    parse_message,
    split_topic,
    topic,
)
from mrta.vda5050.orders import OrderStop, VehicleOrder, cancel_order_body, route_stops, split_base

if TYPE_CHECKING:
    from mrta.maps import FreeSpace
    from mrta.vda5050.mqtt import Link

#: Task requests in, answers out (the task JSON of ``mrta ros``; see :mod:`mrta.ros.protocol`).
REQUESTS_TOPIC = "mrta/v1/task_requests"
RESPONSES_TOPIC = "mrta/v1/task_responses"
#: Seconds before an order or cancel without an echo in the state is sent again, and how often.
RESEND_S = 1.5
MAX_SENDS = 5
#: Seconds the master waits at start for every vehicle to be ONLINE with a state.
WAIT_S = 5.0
#: Seconds between two turns of the main loop when nothing arrives.
TICK_S = 0.05
_TERMINAL = ("FINISHED", "FAILED")
#: ``kind`` and id of the master's fleet in its store (one master per store file).
STORE_KIND = "vda5050"
STORE_FLEET = "vda5050"
#: Seconds between two commits in which nothing but vehicles' positions changed.
POSITION_COMMIT_S = 1.0


@dataclass
class _Pending:
    """A message sent to a vehicle and not yet echoed by its state."""

    kind: str  # "order" | "cancel"
    body: dict[str, Any]
    key: str  # orderId (order) or actionId (cancel)
    update_id: int = 0
    sends: int = 1
    sent_at: float = 0.0
    first_sent_at: float = 0.0


@dataclass
class _Vehicle:
    serial: str
    online: bool = False
    heard: bool = False  # a state since the last ONLINE
    state: dict[str, Any] | None = None
    position: Point | None = None
    order: VehicleOrder | None = None
    pending: _Pending | None = None
    finished: set[str] = field(default_factory=set)  # action ids seen FINISHED
    failed_actions: set[str] = field(default_factory=set)  # action ids seen FAILED
    cancelled: set[str] = field(default_factory=set)  # action ids failed by our cancelOrder
    failure: str | None = None  # why the dispatcher holds it failed
    gave_up: bool = False  # no answer to resends: wait for a reconnect
    distance_m: float = 0.0
    busy_s: float = 0.0
    last_state_s: float | None = None


def is_busy(state: dict[str, Any]) -> bool:
    """The vehicle executes an order or waits for its update (rule 3 of the standard's figure 8).

    Examples
    --------
    >>> is_busy({"nodeStates": [], "actionStates": [{"actionStatus": "FINISHED"}]})
    False
    """
    return bool(state.get("nodeStates")) or any(
        a.get("actionStatus") not in _TERMINAL
        and a.get("actionType") not in ("cancelOrder", "stateRequest", "factsheetRequest")
        for a in state.get("actionStates", [])
    )


def _stderr_log(text: str) -> None:
    stamp = time.strftime("%H:%M:%S")
    print(f"{stamp} mrta vda5050: {text}", file=sys.stderr, flush=True)


class Master:
    """The master control: one dispatcher, one MQTT link, one vehicle per robot.

    Parameters
    ----------
    instance
        Robots (the vehicles; serial number = robot id) and tasks released
        at their ``release`` times (seconds after the start).
    broker_url
        ``mqtt://HOST:PORT``.
    manufacturer
        The vehicles' manufacturer (second topic level).
    interface
        First topic level (default ``uagv``).
    objective, policy, replan_budget, replan_iterations, seed
        The dispatcher's (see :class:`~mrta.dispatch.Dispatcher`).
    space
        A map's free space: geodesic costs, and via nodes around obstacles.
    map_id
        ``mapId`` of the order nodes.
    resend_s, max_sends
        Re-sending of an order that the vehicle's state does not echo.
    wait_s
        Seconds to wait at start for every vehicle (the missing ones start failed).
    log
        Where the one-line log goes (default: stderr).
    db
        A store file (:class:`mrta.store.Store`): open tasks, orders and
        plans survive a restart. ``None`` or ``":memory:"``: nothing is kept.

    Raises
    ------
    InputError
        For an id that VDA 5050 does not allow, fleet events in the
        instance, or an option the dispatcher refuses.
    StoreError
        If ``db`` is no intact store, another process holds it, or it holds
        the fleet of other vehicles (one line naming the file).
    """

    def __init__(
        self,
        instance: DynamicInstance,
        broker_url: str,
        *,
        manufacturer: str,
        interface: str = DEFAULT_INTERFACE,
        objective: str = "delivery",
        policy: str = "replan",
        replan_budget: float = 0.2,
        replan_iterations: int | None = None,
        seed: int = 0,
        space: FreeSpace | None = None,
        map_id: str = DEFAULT_MAP_ID,
        resend_s: float = RESEND_S,
        max_sends: int = MAX_SENDS,
        wait_s: float = WAIT_S,
        log: Callable[[str], None] | None = None,
        db: str | None = None,
    ) -> None:
        from mrta.vda5050.mqtt import parse_broker

        check_id(manufacturer, "manufacturer")
        check_id(interface, "interface")
        check_id(map_id, "map id")
        for robot in instance.problem.robots:
            check_id(robot.id, "robot (serial number)")
        for task in instance.problem.tasks:
            check_id(task.id, "task")
        if instance.events:
            raise InputError(
                "the instance lists fleet 'events' (failures); real vehicles report their own, "
                "so remove them for mrta vda5050 run"
            )
        if not (math.isfinite(resend_s) and resend_s > 0):
            raise InputError(f"resend interval must be > 0 s, got {resend_s}")
        if isinstance(max_sends, bool) or not isinstance(max_sends, int) or max_sends < 1:
            raise InputError(f"max sends must be an integer >= 1, got {max_sends!r}")
        self.broker = parse_broker(broker_url)
        self.instance = instance
        self.manufacturer = manufacturer
        self.interface = interface
        self.map_id = map_id
        self.resend_s = float(resend_s)
        self.max_sends = max_sends
        self.wait_s = float(wait_s)
        self._space = space
        self.dispatcher = Dispatcher(
            instance.problem.robots,
            objective=objective,
            policy=policy,
            replan_budget=replan_budget,
            replan_iterations=replan_iterations,
            costs=space,
            seed=seed,
        )
        self.log = log or _stderr_log
        self.vehicles = {r.id: _Vehicle(r.id) for r in instance.problem.robots}
        self._headers = {r.id: Headers(manufacturer, r.id) for r in instance.problem.robots}
        self._session = uuid.uuid4().hex[:6]
        self._num_orders = 0
        self._num_cancels = 0
        self._pending_releases = sorted(instance.problem.tasks, key=lambda t: t.release)
        self._requests: list[Task] = []  # checked, waiting for the next turn
        self._known = {t.id for t in instance.problem.tasks}
        self._stops: list[dict[str, Any]] = []
        self._unknown_serials: set[str] = set()
        self.sent: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.counts: Counter[str] = Counter()  # orders, updates, cancels, resends, refused
        #: Seconds from sending an order (or update) to the state that echoes it.
        self.accept_latencies: list[float] = []
        self._t0: float | None = None
        self._link: Link | None = None
        self._spec: dict[str, Any] = {
            "robots": [r.id for r in instance.problem.robots],
            "manufacturer": manufacturer,
            "interface": interface,
            "objective": objective,
            "policy": policy,
            "replan_budget": replan_budget,
            "seed": seed,
        }
        self._stored: StoredFleet | None = None
        self._saved_at = 0.0
        self.num_saves = 0  # commits to the store, for tests and logs
        self._store = open_store(db)  # last: nothing after it can fail but its own checks
        if self._store is not None:
            self._open_store(self._store)

    # ------------------------------------------------------------------ store
    def _open_store(self, store: Store) -> None:
        """Find the fleet of an earlier run in ``store``; its tasks are not released again."""
        try:
            found = [f for f in store.fleets(STORE_KIND) if f.id == STORE_FLEET]
            if not found:
                return
            stored = found[0]
            robots = list(stored.spec.get("robots", []))
            if robots != self._spec["robots"]:
                raise StoreError(
                    f"store {store.path} holds the tasks of vehicles {', '.join(robots)}; "
                    f"this master drives {', '.join(self._spec['robots'])} (give another --db)"
                )
            had = {e["task"]["id"] for e in stored.state["dispatcher"]["tasks"]}
            self._known |= had
            self._pending_releases = [t for t in self._pending_releases if t.id not in had]
            self._stored = stored
        except BaseException:
            store.close()
            self._store = None
            raise

    @property
    def store(self) -> Store | None:
        """The open store, or ``None``."""
        return self._store

    def close(self) -> None:
        """Let go of the store (:meth:`run` does it when it ends)."""
        if self._store is not None:
            self._store.close()
            self._store = None

    def _save(self) -> None:
        """Commit the dispatcher's state and the vehicles' orders (if there is a store)."""
        if self._store is None or not self.started:
            return
        orders = {}
        for v in self.vehicles.values():
            if v.order is not None:
                orders[v.serial] = {
                    "order_id": v.order.order_id,
                    "actions": {
                        a: [ref.task, ref.kind, ref.sequence_id]
                        for a, ref in v.order.actions.items()
                    },
                    "finished": sorted(v.finished & set(v.order.actions)),
                }
        self._store.save_fleet(
            STORE_FLEET,
            STORE_KIND,
            self._spec,
            {
                "dispatcher": self.dispatcher.snapshot(),
                "wall_t0": time.time() - self.now(),
                "orders": orders,
            },
        )
        self._saved_at = time.monotonic()
        self.num_saves += 1

    def _take_up(self, stored: StoredFleet) -> None:
        """Restore the stored run: catch up on finished picks and drops, re-plan from here."""
        d = self.dispatcher
        snap = stored.state["dispatcher"]
        d.restore(snap)
        # time goes on from the stored run: the wall time since its start, or where it stopped
        then = float(snap["time"])
        elapsed = time.time() - float(stored.state.get("wall_t0", time.time() - then))
        self._t0 = time.monotonic() - max(then, elapsed)
        now = self.now()
        for v in self.vehicles.values():
            v.last_state_s = now if v.last_state_s is not None else None  # busy time from here
            if v.position is not None:
                d.position(v.serial, v.position, now)
        for serial, order in stored.state.get("orders", {}).items():
            veh = self.vehicles.get(serial)
            if veh is None or veh.state is None or veh.state["orderId"] != order["order_id"]:
                continue
            done = set(order["finished"])
            news = sorted(
                (order["actions"][a["actionId"]][2], a["actionId"])
                for a in veh.state["actionStates"]
                if a["actionStatus"] == "FINISHED"
                and a["actionId"] in order["actions"]
                and a["actionId"] not in done
            )
            for _, aid in news:
                task, kind = order["actions"][aid][:2]
                call = d.reached_pickup if kind == "pickup" else d.delivered
                what = "pick" if kind == "pickup" else "drop"
                try:
                    call(serial, task, now)
                except MrtaError as exc:
                    self.log(f"{serial}: {what} of {task} FINISHED while away, refused: {exc}")
                    continue
                self.log(f"{serial}: {what} of {task} FINISHED while the master was away")
                self._stops.append({"time": now, "robot": serial, "task": task, "type": kind})
        d.replan(now)  # every route from where the vehicles are now
        open_ = [
            t["id"] for t in d.state()["tasks"] if t["status"] in ("open", "assigned", "picked")
        ]
        listed = f": {', '.join(open_)}" if open_ else ""
        where = "" if self._store is None else f" from store {self._store.path}"
        self.log(f"took up {len(open_)} open task(s){where}{listed}")

    # ------------------------------------------------------------------- time
    @property
    def started(self) -> bool:
        """True once the dispatcher's clock runs."""
        return self._t0 is not None

    def now(self) -> float:
        """Dispatcher time: seconds since the start (0 before it)."""
        return 0.0 if self._t0 is None else max(0.0, time.monotonic() - self._t0)

    # -------------------------------------------------------------------- run
    def run(
        self,
        *,
        until_done: bool = False,
        duration_s: float | None = None,
        should_stop: Callable[[], bool] | None = None,
        on_progress: Callable[[float, int, int], None] | None = None,
    ) -> RunResult:
        """Serve until every task is settled (``until_done``), ``duration_s`` or ``should_stop``.

        Raises
        ------
        MrtaError
            If the broker cannot be reached.
        """
        from mrta.solvers import warm
        from mrta.vda5050.mqtt import Link

        # The solvers' kernels loaded (compiled on a cold cache) before the vehicles are heard,
        # so that the first plan after a restart waits for nothing but their states.
        warm.warm_up_all(load=True)
        wall0 = time.perf_counter()
        base = f"{self.interface}/v2/{self.manufacturer}/+"
        self._link = Link(
            self.broker,
            f"mrta-master-{self.manufacturer}-{self._session}",
            subscriptions=[(f"{base}/state", 0), (f"{base}/connection", 1), (REQUESTS_TOPIC, 1)],
        )
        self._link.connect()
        self.log(
            f"master on {self.broker.url} for {self.manufacturer}: "
            f"vehicles {', '.join(self.vehicles)}; "
            f"store {self._store.path if self._store is not None else 'none'}"
            f"{' (with open tasks to take up)' if self._stored is not None else ''}; "
            f"waiting up to {self.wait_s:g} s for them"
        )
        interrupted = False
        try:
            self._wait_for_vehicles(should_stop)
            self._start()
            while True:
                if should_stop is not None and should_stop():
                    interrupted = True
                    break
                item = self._link.get(TICK_S)
                if item is not None:
                    self._handle_safely(*item)
                self._turn()
                if on_progress is not None:
                    on_progress(self.now(), self._num_settled(), len(self._known))
                if until_done and self._done():
                    break
                if duration_s is not None and self.now() >= duration_s:
                    break
        finally:
            now = self.now()
            self._start()  # a run stopped while waiting still reports its tasks
            # not committed: a restart on the store takes the open tasks up again
            self.dispatcher.close(now, f"run interrupted at {now:.1f} s" if interrupted else None)
            self._link.close()
            self.close()
        return self._result(interrupted, time.perf_counter() - wall0)

    def _wait_for_vehicles(self, should_stop: Callable[[], bool] | None) -> None:
        assert self._link is not None
        end = time.monotonic() + self.wait_s
        while time.monotonic() < end:
            if all(v.online and v.state is not None for v in self.vehicles.values()):
                return
            if should_stop is not None and should_stop():
                return
            item = self._link.get(TICK_S)
            if item is not None:
                self._handle(*item)

    def _start(self) -> None:
        """Start the clock: vehicles at their reported positions; the missing ones failed."""
        if self._t0 is not None:
            return
        if self._stored is not None:
            stored, self._stored = self._stored, None
            self._take_up(stored)
        else:
            self._t0 = time.monotonic()
            for v in self.vehicles.values():
                if v.position is not None:
                    self.dispatcher.position(v.serial, v.position, 0.0)
        self._save()
        for v in self.vehicles.values():
            if not (v.online and v.state is not None):
                self._fail(v, "not ONLINE with a state at the start")
            else:
                v.heard = True
        self.log("dispatching")
        self._turn()

    def _done(self) -> bool:
        if self._pending_releases or self._requests:
            return False
        m = self.dispatcher.metrics()
        return bool(m["num_released"] == m["num_delivered"] + m["num_rejected"])

    def _num_settled(self) -> int:
        m = self.dispatcher.metrics()
        return int(m["num_delivered"] + m["num_rejected"])

    # ---------------------------------------------------------------- a turn
    def _turn(self) -> None:
        """Release what is due, re-send what was not echoed."""
        if not self.started:
            return
        now = self.now()
        due = []
        while self._pending_releases and self._pending_releases[0].release <= now:
            due.append(self._pending_releases.pop(0))
        requested, self._requests = self._requests, []
        if due or requested:
            self._release(due, requested, now)
        for v in self.vehicles.values():
            p = v.pending
            if p is None or now - p.sent_at < self.resend_s:
                continue
            if p.sends >= self.max_sends:
                self._give_up(v, p)
            else:
                p.sends += 1
                p.sent_at = now
                self.counts["resends"] += 1
                self._send(v, "order" if p.kind == "order" else "instantActions", p.body)

    def _release(self, due: list[Task], requested: list[Task], now: float) -> None:
        tasks = due + [replace(t, release=now) for t in requested]
        try:
            update = self.dispatcher.release_many(tasks, now)
        except MrtaError as exc:
            for t in requested:
                self._respond(t.id, str(exc))
            self.log(f"release of {', '.join(t.id for t in tasks)} refused: {exc}")
            return
        self._save()  # a task is answered only once it is stored
        rejected = dict(update.rejected)
        for t in requested:
            why = rejected.get(t.id)
            self._respond(t.id, None if why is None else f"task {t.id!r} rejected: {why}")
        for tid, why in update.rejected:
            self.log(f"task {tid} rejected: {why}")
        self.log(f"released {', '.join(t.id for t in tasks)}")
        self._after(update)

    # --------------------------------------------------------------- messages
    def _handle_safely(self, name: str, payload: bytes, retained: bool) -> None:
        """:meth:`_handle`, and a message that breaks it is logged, not fatal: serving goes on."""
        try:
            self._handle(name, payload, retained)
        except Exception as exc:  # a defect must not stop the fleet
            self.counts["refused"] += 1
            self.log(f"internal error on a message of {name}: {type(exc).__name__}: {exc}")

    def _handle(self, name: str, payload: bytes, retained: bool) -> None:
        if name == REQUESTS_TOPIC:
            self.received["task_requests"] += 1
            self._on_request(payload)
            return
        where = split_topic(name)
        if where is None:
            return
        serial, kind = where
        self.received[kind] += 1
        v = self.vehicles.get(serial)
        if v is None:
            if serial not in self._unknown_serials:
                self._unknown_serials.add(serial)
                self.log(f"ignored {kind} of {serial}: not a vehicle of this instance")
            return
        try:
            msg = parse_message(payload, kind, f"{kind} of {serial}")
            if msg["serialNumber"] != serial or msg["manufacturer"] != self.manufacturer:
                raise InputError(
                    f"{kind} on the topic of {serial} names "
                    f"{msg['manufacturer']}/{msg['serialNumber']}"
                )
        except InputError as exc:
            self.counts["refused"] += 1
            self.log(f"ignored: {exc}")
            return
        if kind == "connection":
            self._on_connection(v, msg)
        elif kind == "state":
            self._on_state(v, msg)

    def _on_request(self, payload: bytes) -> None:
        from mrta.ros import protocol

        text = payload.decode("utf-8", "replace")
        tid = protocol.request_task_id(text)
        try:
            task = protocol.parse_task_request(text)
            check_id(task.id, "task")
            if task.id in self._known:
                raise InputError(f"task {task.id!r} was requested already")
        except InputError as exc:
            self._respond(tid, str(exc))
            self.log(f"task request refused: {exc}")
            return
        self._known.add(task.id)
        self._requests.append(task)

    def _on_connection(self, v: _Vehicle, msg: dict[str, Any]) -> None:
        state = msg["connectionState"]
        if state == "ONLINE":
            if not v.online:
                self.log(f"{v.serial}: ONLINE")
            v.online, v.heard, v.gave_up = True, False, False
            return
        if v.online or not self.started:
            self.log(f"{v.serial}: {state}")
        v.online = False
        v.pending = None
        if self.started and v.failure is None:
            self._fail(v, f"connection {state}")

    def _on_state(self, v: _Vehicle, msg: dict[str, Any]) -> None:
        now = self.now()
        pos = msg.get("agvPosition")
        point = None
        if pos is not None and pos.get("positionInitialized", False):
            try:  # the library's bounds: finite, at most 1e7 m (1e308 is finite)
                x = coordinate(pos["x"], f"state of {v.serial}: agvPosition.x")
                point = (x, coordinate(pos["y"], f"state of {v.serial}: agvPosition.y"))
            except InputError as exc:
                self.counts["refused"] += 1
                self.log(f"ignored: {exc}")
                point = None
            if point is not None and v.position is not None and self.started:
                v.distance_m += math.dist(v.position, point)
        if v.last_state_s is not None and v.state is not None and is_busy(v.state):
            v.busy_s += now - v.last_state_s
        v.last_state_s = now
        v.state = msg
        if point is not None:
            v.position = point
        if not self.started:
            return
        self._check_pending(v, msg)
        self._action_events(v, msg)
        fatal = [e for e in msg["errors"] if e["errorLevel"] == "FATAL"]
        rid = v.serial
        if fatal and v.failure is None:
            self._fail(v, f"FATAL error {fatal[0]['errorType']}", "fatal")
        elif self.dispatcher.status(rid) == "failed" and v.online and not fatal:
            fresh = not v.heard
            if fresh or v.failure == "fatal":
                self._recover(v)
        elif point is not None and self.dispatcher.status(rid) != "failed":
            self._event(v, "position", lambda d, t: d.position(rid, point, t), quiet=True)
        v.heard = True
        self._sync(v)

    def _check_pending(self, v: _Vehicle, msg: dict[str, Any]) -> None:
        p = v.pending
        if p is None:
            return
        if p.kind == "order":
            if msg["orderId"] == p.key and msg["orderUpdateId"] >= p.update_id:
                v.pending = None
                self.accept_latencies.append(self.now() - p.first_sent_at)
            return
        for a in msg["actionStates"]:
            if a["actionId"] == p.key:
                if a["actionStatus"] in _TERMINAL:
                    v.pending = None
                    v.order = None  # cancelled (or there was none)
                else:
                    p.sent_at = self.now()  # running: it was received
                return

    def _action_events(self, v: _Vehicle, msg: dict[str, Any]) -> None:
        """FINISHED picks and drops of our order become dispatcher events, in route order."""
        order = v.order
        if order is None or msg["orderId"] != order.order_id:
            return
        news = []
        for a in msg["actionStates"]:
            ref = order.actions.get(a["actionId"])
            if ref is None or a["actionId"] in v.finished or a["actionId"] in v.failed_actions:
                continue
            if a["actionStatus"] in _TERMINAL:
                news.append((ref.sequence_id, a, ref))
        for _, a, ref in sorted(news, key=lambda n: n[0]):
            aid = a["actionId"]
            if a["actionStatus"] == "FINISHED":
                v.finished.add(aid)
                self._stop_done(v, ref.task, ref.kind)
            else:
                v.failed_actions.add(aid)
                if aid not in v.cancelled and v.failure is None:
                    why = a.get("resultDescription") or "no reason given"
                    self._fail(v, f"{a['actionType']} of {ref.task} FAILED ({why})", "action")

    # ------------------------------------------------------- dispatcher events
    def _stop_done(self, v: _Vehicle, task: str, kind: str) -> None:
        rid = v.serial
        if kind == "pickup":
            ok = self._event(
                v, f"pick of {task} FINISHED", lambda d, t: d.reached_pickup(rid, task, t)
            )
        else:
            ok = self._event(v, f"drop of {task} FINISHED", lambda d, t: d.delivered(rid, task, t))
        if ok:
            self._stops.append({"time": self.now(), "robot": rid, "task": task, "type": kind})

    def _event(
        self,
        v: _Vehicle,
        what: str,
        call: Callable[[Dispatcher, float], Update],
        *,
        quiet: bool = False,
    ) -> bool:
        """Feed one event to the dispatcher; a refusal is logged (the state is then unchanged)."""
        try:
            update = call(self.dispatcher, self.now())
        except MrtaError as exc:
            self.log(f"{v.serial}: {what} refused: {exc}")
            return False
        if not quiet:
            self.log(f"{v.serial}: {what}")
        saves = self.num_saves
        self._after(update)  # an order sent here was committed first, with this event
        if self.num_saves == saves and (
            not quiet or time.monotonic() - self._saved_at >= POSITION_COMMIT_S
        ):
            self._save()
        return True

    def _fail(self, v: _Vehicle, why: str, cause: str = "connection") -> None:
        v.failure = cause
        if self.dispatcher.status(v.serial) == "failed":
            return
        rid = v.serial
        self._event(v, f"failed ({why})", lambda d, t: d.fail(rid, t, v.position))
        self._stops.append({"time": self.now(), "robot": rid, "task": None, "type": "fail"})

    def _recover(self, v: _Vehicle) -> None:
        rid = v.serial
        v.failure = None
        self._event(v, "recovered", lambda d, t: d.recover(rid, t, v.position))
        self._stops.append({"time": self.now(), "robot": rid, "task": None, "type": "recover"})

    def _after(self, update: Update) -> None:
        """After a dispatcher event: bring every vehicle's order in line with the plan."""
        if update.reassigned:
            self.log(f"moved to another vehicle: {', '.join(update.reassigned)}")
        for v in self.vehicles.values():
            self._sync(v)

    # ------------------------------------------------------------------ orders
    def _desired(self, rid: str) -> list[OrderStop]:
        d = self.dispatcher
        route = d.plan.route(rid)
        carrying = route[0] if route and d.status(rid) == "carrying" else None
        return route_stops(route, carrying, d.task)

    def _sync(self, v: _Vehicle) -> None:
        """Send ``v`` what makes its order follow the dispatcher's route (or nothing)."""
        st = v.state
        if not self.started or not v.online or st is None or v.pending is not None or v.gave_up:
            return
        busy = is_busy(st)
        ours = v.order is not None and st["orderId"] == v.order.order_id
        if self.dispatcher.status(v.serial) == "failed":
            if busy and not _cancelled(st):
                self._cancel(v)
            return
        desired = self._desired(v.serial)
        if busy and not ours:
            if not _cancelled(st):
                self._cancel(v)  # an order that is not this master's (an earlier run, a restart)
            return
        if not busy:
            if desired and v.position is not None:
                self._new_order(v, v.position, desired)
            return
        order = v.order
        assert order is not None
        remaining = [s for s in order.base_stops if order.action_id(s) not in v.finished]
        if desired[: len(remaining)] != remaining:
            self._cancel(v)
            return
        rest = desired[len(remaining) :]
        release, horizon = ([], rest) if remaining else split_base(rest)
        if release or horizon != order.horizon_stops:
            body = order.update(release, horizon)
            self.counts["order_updates"] += 1
            self._send_pending(v, _Pending("order", body, order.order_id, body["orderUpdateId"]))

    def _new_order(self, v: _Vehicle, position: Point, stops: list[OrderStop]) -> None:
        self._num_orders += 1
        order = VehicleOrder(
            f"{v.serial}-{self._session}-{self._num_orders}", self.map_id, self._legs()
        )
        base, horizon = split_base(stops)
        body = order.start(position, base, horizon)
        v.order = order
        self.counts["orders"] += 1
        self._send_pending(v, _Pending("order", body, order.order_id, 0))

    def _cancel(self, v: _Vehicle) -> None:
        self._num_cancels += 1
        action_id = f"{v.serial}-{self._session}-cancel{self._num_cancels}"
        if v.order is not None:
            v.cancelled.update(a for a in v.order.actions if a not in v.finished)
        self.counts["cancels"] += 1
        self.log(f"{v.serial}: cancelOrder")
        self._send_pending(v, _Pending("cancel", cancel_order_body(action_id), action_id))

    def _send_pending(self, v: _Vehicle, p: _Pending) -> None:
        if p.kind == "order":
            self._save()  # its action ids are stored before the vehicle can finish one
        p.sent_at = p.first_sent_at = self.now()
        v.pending = p
        self._send(v, "order" if p.kind == "order" else "instantActions", p.body)

    def _give_up(self, v: _Vehicle, p: _Pending) -> None:
        errs = [
            e.get("errorDescription", e["errorType"]) for e in (v.state or {}).get("errors", [])
        ]
        what = f"order {p.key}/{p.update_id}" if p.kind == "order" else f"cancelOrder {p.key}"
        self.log(
            f"{v.serial}: {what} not taken after {p.sends} sends"
            + (f" (vehicle errors: {'; '.join(errs)})" if errs else "")
            + "; the vehicle is taken as failed until it reconnects"
        )
        v.pending = None
        v.gave_up = True
        if v.order is not None:
            v.cancelled.update(v.order.actions)
        v.order = None
        self._fail(v, "no answer to its orders", "refused")

    def _legs(self) -> Callable[[Point, Point], Sequence[Point]] | None:
        space = self._space
        if space is None:
            return None
        from mrta.geodesic import shortest_path

        def legs(a: Point, b: Point) -> Sequence[Point]:
            try:
                path = shortest_path(space, a, b)
            except (InputError, UnreachableError):
                return []  # the vehicle is told to drive straight
            return [(float(x), float(y)) for x, y in path[1:-1]]

        return legs

    # ----------------------------------------------------------------- outputs
    def _send(self, v: _Vehicle, kind: str, body: dict[str, Any]) -> None:
        assert self._link is not None
        msg = self._headers[v.serial].message(kind, body)
        self.sent[kind] += 1
        self._link.publish(topic(self.interface, self.manufacturer, v.serial, kind), encode(msg))

    def _respond(self, task_id: str | None, error: str | None) -> None:
        from mrta.ros.protocol import response_text

        assert self._link is not None
        self.sent["task_responses"] += 1
        self._link.publish(RESPONSES_TOPIC, response_text(task_id, error).encode(), qos=1)

    def _result(self, interrupted: bool, wall_s: float) -> RunResult:
        d = self.dispatcher
        state = d.state()
        robots = []
        for r in state["robots"]:
            v = self.vehicles[r["id"]]
            robots.append(
                {
                    "id": r["id"],
                    "distance_m": v.distance_m,
                    "busy_s": v.busy_s,
                    "tasks_delivered": sum(
                        1 for s in self._stops if s["robot"] == r["id"] and s["type"] == "dropoff"
                    ),
                    "failures": r["failures"],
                }
            )
        return RunResult(
            instance=self.instance.name,
            policy=d.policy,
            objective=d.objective.name,
            executor="vda5050",
            settings=d.settings(),
            tasks=state["tasks"],
            robots=robots,
            stops=self._stops,
            end_time_s=self.now(),
            wall_s=wall_s,
            interrupted=interrupted,
            num_unreleased=len(self._pending_releases),
            dispatcher_metrics=state["metrics"],
            executor_report={
                "broker": self.broker.url,
                "interface": self.interface,
                "manufacturer": self.manufacturer,
                "messages_sent": dict(self.sent),
                "messages_received": dict(self.received),
                **{k: self.counts[k] for k in ("orders", "order_updates", "cancels", "resends")},
                "messages_refused": self.counts["refused"],
                "order_accept_s": _quantiles(self.accept_latencies),
            },
        )


def _quantiles(values: list[float]) -> dict[str, float | None]:
    """p50, p95 and max of ``values`` (``None`` when empty)."""
    if not values:
        return {"p50": None, "p95": None, "max": None}
    ordered = sorted(values)

    def at(q: float) -> float:
        return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]

    return {"p50": at(0.5), "p95": at(0.95), "max": ordered[-1]}


def _cancelled(state: dict[str, Any]) -> bool:
    """A cancelOrder is running on the vehicle already."""
    return any(
        a.get("actionType") == "cancelOrder" and a.get("actionStatus") not in _TERMINAL
        for a in state.get("actionStates", [])
    )


__all__ = ["REQUESTS_TOPIC", "RESPONSES_TOPIC", "STORE_FLEET", "STORE_KIND", "Master", "is_busy"]
