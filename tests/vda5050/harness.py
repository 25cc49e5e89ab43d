"""Helpers of the VDA 5050 tests: a spy on ``uagv/#``, retained messages, a loopback harness."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mrta.vda5050.fake_agv import AgvModel
from mrta.vda5050.master import Master
from mrta.vda5050.messages import Headers, encode, schema_errors, split_topic, topic
from mrta.vda5050.mqtt import Link, parse_broker

MANUFACTURER = "acme"


@dataclass
class Seen:
    """One message the spy received."""

    topic: str
    serial: str
    kind: str
    data: Any
    qos: int
    retained: bool
    errors: list[str] = field(default_factory=list)


class Spy:
    """A subscriber of ours on ``uagv/#`` that checks every message against the schemas."""

    def __init__(self, url: str) -> None:
        import paho.mqtt.client as mqtt
        from paho.mqtt.enums import CallbackAPIVersion

        self.seen: list[Seen] = []
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"spy-{time.time()}")
        self._client.on_message = self._on_message
        self._client.on_connect = lambda c, u, f, r, p: (
            c.subscribe("uagv/#", 1),
            self._ready.set(),
        )
        b = parse_broker(url)
        self._client.connect(b.host, b.port)
        self._client.loop_start()
        assert self._ready.wait(10)
        time.sleep(0.1)  # the SUBACK

    def _on_message(self, client: Any, userdata: Any, msg: Any) -> None:
        where = split_topic(msg.topic)
        assert where is not None, msg.topic
        try:
            data = json.loads(msg.payload)
            errors = schema_errors(where[1], data)
        except ValueError as exc:
            data, errors = None, [f"not JSON: {exc}"]
        with self._lock:
            self.seen.append(Seen(msg.topic, where[0], where[1], data, msg.qos, msg.retain, errors))

    def messages(self, kind: str | None = None, serial: str | None = None) -> list[Seen]:
        """What was seen so far, of one kind and vehicle if given."""
        with self._lock:
            return [
                s
                for s in self.seen
                if (kind is None or s.kind == kind) and (serial is None or s.serial == serial)
            ]

    def wait_for(self, test: Callable[[], Any], timeout_s: float = 30.0) -> Any:
        """Poll ``test`` until it returns something true; fail after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            out = test()
            if out:
                return out
            time.sleep(0.05)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {test}")

    def close(self) -> None:
        """Disconnect."""
        self._client.disconnect()
        self._client.loop_stop()


def retained(url: str, wait_s: float = 0.5) -> dict[str, Any]:
    """Every retained message under ``uagv/#`` now: topic -> JSON."""
    link = Link(parse_broker(url), f"retained-{time.time()}", subscriptions=[("uagv/#", 1)])
    link.connect()
    out = {}
    end = time.monotonic() + wait_s
    while time.monotonic() < end:
        item = link.get(0.05)
        if item is not None and item[2]:
            out[item[0]] = json.loads(item[1])
    link.close()
    return out


def finished_stops(spy: Spy) -> list[tuple[str, str, str]]:
    """``(serial, task, 'pick'|'drop')`` of every FINISHED pick or drop, in the order seen.

    The task of an action id is read from the orders the spy saw (``loadId``).
    """
    task_of: dict[str, tuple[str, str]] = {}
    for s in spy.messages("order"):
        for node in s.data["nodes"]:
            for a in node["actions"]:
                load = {p["key"]: p["value"] for p in a.get("actionParameters", [])}["loadId"]
                task_of[a["actionId"]] = (load, a["actionType"])
    out, done = [], set()
    for s in spy.messages("state"):
        if s.errors:
            continue  # not a state (a test sent it on purpose)
        for a in s.data["actionStates"]:
            key = (s.serial, a["actionId"])
            if a["actionStatus"] == "FINISHED" and a["actionId"] in task_of and key not in done:
                done.add(key)
                out.append((s.serial, *task_of[a["actionId"]]))
    return out


class Loopback:
    """A master and fake AGV models joined without a broker (for fast tests of the mapping).

    What the master publishes reaches the models at once; each :meth:`step`
    moves the models and hands their state messages to the master.
    """

    def __init__(self, master: Master, agvs: dict[str, AgvModel]) -> None:
        self.master = master
        self.agvs = agvs
        self.headers = {s: Headers(MANUFACTURER, s) for s in agvs}
        self.sent: list[tuple[str, dict[str, Any]]] = []
        self.logs: list[str] = []
        self.offline: set[str] = set()
        master.log = self.logs.append
        master._link = self  # type: ignore[assignment]
        for serial in agvs:
            self.connection(serial, "ONLINE")
            self.state(serial)
        master._start()

    # the Link interface the master uses
    def publish(self, name: str, payload: bytes, *, qos: int = 0, retain: bool = False) -> None:
        """Deliver a message of the master to its vehicle."""
        data = json.loads(payload)
        self.sent.append((name, data))
        where = split_topic(name)
        if where is None or where[0] in self.offline:
            return
        agv = self.agvs[where[0]]
        if where[1] == "order":
            agv.receive_order(payload)
        elif where[1] == "instantActions":
            agv.receive_instant_actions(payload)

    def close(self) -> None:
        """Nothing to close."""

    def connection(self, serial: str, state: str) -> None:
        """Vehicle ``serial`` reports ``state`` on its connection topic."""
        msg = self.headers[serial].message("connection", {"connectionState": state})
        name = topic("uagv", MANUFACTURER, serial, "connection")
        self.master._handle(name, encode(msg), False)

    def state(self, serial: str) -> None:
        """Vehicle ``serial`` sends its state."""
        body = self.agvs[serial].state_body()
        msg = self.headers[serial].message("state", body)
        self.master._handle(topic("uagv", MANUFACTURER, serial, "state"), encode(msg), False)

    def step(self, dt: float = 0.05) -> None:
        """Move every online model by ``dt``; a model with news sends its state."""
        for serial, agv in self.agvs.items():
            if serial in self.offline:
                continue
            agv.step(dt)
            if agv.events:
                agv.events = 0
                self.state(serial)
        self.master._turn()

    def run_until(self, test: Callable[[], bool], max_steps: int = 4000) -> int:
        """Step until ``test()``; the number of steps taken."""
        for k in range(max_steps):
            if test():
                return k
            self.step()
        raise AssertionError(f"not reached in {max_steps} steps: {self.logs[-5:]}")

    def orders(self, serial: str) -> list[dict[str, Any]]:
        """Order messages the master sent to ``serial``."""
        return [d for n, d in self.sent if n.endswith(f"/{serial}/order")]
