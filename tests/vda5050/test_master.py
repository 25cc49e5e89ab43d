"""The master control: dispatcher events from VDA 5050 messages, orders from the plan.

Fast tests join the master and fake AGV models without a broker
(:class:`Loopback`); the floors of the issue run against a real Mosquitto.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import threading
import time
from typing import Any

import pytest
from vda5050.harness import MANUFACTURER, Loopback, Spy, finished_stops, retained

from mrta.dispatch.scenario import DynamicInstance, FleetEvent
from mrta.errors import InputError
from mrta.problem import Problem, Robot, Task
from mrta.vda5050.fake_agv import AgvModel
from mrta.vda5050.master import REQUESTS_TOPIC, RESPONSES_TOPIC, Master, is_busy
from mrta.vda5050.messages import Headers, encode, topic


def _instance(robots: list[tuple[str, tuple[float, float]]], tasks: list[Task]) -> DynamicInstance:
    fleet = tuple(Robot(rid, start, speed=5.0) for rid, start in robots)
    return DynamicInstance(Problem(fleet, tuple(tasks), "vda-test"))


def _loopback(
    robots: list[tuple[str, tuple[float, float]]], tasks: list[Task], **options: Any
) -> Loopback:
    master = Master(
        _instance(robots, tasks),
        "mqtt://127.0.0.1:1",
        manufacturer=MANUFACTURER,
        policy=options.pop("policy", "insertion"),
        **options,
    )
    agvs = {
        rid: AgvModel(MANUFACTURER, rid, start, speed_mps=5.0, action_s=0.05)
        for rid, start in robots
    }
    return Loopback(master, agvs)


def _delivered(lb: Loopback) -> set[str]:
    return {t["id"] for t in lb.master.dispatcher.state()["tasks"] if t["status"] == "delivered"}


def test_is_busy() -> None:
    """Nodes to go or an open node action: busy; only instant actions left: not."""
    assert is_busy({"nodeStates": [{}], "actionStates": []})
    assert is_busy(
        {"nodeStates": [], "actionStates": [{"actionStatus": "RUNNING", "actionType": "pick"}]}
    )
    assert not is_busy(
        {
            "nodeStates": [],
            "actionStates": [{"actionStatus": "RUNNING", "actionType": "cancelOrder"}],
        }
    )


def test_ids_and_events_are_refused() -> None:
    """A serial outside the allowed characters, or fleet events, are one line each."""
    with pytest.raises(InputError, match=r"robot \(serial number\) .r 0."):
        Master(_instance([("r 0", (0, 0))], []), "mqtt://h:1", manufacturer="acme")
    with pytest.raises(InputError, match="task 't/1'"):
        Master(
            _instance([("r0", (0, 0))], [Task("t/1", (1, 1), (2, 2))]),
            "mqtt://h:1",
            manufacturer="acme",
        )
    inst = _instance([("r0", (0, 0))], [])
    inst = DynamicInstance(inst.problem, (FleetEvent(1.0, "r0", "fail"),))
    with pytest.raises(InputError, match="fleet 'events'"):
        Master(inst, "mqtt://h:1", manufacturer="acme")
    with pytest.raises(InputError, match="mqtt://HOST:PORT"):
        Master(_instance([("r0", (0, 0))], []), "http://h/x", manufacturer="acme")


def test_tasks_are_delivered_through_orders_and_updates() -> None:
    """Two tasks on one vehicle: an order, then updates; pick and drop FINISHED become events."""
    lb = _loopback([("r0", (0, 0))], [Task("t0", (1, 0), (2, 0)), Task("t1", (2, 1), (0, 1))])
    lb.run_until(lambda: _delivered(lb) == {"t0", "t1"})
    orders = lb.orders("r0")
    assert orders[0]["orderUpdateId"] == 0
    assert {o["orderId"] for o in orders} == {orders[0]["orderId"]}
    assert [o["orderUpdateId"] for o in orders] == list(range(len(orders)))
    stops = [(s["task"], s["type"]) for s in lb.master._stops]
    assert stops == [("t0", "pickup"), ("t0", "dropoff"), ("t1", "pickup"), ("t1", "dropoff")]


def test_a_task_moved_away_is_cancelled_first() -> None:
    """A FATAL error fails the vehicle: cancelOrder to it, its task goes to the other one."""
    lb = _loopback([("r0", (0, 0)), ("r1", (9, 0))], [Task("t0", (1, 0), (2, 0))])
    lb.step()
    assert lb.orders("r0") and not lb.orders("r1")
    lb.agvs["r0"].errors.append(
        {"errorType": "motorFault", "errorLevel": "FATAL", "errorReferences": []}
    )
    lb.agvs["r0"].events += 1
    lb.step()
    assert lb.master.dispatcher.status("r0") == "failed"
    cancels = [d for n, d in lb.sent if n.endswith("/r0/instantActions")]
    assert cancels and cancels[0]["actions"][0]["actionType"] == "cancelOrder"
    lb.run_until(lambda: _delivered(lb) == {"t0"})
    assert [s["robot"] for s in lb.master._stops if s["type"] == "dropoff"] == ["r1"]
    lb.agvs["r0"].errors.clear()  # the error is gone: the vehicle works again
    lb.agvs["r0"].events += 1
    lb.step()
    assert lb.master.dispatcher.status("r0") != "failed"


def test_connection_broken_fails_and_online_with_a_state_recovers() -> None:
    """CONNECTIONBROKEN -> failure; ONLINE then a fresh state -> recovery and new work."""
    lb = _loopback([("r0", (0, 0)), ("r1", (9, 0))], [Task("t0", (1, 0), (2, 0))])
    lb.step()
    lb.offline.add("r0")
    lb.connection("r0", "CONNECTIONBROKEN")
    assert lb.master.dispatcher.status("r0") == "failed"
    lb.run_until(lambda: _delivered(lb) == {"t0"})
    lb.agvs["r0"] = AgvModel(MANUFACTURER, "r0", (0, 0), speed_mps=5.0, action_s=0.05)
    lb.offline.discard("r0")
    lb.connection("r0", "ONLINE")
    assert lb.master.dispatcher.status("r0") == "failed"  # not before a state
    lb.state("r0")
    assert lb.master.dispatcher.status("r0") == "idle"
    lb.master._requests.append(Task("t1", (0.5, 0.5), (1, 1)))
    lb.run_until(lambda: "t1" in _delivered(lb))
    assert [s["robot"] for s in lb.master._stops if s["task"] == "t1"] == ["r0", "r0"]


def test_an_order_never_echoed_is_resent_then_the_vehicle_is_failed() -> None:
    """Bounded retries: max_sends sends, then the vehicle is taken as failed."""
    lb = _loopback([("r0", (0, 0))], [Task("t0", (1, 0), (2, 0))], resend_s=0.02, max_sends=3)
    lb.offline.add("r0")  # the vehicle does not hear the master
    lb.master._pending_releases.clear()
    lb.master._requests.append(Task("t9", (1, 0), (2, 0)))
    for _ in range(20):
        time.sleep(0.025)
        lb.master._turn()
    assert len(lb.orders("r0")) == 3
    assert lb.master.dispatcher.status("r0") == "failed"
    assert any("not taken after 3 sends" in line for line in lb.logs)


def test_unreadable_state_is_one_log_line_and_serving_goes_on() -> None:
    """Malformed JSON and a wrong version on state: one line each; the tasks still get done."""
    lb = _loopback([("r0", (0, 0))], [Task("t0", (1, 0), (2, 0))])
    name = topic("uagv", MANUFACTURER, "r0", "state")
    before = len(lb.logs)
    lb.master._handle(name, b'{"headerId": 1, oops', False)
    old = Headers(MANUFACTURER, "r0").message("state", lb.agvs["r0"].state_body())
    old["version"] = "1.1.0"
    lb.master._handle(name, encode(old), False)
    new = lb.logs[before:]
    assert len(new) == 2
    assert "not valid JSON" in new[0] and "version '1.1.0' is not VDA 5050 2.x" in new[1]
    lb.run_until(lambda: _delivered(lb) == {"t0"})


def test_task_requests_are_answered() -> None:
    """A good request is released; a bad or repeated one is answered with the library's words."""
    lb = _loopback([("r0", (0, 0))], [Task("t0", (1, 0), (2, 0))])
    answers: list[dict[str, Any]] = []
    for text in (
        '{"task_id": "t1", "pickup": [1, 1], "dropoff": [2, 2]}',
        '{"task_id": "t2", "pickup": [NaN, 1], "dropoff": [2, 2]}',
        '{"task_id": "t0", "pickup": [1, 1], "dropoff": [2, 2]}',
        '{"task_id": "t 3", "pickup": [1, 1], "dropoff": [2, 2]}',
    ):
        lb.master._handle(REQUESTS_TOPIC, text.encode(), False)
    lb.step()
    answers = [d for n, d in lb.sent if n == RESPONSES_TOPIC]
    by_id = {a["task_id"]: a for a in answers}
    assert by_id["t1"] == {"task_id": "t1", "accepted": True, "error": None}
    assert "is not a finite point" in by_id["t2"]["error"]
    assert "requested already" in by_id["t0"]["error"]
    assert "A-Z a-z 0-9" in by_id["t 3"]["error"]
    lb.run_until(lambda: _delivered(lb) == {"t0", "t1"})


# ----------------------------------------------------------------- on Mosquitto (floors)


def _run_master(
    master: Master, **kw: Any
) -> tuple[threading.Thread, dict[str, Any], threading.Event]:
    out: dict[str, Any] = {}
    stop = threading.Event()

    def go() -> None:
        out["run"] = master.run(should_stop=stop.is_set, **kw)

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t, out, stop


def _fake_agv_thread(
    url: str, serial: str, start: tuple[float, float], stop: threading.Event, speed: float = 4.0
) -> threading.Thread:
    from mrta.vda5050.fake_agv import run_fake_agv

    t = threading.Thread(
        target=run_fake_agv,
        args=(url, MANUFACTURER, serial, start),
        kwargs={
            "speed_mps": speed,
            "action_s": 0.2,
            "should_stop": stop.is_set,
            "log": lambda s: None,
        },
        daemon=True,
    )
    t.start()
    return t


@pytest.mark.slow
def test_two_agvs_four_tasks_on_mosquitto(broker: Any, spy: Spy) -> None:
    """Floors 1, 2 and 5: all delivered, pick then drop on one vehicle, updates, 0 violations."""
    stop_agvs = threading.Event()
    agvs = [
        _fake_agv_thread(broker.url, "r0", (0, 0), stop_agvs),
        _fake_agv_thread(broker.url, "r1", (10, 0), stop_agvs),
    ]
    tasks = [
        Task("t0", (0, 6), (0, 8)),
        Task("t1", (10, 6), (10, 8)),
        Task("t2", (1, 8), (1, 2), release=0.8),  # released while both are busy
        Task("t3", (9, 8), (9, 2), release=0.8),
    ]
    logs: list[str] = []
    master = Master(
        _instance([("r0", (0, 0)), ("r1", (10, 0))], tasks),
        broker.url,
        manufacturer=MANUFACTURER,
        policy="insertion",
        log=logs.append,
    )
    spy.wait_for(lambda: len({s.serial for s in spy.messages("state")}) == 2, 20)
    thread, out, _ = _run_master(master, until_done=True, duration_s=60)
    spy.wait_for(lambda: master.started, 20)
    # floor 5: garbage on a state topic is logged in one line and dropped
    from mrta.vda5050.mqtt import Link, parse_broker

    rogue = Link(parse_broker(broker.url), "rogue")
    rogue.connect()
    rogue.publish_wait(topic("uagv", MANUFACTURER, "r0", "state"), b"{not json", qos=0)
    bad = Headers(MANUFACTURER, "r0").message("connection", {"connectionState": "ONLINE"})
    bad["version"] = "1.0.0"
    rogue.publish_wait(topic("uagv", MANUFACTURER, "r1", "state"), encode(bad), qos=0)
    rogue.close()
    thread.join(90)
    assert not thread.is_alive()
    stop_agvs.set()
    for t in agvs:
        t.join(10)
    run = out["run"]
    assert run.metrics()["num_delivered"] == 4
    # each task's pick then drop FINISHED on one vehicle
    done = finished_stops(spy)
    for tid in ("t0", "t1", "t2", "t3"):
        mine = [(s, k) for s, t, k in done if t == tid]
        assert len(mine) == 2 and mine[0][1] == "pick" and mine[1][1] == "drop", (tid, mine)
        assert mine[0][0] == mine[1][0]
    # 0 schema violations among all messages (the two injected ones aside)
    injected = [s for s in spy.messages() if s.data is None or s.data.get("version") != "2.1.0"]
    assert len(injected) == 2
    violations = [(s.topic, s.errors) for s in spy.messages() if s not in injected and s.errors]
    assert violations == []
    print(f"{len(spy.messages()) - len(injected)} messages checked against the schemas")
    assert sum(1 for line in logs if "ignored: state of r0 is not valid JSON" in line) == 1
    assert sum(1 for line in logs if "ignored: state of r1: version '1.0.0'" in line) == 1
    # floor 2: an order update of a busy vehicle: same orderId, orderUpdateId + 1, ids continue
    updates = 0
    for serial in ("r0", "r1"):
        orders = [s.data for s in spy.messages("order", serial)]
        for prev, cur in itertools.pairwise(orders):
            if cur["orderId"] != prev["orderId"]:
                continue
            updates += 1
            assert cur["orderUpdateId"] == prev["orderUpdateId"] + 1
            last_base = [n for n in prev["nodes"] if n["released"]][-1]
            assert cur["nodes"][0] == last_base
            seq0 = cur["nodes"][0]["sequenceId"]
            assert [n["sequenceId"] for n in cur["nodes"]] == [
                seq0 + 2 * k for k in range(len(cur["nodes"]))
            ]
    assert updates >= 2
    for tid in ("t2", "t3"):  # both arrived while the vehicles were busy: by an update
        first = next(
            s.data
            for s in spy.messages("order")
            if any(n["nodeId"] == f"{tid}.pick" for n in s.data["nodes"])
        )
        assert first["orderUpdateId"] >= 1, (tid, first["orderId"])
    # QoS 0 except connection (1); only connection and factsheet are retained
    assert {s.qos for s in spy.messages("connection")} == {1}
    assert {s.qos for s in spy.messages("order")} == {0}
    assert {s.qos for s in spy.messages("state")} == {0}
    kinds = {name.rsplit("/", 1)[1] for name in retained(broker.url)}
    assert kinds <= {"connection", "factsheet"} and "connection" in kinds


@pytest.mark.slow
def test_kill_9_while_driving_to_a_pickup_and_restart(broker: Any, spy: Spy) -> None:
    """Floors 3, 4: CONNECTIONBROKEN retained, its task done by the other; ONLINE again, work."""
    from mrta.vda5050.demo import fake_agv_command, spawn_fake_agv, stop_process

    def agv(serial: str, start: tuple[float, float]) -> Any:
        cmd = fake_agv_command(broker.url, MANUFACTURER, serial, start, speed_mps=2.0, action_s=0.2)
        return spawn_fake_agv(cmd)

    procs = {"r0": agv("r0", (0.0, 0.0)), "r1": agv("r1", (6.0, 0.0))}
    logs: list[str] = []
    master = Master(
        _instance([("r0", (0, 0)), ("r1", (6, 0))], [Task("t0", (0, 5), (1, 6))]),
        broker.url,
        manufacturer=MANUFACTURER,
        log=logs.append,
        wait_s=60,
    )
    thread, out, stop = _run_master(master, duration_s=120)
    try:
        # r0 drives to the pickup of t0: kill -9 it then
        spy.wait_for(
            lambda: any(
                s.data["driving"] and s.data["nodeStates"] and not s.data["loads"]
                for s in spy.messages("state", "r0")
            ),
            60,
        )
        os.kill(procs["r0"].pid, signal.SIGKILL)
        procs["r0"].wait()
        spy.wait_for(
            lambda: any(
                s.data["connectionState"] == "CONNECTIONBROKEN"
                for s in spy.messages("connection", "r0")
            ),
            20,
        )
        conn = retained(broker.url)[topic("uagv", MANUFACTURER, "r0", "connection")]
        assert conn["connectionState"] == "CONNECTIONBROKEN"
        spy.wait_for(lambda: ("r1", "t0", "drop") in finished_stops(spy), 30)
        assert ("r0", "t0", "pick") not in finished_stops(spy)
        # restart it: ONLINE, and it gets work again (a request near it)
        procs["r0"] = agv("r0", (0.0, 0.0))
        spy.wait_for(
            lambda: (
                [s.data["connectionState"] for s in spy.messages("connection", "r0")][-1]
                == "ONLINE"
            ),
            30,
        )
        spy.wait_for(lambda: master.dispatcher.status("r0") != "failed", 20)
        from mrta.vda5050.mqtt import Link, parse_broker

        client = Link(parse_broker(broker.url), "requester")
        client.connect()
        client.publish_wait(
            REQUESTS_TOPIC,
            json.dumps({"task_id": "t1", "pickup": [0.5, 1], "dropoff": [1, 2]}).encode(),
        )
        client.close()
        spy.wait_for(lambda: ("r0", "t1", "drop") in finished_stops(spy), 30)
        assert (
            retained(broker.url)[topic("uagv", MANUFACTURER, "r0", "connection")]["connectionState"]
            == "ONLINE"
        )
    finally:
        print("\n".join(logs))
        stop.set()
        thread.join(30)
        for p in procs.values():
            stop_process(p)
    run = out["run"]
    assert {t["id"]: t["status"] for t in run.tasks} == {"t0": "delivered", "t1": "delivered"}
    assert [f[0] is not None for f in run.robots[0]["failures"]] == [True]
    assert all(s.errors == [] for s in spy.messages())


def test_a_defect_on_one_message_is_logged_and_serving_goes_on(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """An exception while handling a message is one log line, not the end of the master."""
    lb = _loopback([("r0", (0, 0))], [Task("t0", (1, 0), (2, 0))])

    def broken(v: Any, msg: Any) -> None:
        raise KeyError("boom")

    monkeypatch.setattr(lb.master, "_on_state", broken)
    msg = Headers(MANUFACTURER, "r0").message("state", lb.agvs["r0"].state_body())
    lb.master._handle_safely(topic("uagv", MANUFACTURER, "r0", "state"), encode(msg), False)
    assert lb.logs[-1] == "internal error on a message of uagv/v2/acme/r0/state: KeyError: 'boom'"
    monkeypatch.undo()
    lb.run_until(lambda: _delivered(lb) == {"t0"})


def test_on_a_map_orders_lead_around_obstacles() -> None:
    """--map: via nodes from the shortest path, every node in free space, the task delivered."""
    from mrta.loaders import load_free_space

    space = load_free_space("default", None, None)
    task = Task("t0", (6.37, 4.047), (0.41, 0.248))  # from (0, 0) the path bends round walls
    lb = _loopback([("r0", (0.0, 0.0))], [task], space=space)
    lb.step()
    nodes = lb.orders("r0")[0]["nodes"]
    vias = [n for n in nodes if ".n" in n["nodeId"]]
    assert vias and all(n["actions"] == [] for n in vias)
    assert all(space.is_free(n["nodePosition"]["x"], n["nodePosition"]["y"]) for n in nodes)
    assert [n["nodeId"] for n in nodes if n["actions"]] == ["t0.pick", "t0.drop"]
    lb.run_until(lambda: _delivered(lb) == {"t0"})


def test_a_task_moved_by_a_replan_is_cancelled_before_the_other_vehicle_gets_it() -> None:
    """Replan moves t0 from r0 (on its way) to r1 (now beside it): cancelOrder to r0 first."""
    lb = _loopback(
        [("r0", (0.0, 0.0)), ("r1", (20.0, 0.0))],
        [Task("t0", (9.0, 0.0), (9.0, 1.0))],
        policy="replan",
        replan_iterations=50,
    )
    lb.step()
    assert lb.orders("r0") and not lb.orders("r1")
    lb.agvs["r1"].x = 9.5  # r1 stands beside the pickup now
    lb.state("r1")
    lb.master._requests.append(Task("t1", (0.5, 0.0), (0.5, 1.0)))
    lb.step()
    names = [n.rsplit("/", 2)[1:] for n, _ in lb.sent]
    cancel = names.index(["r0", "instantActions"])
    to_r1 = [k for k, (n, d) in enumerate(lb.sent) if n.endswith("/r1/order")]
    assert to_r1 and cancel < to_r1[0]
    lb.run_until(lambda: _delivered(lb) == {"t0", "t1"})
    assert {(s["task"], s["robot"]) for s in lb.master._stops} == {("t0", "r1"), ("t1", "r0")}
