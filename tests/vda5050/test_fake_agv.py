"""The fake AGV: acceptance rules, driving, actions, cancelOrder, and on a real broker."""

from __future__ import annotations

import itertools
import threading
import time
from typing import Any

import pytest

from mrta.errors import InputError
from mrta.problem import Task
from mrta.vda5050.fake_agv import AgvModel, run_fake_agv
from mrta.vda5050.messages import Headers, encode, schema_errors
from mrta.vda5050.orders import VehicleOrder, route_stops, split_base

TASKS = {"t0": Task("t0", (1, 0), (2, 0)), "t1": Task("t1", (2, 1), (0, 1))}
H = Headers("acme", "r0")


def _order(
    *tids: str, at: tuple[float, float] = (0.0, 0.0), oid: str = "o1"
) -> tuple[VehicleOrder, bytes]:
    order = VehicleOrder(oid, "mrta")
    body = order.start(at, *split_base(route_stops(tids, None, TASKS.__getitem__)))
    return order, encode(H.message("order", body))


def _errors(agv: AgvModel) -> list[str]:
    return [e["errorType"] for e in agv.state_body()["errors"]]


def _statuses(agv: AgvModel) -> dict[str, str]:
    return {a["actionId"]: a["actionStatus"] for a in agv.state_body()["actionStates"]}


def _run(agv: AgvModel, seconds: float) -> list[dict[str, str]]:
    seen = []
    for _ in range(int(seconds / 0.05)):
        agv.step(0.05)
        seen.append(_statuses(agv))
    return seen


def test_state_and_factsheet_validate() -> None:
    """Its state and factsheet messages follow the schemas."""
    agv = AgvModel("acme", "r0", (1.5, 2.0))
    assert schema_errors("state", H.message("state", agv.state_body())) == []
    assert schema_errors("factsheet", H.message("factsheet", agv.factsheet_body())) == []


def test_bad_options_are_refused() -> None:
    """A speed of 0 or a negative action time is one line."""
    with pytest.raises(InputError, match="speed"):
        AgvModel("acme", "r0", (0, 0), speed_mps=0)
    with pytest.raises(InputError, match="action time"):
        AgvModel("acme", "r0", (0, 0), action_s=-1)


def test_an_order_is_driven_with_actions_waiting_running_finished() -> None:
    """It drives to the pickup, runs pick, drives to the drop-off, runs drop; state on events."""
    agv = AgvModel("acme", "r0", (0, 0), speed_mps=2.0, action_s=0.2)
    _, msg = _order("t0")
    agv.receive_order(msg)
    st = agv.state_body()
    assert st["orderId"] == "o1" and st["lastNodeId"] == "o1.start"
    assert set(_statuses(agv).values()) == {"WAITING"}
    seen = _run(agv, 3.0)
    pick = "o1.t0.pick"
    trace = [s[pick] for s in seen]
    assert trace.index("RUNNING") < trace.index("FINISHED")
    assert _statuses(agv) == {pick: "FINISHED", "o1.t0.drop": "FINISHED"}
    assert agv.state_body()["lastNodeId"] == "t0.drop" and not agv.busy
    assert (agv.x, agv.y) == (2.0, 0.0)
    assert agv.state_body()["loads"] == []


def test_a_new_order_while_busy_is_refused_with_order_error() -> None:
    """A new orderId only when idle."""
    agv = AgvModel("acme", "r0", (0, 0))
    agv.receive_order(_order("t0")[1])
    agv.receive_order(_order("t1", oid="o2")[1])
    assert agv.order_id == "o1" and _errors(agv) == ["orderError"]


def test_a_new_order_must_start_where_the_vehicle_stands() -> None:
    """The first node must be trivially reachable."""
    agv = AgvModel("acme", "r0", (0, 0))
    agv.receive_order(_order("t0", at=(5.0, 5.0))[1])
    assert agv.order_id == "" and _errors(agv) == ["orderError"]


def test_malformed_order_is_a_validation_error_until_an_order_is_accepted() -> None:
    """Not JSON, or edges that do not join the nodes: validationError, cleared on acceptance."""
    agv = AgvModel("acme", "r0", (0, 0))
    agv.receive_order(b"{oops")
    order = VehicleOrder("o1", "mrta")
    body = order.start((0.0, 0.0), *split_base(route_stops(["t0"], None, TASKS.__getitem__)))
    body["edges"] = body["edges"][:-1]
    agv.receive_order(encode(H.message("order", body)))
    assert _errors(agv) == ["validationError", "validationError"]
    assert agv.order_id == ""
    agv.receive_order(_order("t0")[1])
    assert _errors(agv) == [] and agv.order_id == "o1"


def test_updates_stale_duplicate_and_stitched() -> None:
    """Lower orderUpdateId: orderUpdateError; the same again: ignored; the next one stitched."""
    agv = AgvModel("acme", "r0", (0, 0), speed_mps=5.0, action_s=0.0)
    order, msg = _order("t0")
    agv.receive_order(msg)
    upd = encode(H.message("order", order.update([], route_stops(["t1"], None, TASKS.__getitem__))))
    agv.receive_order(upd)
    assert agv.order_update_id == 1
    assert [n["released"] for n in agv.state_body()["nodeStates"]] == [True, True, False, False]
    agv.receive_order(upd)  # the same again
    assert _errors(agv) == []
    agv.receive_order(msg)  # orderUpdateId 0 < 1
    assert _errors(agv) == ["orderUpdateError"] and agv.order_update_id == 1
    _run(agv, 2.0)  # stops at the decision point: the horizon is not released
    assert agv.state_body()["lastNodeId"] == "t0.drop" and agv.busy and not agv.driving
    rel = encode(
        H.message("order", order.update(*split_base(route_stops(["t1"], None, TASKS.__getitem__))))
    )
    agv.receive_order(rel)
    assert _errors(agv) == []
    _run(agv, 2.0)
    assert agv.state_body()["lastNodeId"] == "t1.drop" and not agv.busy


def test_an_update_that_does_not_start_at_the_decision_point_is_refused() -> None:
    """Stitching elsewhere is an orderUpdateError."""
    agv = AgvModel("acme", "r0", (0, 0))
    order, msg = _order("t0")
    agv.receive_order(msg)
    body = order.update([], route_stops(["t1"], None, TASKS.__getitem__))
    body["nodes"][0] = dict(body["nodes"][0], sequenceId=0, nodeId="o1.start")
    for e in body["edges"][:1]:
        e["startNodeId"] = "o1.start"
    for k, n in enumerate(body["nodes"]):
        n["sequenceId"] = 2 * k
    for k, e in enumerate(body["edges"]):
        e["sequenceId"] = 2 * k + 1
    agv.receive_order(encode(H.message("order", body)))
    assert _errors(agv) == ["orderUpdateError"]


def _instant(kind: str, aid: str = "c1") -> bytes:
    return encode(
        H.message(
            "instantActions",
            {"actions": [{"actionId": aid, "actionType": kind, "blockingType": "HARD"}]},
        )
    )


def test_cancel_order_stops_and_fails_the_open_actions() -> None:
    """cancelOrder: RUNNING, then FINISHED once stopped; waiting actions FAILED; ids kept."""
    agv = AgvModel("acme", "r0", (0, 0), speed_mps=0.5)
    agv.receive_order(_order("t0")[1])
    _run(agv, 0.5)
    assert agv.driving
    agv.receive_instant_actions(_instant("cancelOrder"))
    assert _statuses(agv)["c1"] == "RUNNING"
    agv.step(0.05)
    st = _statuses(agv)
    assert st == {"o1.t0.pick": "FAILED", "o1.t0.drop": "FAILED", "c1": "FINISHED"}
    assert not agv.busy and not agv.driving and agv.order_id == "o1"
    x = agv.x
    _run(agv, 0.5)
    assert agv.x == x
    agv.receive_order(_order("t1", at=(agv.x, agv.y), oid="o2")[1])
    assert agv.order_id == "o2"


def test_cancel_without_an_order_fails_with_no_order_to_cancel() -> None:
    """FAILED and a noOrderToCancel warning naming the action."""
    agv = AgvModel("acme", "r0", (0, 0))
    agv.receive_instant_actions(_instant("cancelOrder", "c9"))
    assert _statuses(agv) == {"c9": "FAILED"}
    err = agv.state_body()["errors"][0]
    assert err["errorType"] == "noOrderToCancel" and err["errorLevel"] == "WARNING"
    assert err["errorReferences"] == [{"referenceKey": "actionId", "referenceValue": "c9"}]


def test_state_and_factsheet_requests_and_unknown_actions() -> None:
    """stateRequest and factsheetRequest finish; an unknown instant action fails."""
    agv = AgvModel("acme", "r0", (0, 0))
    assert agv.receive_instant_actions(_instant("factsheetRequest", "f")) == ["factsheet"]
    agv.receive_instant_actions(_instant("stateRequest", "s"))
    agv.receive_instant_actions(_instant("startCharging", "x"))
    assert _statuses(agv) == {"f": "FINISHED", "s": "FINISHED", "x": "FAILED"}
    assert _errors(agv) == ["unsupportedAction"]


def test_on_a_broker_online_state_at_1_hz_and_offline(broker: Any, spy: Any) -> None:
    """ONLINE (QoS 1) first, states at >= 1 Hz with headerId +1, OFFLINE on a graceful stop."""
    stop = threading.Event()
    t = threading.Thread(
        target=run_fake_agv,
        args=(broker.url, "acme", "r0", (0.0, 0.0)),
        kwargs={"should_stop": stop.is_set, "log": lambda s: None},
        daemon=True,
    )
    t.start()
    spy.wait_for(lambda: len(spy.messages("state", "r0")) >= 3, 10)
    stop.set()
    t.join(10)
    spy.wait_for(lambda: len(spy.messages("connection", "r0")) >= 2, 5)
    conns = spy.messages("connection", "r0")
    assert [c.data["connectionState"] for c in conns] == ["ONLINE", "OFFLINE"]
    assert all(c.qos == 1 for c in conns)
    states = spy.messages("state", "r0")
    ids = [s.data["headerId"] for s in states]
    assert ids == list(range(ids[0], ids[0] + len(ids)))
    stamps = [
        time.mktime(time.strptime(s.data["timestamp"][:19], "%Y-%m-%dT%H:%M:%S")) for s in states
    ]
    assert max(b - a for a, b in itertools.pairwise(stamps)) <= 2  # >= 1 Hz, 1 s resolution
    assert all(s.errors == [] for s in spy.messages())
