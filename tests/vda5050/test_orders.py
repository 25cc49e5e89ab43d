"""Routes as orders: nodes, edges, sequence ids, base and horizon, updates stitched."""

from __future__ import annotations

from mrta.problem import Task
from mrta.vda5050.messages import Headers, schema_errors
from mrta.vda5050.orders import (
    OrderStop,
    VehicleOrder,
    cancel_order_body,
    route_stops,
    split_base,
)

TASKS = {
    "t0": Task("t0", (1, 0), (2, 0), pickup_service=3.0),
    "t1": Task("t1", (3, 0), (4, 0)),
    "t2": Task("t2", (5, 0), (6, 0)),
}


def _stops(*tids: str, carrying: str | None = None) -> list[OrderStop]:
    return route_stops(tids, carrying, TASKS.__getitem__)


def test_route_stops_and_base() -> None:
    """A carried item has only its drop-off; the base ends at the first drop-off."""
    stops = _stops("t0", "t1", carrying="t0")
    assert [(s.task, s.kind) for s in stops] == [
        ("t0", "dropoff"),
        ("t1", "pickup"),
        ("t1", "dropoff"),
    ]
    base, horizon = split_base(_stops("t0", "t1"))
    assert [s.node_id for s in base] == ["t0.pick", "t0.drop"]
    assert [s.node_id for s in horizon] == ["t1.pick", "t1.drop"]


def test_first_order_is_valid_with_pick_and_drop_actions() -> None:
    """Start node, pickup (pick), drop-off (drop); released base, unreleased horizon."""
    order = VehicleOrder("r0-1", "mrta")
    base, horizon = split_base(_stops("t0", "t1"))
    body = order.start((0.0, 0.0), base, horizon)
    msg = Headers("acme", "r0").message("order", body)
    assert schema_errors("order", msg) == []
    nodes, edges = body["nodes"], body["edges"]
    assert [n["sequenceId"] for n in nodes] == [0, 2, 4, 6, 8]
    assert [e["sequenceId"] for e in edges] == [1, 3, 5, 7]
    assert [n["released"] for n in nodes] == [True, True, True, False, False]
    assert [e["released"] for e in edges] == [True, True, False, False]
    pick = nodes[1]["actions"][0]
    assert pick["actionType"] == "pick" and pick["blockingType"] == "HARD"
    params = {p["key"]: p["value"] for p in pick["actionParameters"]}
    assert params == {"loadId": "t0", "stationType": "floor", "loadType": "item", "duration": 3.0}
    assert nodes[2]["actions"][0]["actionType"] == "drop"
    assert all(
        (e["startNodeId"], e["endNodeId"]) == (a["nodeId"], b["nodeId"])
        for e, a, b in zip(edges, nodes, nodes[1:], strict=False)
    )


def test_an_update_stitches_at_the_decision_point() -> None:
    """Same orderId, orderUpdateId + 1, first node = last base node unchanged, ids continue."""
    order = VehicleOrder("r0-1", "mrta")
    first = order.start((0.0, 0.0), *split_base(_stops("t0")))
    upd = order.update([], _stops("t1", "t2"))
    assert upd["orderId"] == first["orderId"] and upd["orderUpdateId"] == 1
    assert upd["nodes"][0] == first["nodes"][-1]
    assert [n["sequenceId"] for n in upd["nodes"]] == [4, 6, 8, 10, 12]
    assert not any(n["released"] for n in upd["nodes"][1:])
    rel = order.update(*split_base(_stops("t1", "t2")))
    assert rel["orderUpdateId"] == 2
    assert rel["nodes"][0] == first["nodes"][-1]  # the base did not grow meanwhile
    assert [n["released"] for n in rel["nodes"]] == [True, True, True, False, False]
    assert order.decision_point["nodeId"] == "t1.drop"
    for body in (upd, rel):
        assert schema_errors("order", Headers("acme", "r0").message("order", body)) == []


def test_via_points_become_nodes_without_actions() -> None:
    """On a map the legs' via points are nodes between the stops."""
    order = VehicleOrder("o", "m", legs=lambda a, b: [((a[0] + b[0]) / 2, 5.0)])
    body = order.start((0.0, 0.0), *split_base(_stops("t0")))
    ids = [n["nodeId"] for n in body["nodes"]]
    assert ids == ["o.start", "o.n2", "t0.pick", "o.n6", "t0.drop"]
    assert body["nodes"][1]["actions"] == [] and body["nodes"][1]["nodePosition"]["y"] == 5.0


def test_cancel_order_body_is_valid() -> None:
    """One cancelOrder instant action."""
    msg = Headers("acme", "r0").message("instantActions", cancel_order_body("c1"))
    assert schema_errors("instantActions", msg) == []
    assert msg["actions"][0]["actionType"] == "cancelOrder"
