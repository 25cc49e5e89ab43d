"""``mrta vda5050 fake-agv``: a simulated vehicle that follows VDA 5050 2.1.0.

:class:`AgvModel` is the vehicle without MQTT: it takes ``order`` and
``instantActions`` messages, drives its released edges at its speed in
straight lines, runs the actions of each node it traverses (WAITING ->
RUNNING -> FINISHED, one after another: ``pick`` and ``drop`` are HARD) and
says what its ``state`` message is. It applies the standard's acceptance
rules (section 6.6.2, figure 8):

- a message that is not JSON, not 2.x, breaks the schema or the order
  rules (edges = nodes - 1, consecutive ``sequenceId`` s, base before
  horizon) is dropped with a ``validationError`` warning;
- a new ``orderId`` is taken only when the vehicle is idle (no node states,
  no action that is neither FINISHED nor FAILED) and its first node is
  where the vehicle stands; else an ``orderError`` warning;
- an update with a lower ``orderUpdateId`` is refused with
  ``orderUpdateError``; the same one again is ignored; a higher one must
  start at the decision point (while busy) or at the last traversed node
  (when done), and then replaces the horizon;
- ``cancelOrder`` stops the vehicle where it is, fails the order's waiting
  and running actions, and finishes; with no order to cancel it fails and
  reports ``noOrderToCancel``. ``stateRequest`` and ``factsheetRequest``
  are answered.

These warnings stay in ``errors`` until the vehicle accepts an order.

:func:`run_fake_agv` puts a model on MQTT: ``connection`` ONLINE (QoS 1,
retained) on every connect with CONNECTIONBROKEN as the last will, OFFLINE
before a graceful stop; ``state`` on every event and at least every
``state_period_s``; ``headerId`` +1 per topic.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import FrameType
from typing import TYPE_CHECKING, Any

from mrta.errors import InputError
from mrta.vda5050.messages import (
    DEFAULT_INTERFACE,
    VERSION,
    Headers,
    check_id,
    encode,
    parse_message,
    split_topic,
    topic,
)

if TYPE_CHECKING:
    from mrta.problem import Point

#: Seconds a pick or drop takes when the order gives no ``duration`` parameter.
DEFAULT_ACTION_S = 1.0
#: Default ``mapId`` of the vehicle's position.
DEFAULT_MAP_ID = "mrta"
#: How far (m) the first node of a new order may be when it gives no ``allowedDeviationXY``.
START_TOLERANCE_M = 0.1
#: Longest interval between two state messages (s): the issue asks for at least 1 Hz.
STATE_PERIOD_S = 1.0
#: Simulation step of the fake vehicle (s).
STEP_S = 0.05
_TERMINAL = ("FINISHED", "FAILED")
_ORDER_ERRORS = ("validationError", "orderError", "orderUpdateError", "noOrderToCancel")
_NODE_ACTIONS = ("pick", "drop")
_INSTANT_ACTIONS = ("cancelOrder", "stateRequest", "factsheetRequest")


@dataclass
class _Action:
    """An action the vehicle holds, with its state."""

    action_id: str
    action_type: str
    status: str
    node_seq: int | None  # None: an instant action
    duration_s: float
    load_id: str | None = None
    left_s: float = 0.0
    result: str | None = None

    def state(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "actionId": self.action_id,
            "actionType": self.action_type,
            "actionStatus": self.status,
        }
        if self.result:
            out["resultDescription"] = self.result
        return out


def _error(kind: str, text: str, refs: dict[str, Any], level: str = "WARNING") -> dict[str, Any]:
    return {
        "errorType": kind,
        "errorLevel": level,
        "errorDescription": text,
        "errorReferences": [{"referenceKey": k, "referenceValue": str(v)} for k, v in refs.items()],
    }


class AgvModel:
    """A point vehicle that drives VDA 5050 orders (see the module docstring).

    Parameters
    ----------
    manufacturer, serial
        Its identity (the ``manufacturer`` / ``serialNumber`` of every message).
    start
        Where it stands, in metres.
    speed_mps
        Driving speed.
    action_s
        Duration of a pick or drop without a ``duration`` parameter.
    map_id
        ``mapId`` of its position.

    Examples
    --------
    >>> agv = AgvModel("acme", "r0", (0.0, 0.0))
    >>> agv.state_body()["agvPosition"]["x"], agv.busy
    (0.0, False)
    """

    def __init__(
        self,
        manufacturer: str,
        serial: str,
        start: Point,
        *,
        speed_mps: float = 1.0,
        action_s: float = DEFAULT_ACTION_S,
        map_id: str = DEFAULT_MAP_ID,
    ) -> None:
        if not (math.isfinite(speed_mps) and speed_mps > 0):
            raise InputError(f"speed must be > 0 m/s, got {speed_mps}")
        if not (math.isfinite(action_s) and action_s >= 0):
            raise InputError(f"action time must be >= 0 s, got {action_s}")
        self.manufacturer = manufacturer
        self.serial = serial
        self.x, self.y = float(start[0]), float(start[1])
        self.theta = 0.0
        self.speed = float(speed_mps)
        self.action_s = float(action_s)
        self.map_id = map_id
        self.order_id = ""
        self.order_update_id = 0
        self.last_node_id = ""
        self.last_node_seq = 0
        self.base_end: tuple[str, int] | None = None  # decision point (nodeId, sequenceId)
        self.cancelled = False
        self.nodes: list[dict[str, Any]] = []  # node states still to traverse, in order
        self.edges: list[dict[str, Any]] = []
        self.actions: list[_Action] = []
        self.errors: list[dict[str, Any]] = []
        self.loads: list[dict[str, Any]] = []
        self.driving = False
        self.distance_m = 0.0  # driven in all
        self.since_node_m = 0.0
        self.factsheet_requested = False
        self.events = 0  # changes since the last state (the runner publishes on > 0)

    # ------------------------------------------------------------------ queries
    @property
    def busy(self) -> bool:
        """Executing an order or waiting for its update (rule 3 of figure 8)."""
        return bool(self.nodes) or any(
            a.status not in _TERMINAL for a in self.actions if a.node_seq is not None
        )

    def state_body(self) -> dict[str, Any]:
        """The ``state`` message without its header."""
        moving = self.driving
        heading = (math.cos(self.theta), math.sin(self.theta))
        return {
            "orderId": self.order_id,
            "orderUpdateId": self.order_update_id,
            "lastNodeId": self.last_node_id,
            "lastNodeSequenceId": self.last_node_seq,
            "nodeStates": [
                {
                    "nodeId": n["nodeId"],
                    "sequenceId": n["sequenceId"],
                    "released": n["released"],
                    "nodePosition": {
                        "x": n["nodePosition"]["x"],
                        "y": n["nodePosition"]["y"],
                        "mapId": n["nodePosition"]["mapId"],
                    },
                }
                for n in self.nodes
            ],
            "edgeStates": [
                {"edgeId": e["edgeId"], "sequenceId": e["sequenceId"], "released": e["released"]}
                for e in self.edges
            ],
            "driving": moving,
            "paused": False,
            "distanceSinceLastNode": round(self.since_node_m, 4),
            "agvPosition": {
                "x": round(self.x, 4),
                "y": round(self.y, 4),
                "theta": round(self.theta, 4),
                "mapId": self.map_id,
                "positionInitialized": True,
            },
            "velocity": {
                "vx": round(self.speed * heading[0], 4) if moving else 0.0,
                "vy": round(self.speed * heading[1], 4) if moving else 0.0,
                "omega": 0.0,
            },
            "loads": [dict(load) for load in self.loads],
            "actionStates": [a.state() for a in self.actions],
            "batteryState": {"batteryCharge": 100.0, "charging": False},
            "operatingMode": "AUTOMATIC",
            "errors": [dict(e) for e in self.errors],
            "information": [],
            "safetyState": {"eStop": "NONE", "fieldViolation": False},
        }

    def factsheet_body(self) -> dict[str, Any]:
        """The ``factsheet`` message without its header."""
        action = {"actionType": "", "actionScopes": ["NODE"], "blockingTypes": ["HARD"]}
        params = [
            {"key": "loadId", "valueDataType": "STRING", "isOptional": True},
            {"key": "duration", "valueDataType": "NUMBER", "isOptional": True},
        ]
        return {
            "typeSpecification": {
                "seriesName": "mrta fake AGV",
                "agvKinematic": "OMNI",
                "agvClass": "CARRIER",
                "maxLoadMass": 100.0,
                "localizationTypes": ["NATURAL"],
                "navigationTypes": ["AUTONOMOUS"],
            },
            "physicalParameters": {
                "speedMin": 0.0,
                "speedMax": self.speed,
                "accelerationMax": 1.0,
                "decelerationMax": 1.0,
                "heightMax": 0.5,
                "width": 0.5,
                "length": 0.5,
            },
            "protocolLimits": {
                "maxStringLens": {},
                "maxArrayLens": {},
                "timing": {"minOrderInterval": 0.0, "minStateInterval": STEP_S},
            },
            "protocolFeatures": {
                "optionalParameters": [],
                "agvActions": [
                    {**action, "actionType": "pick", "actionParameters": params},
                    {**action, "actionType": "drop", "actionParameters": params},
                    *(
                        {"actionType": name, "actionScopes": ["INSTANT"]}
                        for name in _INSTANT_ACTIONS
                    ),
                ],
            },
            "agvGeometry": {},
            "loadSpecification": {},
        }

    # ------------------------------------------------------------------- inputs
    def receive_order(self, payload: bytes | str) -> None:
        """An ``order`` message arrives (accepted, refused with a warning, or ignored)."""
        self.events += 1
        try:
            msg = parse_message(payload, "order", f"order for {self.serial}")
            self._check_order(msg)
        except InputError as exc:
            self._warn("validationError", str(exc), {"topic": "order"})
            return
        refs = {
            "headerId": msg["headerId"],
            "topic": "order",
            "orderId": msg["orderId"],
            "orderUpdateId": msg["orderUpdateId"],
        }
        first = msg["nodes"][0]
        if msg["orderId"] != self.order_id:
            if self.busy:
                self._warn("orderError", f"still executing order {self.order_id!r}", refs)
                return
            pos = first["nodePosition"]
            tol = max(float(pos.get("allowedDeviationXY", 0.0)), START_TOLERANCE_M)
            if math.hypot(pos["x"] - self.x, pos["y"] - self.y) > tol + 1e-9:
                self._warn(
                    "orderError",
                    f"first node {first['nodeId']!r} is not where the vehicle stands",
                    refs,
                )
                return
            self._accept_new(msg)
            return
        if msg["orderUpdateId"] < self.order_update_id:
            self._warn(
                "orderUpdateError",
                f"orderUpdateId {msg['orderUpdateId']} is older than {self.order_update_id}",
                refs,
            )
            return
        if msg["orderUpdateId"] == self.order_update_id:
            self.events -= 1  # the same update again: ignored (section 6.6.4.3)
            return
        if self.cancelled:
            self._warn("orderUpdateError", f"order {self.order_id!r} was cancelled", refs)
            return
        stitch = (first["nodeId"], first["sequenceId"])
        expected = self.base_end if self.busy else (self.last_node_id, self.last_node_seq)
        if stitch != expected:
            self._warn(
                "orderUpdateError",
                f"the update starts at {stitch} instead of {expected}",
                refs,
            )
            return
        self._accept_update(msg)

    def receive_instant_actions(self, payload: bytes | str) -> list[str]:
        """An ``instantActions`` message arrives; returns the topics to publish at once."""
        self.events += 1
        try:
            msg = parse_message(payload, "instantActions", f"instantActions for {self.serial}")
            self._check_header(msg)
        except InputError as exc:
            self._warn("validationError", str(exc), {"topic": "instantActions"})
            return []
        extra = []
        for spec in msg["actions"]:
            kind = spec["actionType"]
            action = _Action(spec["actionId"], kind, "RUNNING", None, 0.0)
            self.actions.append(action)
            if kind == "cancelOrder":
                self._cancel(action)
            elif kind == "stateRequest":
                action.status = "FINISHED"
            elif kind == "factsheetRequest":
                action.status = "FINISHED"
                extra.append("factsheet")
            else:
                action.status = "FAILED"
                action.result = f"instant action {kind!r} is not supported"
                self._warn(
                    "unsupportedAction",
                    action.result,
                    {"topic": "instantActions", "actionId": action.action_id},
                )
        return extra

    # --------------------------------------------------------------------- time
    def step(self, dt: float) -> None:
        """Let ``dt`` seconds pass: run the current action, or drive towards the next node."""
        for a in self.actions:
            if a.node_seq is None and a.action_type == "cancelOrder" and a.status == "RUNNING":
                a.status = "FINISHED"  # the vehicle stopped where it was
                self.events += 1
        running = next((a for a in self.actions if a.status == "RUNNING"), None)
        if running is not None:
            running.left_s -= dt
            if running.left_s <= 1e-9:
                self._finish(running)
                self._start_next_action()
            return
        target = self.nodes[0] if self.nodes else None
        edge = self.edges[0] if self.edges else None
        if target is None or not target["released"] or (edge is not None and not edge["released"]):
            self._set_driving(False)
            return
        pos = target["nodePosition"]
        dx, dy = pos["x"] - self.x, pos["y"] - self.y
        dist = math.hypot(dx, dy)
        reach = self.speed * dt
        if dist > reach:
            self._set_driving(True)
            self.theta = math.atan2(dy, dx)
            self.x += dx / dist * reach
            self.y += dy / dist * reach
            self.distance_m += reach
            self.since_node_m += reach
            return
        if dist > 0:
            self.theta = math.atan2(dy, dx)
        self.x, self.y = float(pos["x"]), float(pos["y"])
        self.distance_m += dist
        self._traverse(target)

    # ---------------------------------------------------------------- internals
    def _check_header(self, msg: dict[str, Any]) -> None:
        if msg["manufacturer"] != self.manufacturer or msg["serialNumber"] != self.serial:
            raise InputError(
                f"message for {msg['manufacturer']}/{msg['serialNumber']} "
                f"reached {self.manufacturer}/{self.serial}"
            )

    def _check_order(self, msg: dict[str, Any]) -> None:
        """The rules of section 6.6.1 that the schema cannot say."""
        self._check_header(msg)
        nodes, edges = msg["nodes"], msg["edges"]
        if not nodes:
            raise InputError("an order needs at least one node")
        if len(edges) != len(nodes) - 1:
            raise InputError(f"{len(nodes)} nodes need {len(nodes) - 1} edges, got {len(edges)}")
        seq0 = nodes[0]["sequenceId"]
        horizon = False
        for k, node in enumerate(nodes):
            if node["sequenceId"] != seq0 + 2 * k:
                raise InputError(
                    f"node {node['nodeId']!r}: sequenceId {node['sequenceId']} out of order"
                )
            if "nodePosition" not in node:
                raise InputError(f"node {node['nodeId']!r} has no nodePosition")
            if node["released"] and horizon:
                raise InputError(f"node {node['nodeId']!r} is released after the horizon began")
            horizon = horizon or not node["released"]
            for action in node["actions"]:
                if action["actionType"] not in _NODE_ACTIONS:
                    raise InputError(f"node action {action['actionType']!r} is not supported")
        for k, edge in enumerate(edges):
            a, b = nodes[k], nodes[k + 1]
            if edge["sequenceId"] != seq0 + 2 * k + 1:
                raise InputError(
                    f"edge {edge['edgeId']!r}: sequenceId {edge['sequenceId']} out of order"
                )
            if (edge["startNodeId"], edge["endNodeId"]) != (a["nodeId"], b["nodeId"]):
                raise InputError(f"edge {edge['edgeId']!r} does not join its neighbouring nodes")
            if edge["released"] and not (a["released"] and b["released"]):
                raise InputError(f"edge {edge['edgeId']!r} is released but a node of it is not")
            if edge["actions"]:
                raise InputError(f"edge {edge['edgeId']!r}: edge actions are not supported")

    def _warn(self, kind: str, text: str, refs: dict[str, Any]) -> None:
        self.errors.append(_error(kind, text, refs))

    def _accept_new(self, msg: dict[str, Any]) -> None:
        self.order_id, self.order_update_id = msg["orderId"], msg["orderUpdateId"]
        self.cancelled = False
        self.errors = [e for e in self.errors if e["errorType"] not in _ORDER_ERRORS]
        # a new order starts afresh: the old order's (terminal) action states go
        self.actions = [a for a in self.actions if a.status not in _TERMINAL]
        self.nodes = [dict(n) for n in msg["nodes"]]
        self.edges = [dict(e) for e in msg["edges"]]
        self._add_actions(self.nodes)
        self._set_base_end(msg["nodes"])
        first = self.nodes[0]
        self.x, self.y = float(first["nodePosition"]["x"]), float(first["nodePosition"]["y"])
        self._traverse(first)  # the vehicle stands on it

    def _accept_update(self, msg: dict[str, Any]) -> None:
        self.order_update_id = msg["orderUpdateId"]
        self.errors = [e for e in self.errors if e["errorType"] not in _ORDER_ERRORS]
        # the old horizon is replaced; its waiting actions go with it
        gone = {n["sequenceId"] for n in self.nodes if not n["released"]}
        self.nodes = [n for n in self.nodes if n["released"]]
        self.edges = [e for e in self.edges if e["released"]]
        self.actions = [a for a in self.actions if a.node_seq not in gone]
        new = [dict(n) for n in msg["nodes"][1:]]  # the stitching node is kept as first sent
        self.nodes.extend(new)
        self.edges.extend(dict(e) for e in msg["edges"])
        self._add_actions(new)
        self._set_base_end(msg["nodes"])

    def _set_base_end(self, nodes: list[dict[str, Any]]) -> None:
        released = [n for n in nodes if n["released"]]
        if released:
            self.base_end = (released[-1]["nodeId"], released[-1]["sequenceId"])

    def _add_actions(self, nodes: list[dict[str, Any]]) -> None:
        for node in nodes:
            for spec in node["actions"]:
                params = {p["key"]: p["value"] for p in spec.get("actionParameters", [])}
                duration = params.get("duration", self.action_s)
                if not isinstance(duration, (int, float)) or duration < 0:
                    duration = self.action_s
                load = params.get("loadId")
                self.actions.append(
                    _Action(
                        spec["actionId"],
                        spec["actionType"],
                        "WAITING",
                        node["sequenceId"],
                        float(duration),
                        str(load) if load is not None else None,
                    )
                )

    def _traverse(self, node: dict[str, Any]) -> None:
        """Node reached: drop its state and the edge leading to it; trigger its actions."""
        self.events += 1
        if self.nodes and self.nodes[0] is node:
            self.nodes.pop(0)
        if self.edges and self.edges[0]["endNodeId"] == node["nodeId"]:
            self.edges.pop(0)
        self.last_node_id, self.last_node_seq = node["nodeId"], node["sequenceId"]
        self.since_node_m = 0.0
        self._set_driving(False)
        self._start_next_action()

    def _start_next_action(self) -> None:
        """Start the first waiting action of the last traversed node (HARD: one at a time)."""
        for a in self.actions:
            if a.node_seq == self.last_node_seq and a.status == "WAITING":
                a.status = "RUNNING"
                a.left_s = a.duration_s
                self.events += 1
                return

    def _finish(self, action: _Action) -> None:
        action.status = "FINISHED"
        self.events += 1
        if action.action_type == "pick":
            self.loads.append({"loadId": action.load_id or action.action_id, "loadType": "item"})
        elif action.action_type == "drop" and self.loads:
            keep = [ld for ld in self.loads if ld.get("loadId") != action.load_id]
            self.loads = keep if len(keep) < len(self.loads) else self.loads[1:]

    def _cancel(self, action: _Action) -> None:
        if not self.busy or self.cancelled:
            action.status = "FAILED"
            action.result = "no order to cancel"
            self._warn(
                "noOrderToCancel",
                "cancelOrder without an order to cancel",
                {"actionId": action.action_id},
            )
            return
        for a in self.actions:
            if a.node_seq is not None and a.status not in _TERMINAL:
                a.status = "FAILED"
                a.result = "order cancelled"
        self.nodes, self.edges = [], []
        self.cancelled = True
        self._set_driving(False)
        # stays RUNNING until the next step: the vehicle then stands still

    def _set_driving(self, on: bool) -> None:
        if on != self.driving:
            self.driving = on
            self.events += 1


# ----------------------------------------------------------------------- on MQTT


def _stop_flag() -> Callable[[], bool]:
    """SIGINT and SIGTERM ask the loop to stop (gracefully: OFFLINE, then disconnect)."""
    flag = {"stop": False}

    def handler(signum: int, frame: FrameType | None) -> None:
        flag["stop"] = True

    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, handler)
        except ValueError:  # not in the main thread
            break
    return lambda: flag["stop"]


def run_fake_agv(
    broker_url: str,
    manufacturer: str,
    serial: str,
    start: Point,
    *,
    speed_mps: float = 1.0,
    action_s: float = DEFAULT_ACTION_S,
    interface: str = DEFAULT_INTERFACE,
    map_id: str = DEFAULT_MAP_ID,
    state_period_s: float = STATE_PERIOD_S,
    keepalive_s: int = 5,
    duration_s: float | None = None,
    should_stop: Callable[[], bool] | None = None,
    log: Callable[[str], None] | None = None,
) -> AgvModel:
    """Run a fake AGV on the broker until stopped (signal, ``should_stop`` or ``duration_s``).

    Returns the model as it ended.

    Raises
    ------
    InputError
        For a bad id or broker address.
    MrtaError
        If the broker cannot be reached.
    """
    from mrta.vda5050.mqtt import Link, Will, parse_broker

    check_id(manufacturer, "manufacturer")
    check_id(serial, "serial number")
    check_id(interface, "interface")
    broker = parse_broker(broker_url)
    say = log or (lambda text: print(f"fake-agv {serial}: {text}", file=sys.stderr, flush=True))
    agv = AgvModel(
        manufacturer, serial, start, speed_mps=speed_mps, action_s=action_s, map_id=map_id
    )
    headers = Headers(manufacturer, serial)

    def name(kind: str) -> str:
        return topic(interface, manufacturer, serial, kind)

    def connection(state: str) -> bytes:
        return encode(headers.message("connection", {"connectionState": state}))

    fresh = threading.Event()  # set on every (re)connect, in paho's thread

    link = Link(
        broker,
        f"mrta-agv-{manufacturer}-{serial}",
        subscriptions=[(name("order"), 0), (name("instantActions"), 0)],
        will=Will(name("connection"), connection("CONNECTIONBROKEN")),
        keepalive_s=keepalive_s,
        on_connect=fresh.set,
    )
    stop = should_stop or _stop_flag()
    link.connect()
    say(f"ONLINE on {broker.url} as {interface}/{manufacturer}/{serial} at ({agv.x:g}, {agv.y:g})")
    t_end = None if duration_s is None else time.monotonic() + duration_s
    last_state = time.monotonic()
    last_step = time.monotonic()
    try:
        while not stop() and (t_end is None or time.monotonic() < t_end):
            wait = max(0.0, last_step + STEP_S - time.monotonic())
            item = link.get(wait)
            extra: list[str] = []
            if item is not None:
                where = split_topic(item[0])
                kind = where[1] if where else ""
                if kind == "order":
                    agv.receive_order(item[1])
                elif kind == "instantActions":
                    extra = agv.receive_instant_actions(item[1])
            if fresh.is_set():  # connection ONLINE first, then the factsheet and a state
                fresh.clear()
                link.publish(name("connection"), connection("ONLINE"), qos=1, retain=True)
                link.publish(
                    name("factsheet"),
                    encode(headers.message("factsheet", agv.factsheet_body())),
                    retain=True,
                )
                agv.events += 1
            now = time.monotonic()
            if now - last_step >= STEP_S:
                agv.step(now - last_step)
                last_step = now
            if "factsheet" in extra:
                link.publish(
                    name("factsheet"),
                    encode(headers.message("factsheet", agv.factsheet_body())),
                    retain=True,
                )
            if agv.events or now - last_state >= state_period_s:
                agv.events = 0
                last_state = now
                link.publish(name("state"), encode(headers.message("state", agv.state_body())))
    finally:
        link.publish_wait(name("connection"), connection("OFFLINE"), qos=1, retain=True)
        link.close()
        say("OFFLINE")
    return agv


__all__ = ["DEFAULT_ACTION_S", "VERSION", "AgvModel", "run_fake_agv"]
