"""Live fleets through the test client: every fleet endpoint and its errors."""

from __future__ import annotations

import json
import time
from typing import Any

import pytest
from fastapi.testclient import TestClient

TASKS = [
    {"id": "a", "pickup": [1.0, 1.0], "dropoff": [4.0, 6.5]},
    {"id": "b", "pickup": [8.5, 1.5], "dropoff": [8.5, 13.5]},
    {"id": "c", "pickup": [3.0, 13.5], "dropoff": [0.5, 7.0]},
]


@pytest.fixture
def fleet(client: TestClient) -> dict[str, Any]:
    """A paused fleet of the paper's robots on the default map with three tasks."""
    r = client.post("/fleets", json={"tasks": TASKS, "speed": 100, "replan_budget": 0.05})
    assert r.status_code == 201, r.text
    assert r.headers["location"] == f"/fleets/{r.json()['id']}"
    return dict(r.json())


def test_create_plans_the_tasks(fleet: dict[str, Any]) -> None:
    """A new fleet is paused at 0 s with every task planned, ETAs and paths around walls."""
    assert (fleet["running"], fleet["time"], fleet["map"]) == (False, 0.0, "default")
    assert [r["id"] for r in fleet["robots"]] == ["r0", "r1", "r2"]
    planned = {t for route in fleet["plan"]["routes"].values() for t in route}
    assert planned == {"a", "b", "c"}
    for t in fleet["tasks"]:
        assert t["status"] == "assigned" and t["eta_dropoff_s"] > t["eta_pickup_s"] > 0
    assert sum(len(p) for p in fleet["paths"].values()) > 2 * 3
    assert fleet["objective"] == "delivery" and fleet["metrics"]["num_replans"] >= 1


def test_release_fail_recover(client: TestClient, fleet: dict[str, Any], assert_error: Any) -> None:
    """A released task is planned; a failed robot's tasks move to the others; it recovers."""
    fid = fleet["id"]
    r = client.post(f"/fleets/{fid}/tasks", json={"pickup": [5.0, 7.0], "dropoff": [9.0, 6.8]})
    assert r.status_code == 201 and r.json()["released"] == ["c1"]
    routes = r.json()["state"]["plan"]["routes"]
    assert any("c1" in route for route in routes.values())
    victim = max(routes, key=lambda rid: len(routes[rid]))
    mine = set(routes[victim])
    r = client.post(f"/fleets/{fid}/robots/{victim}/fail")
    assert r.status_code == 200
    after = r.json()["state"]["plan"]["routes"]
    assert after[victim] == [] and mine <= {t for route in after.values() for t in route}
    robot = next(x for x in r.json()["state"]["robots"] if x["id"] == victim)
    assert robot["status"] == "failed"
    assert_error(client.post(f"/fleets/{fid}/robots/{victim}/fail"), 422, "failed already")
    r = client.post(f"/fleets/{fid}/robots/{victim}/recover")
    assert next(x for x in r.json()["state"]["robots"] if x["id"] == victim)["status"] != "failed"
    assert_error(client.post(f"/fleets/{fid}/robots/{victim}/recover"), 422, "has not failed")


def test_tasks_in_walls_are_rejected_with_the_reason(
    client: TestClient, fleet: dict[str, Any]
) -> None:
    """A task the fleet cannot do is kept as rejected, with the library's reason."""
    r = client.post(
        f"/fleets/{fleet['id']}/tasks", json=[{"id": "w", "pickup": [1.7, 4], "dropoff": [9, 9]}]
    )
    assert r.status_code == 201
    assert r.json()["rejected"] == [
        {"task": "w", "reason": "task 'w': pickup (1.7, 4) lies in an obstacle"}
    ]
    task = next(t for t in r.json()["state"]["tasks"] if t["id"] == "w")
    assert task["status"] == "rejected" and "obstacle" in task["reason"]


def test_the_shift_runs_delivers_and_pauses(client: TestClient, fleet: dict[str, Any]) -> None:
    """Started, the clock runs at `speed`; robots deliver; paused, time stands still."""
    fid = fleet["id"]
    assert client.post(f"/fleets/{fid}/start").json()["running"] is True
    deadline = time.monotonic() + 30
    state = client.get(f"/fleets/{fid}").json()
    while state["metrics"]["num_delivered"] < 3 and time.monotonic() < deadline:
        time.sleep(0.1)
        state = client.get(f"/fleets/{fid}").json()
    assert state["metrics"]["num_delivered"] == 3
    assert state["metrics"]["mean_delivery_s"] > 0 and state["metrics"]["distance_m"] > 0
    assert {e["type"] for e in state["events"]} == {"pickup", "dropoff"}
    stopped = client.post(f"/fleets/{fid}/pause").json()["time"]
    time.sleep(0.3)
    assert client.get(f"/fleets/{fid}").json()["time"] == stopped


def test_event_stream(client: TestClient, fleet: dict[str, Any], assert_error: Any) -> None:
    """GET /fleets/{id}/events is an SSE stream of states; ?limit ends it."""
    with client.stream("GET", f"/fleets/{fleet['id']}/events?limit=1") as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        text = r.read().decode()
    event, data = [ln for ln in text.splitlines() if ln.startswith(("event:", "data:"))]
    assert event == "event: state"
    assert json.loads(data.removeprefix("data: "))["id"] == fleet["id"]
    assert_error(client.get(f"/fleets/{fleet['id']}/events?limit=x"), 422, "limit")


def test_patch_speed_and_objective(
    client: TestClient, fleet: dict[str, Any], assert_error: Any
) -> None:
    """PATCH changes speed and objective; bad values are 422 in the library's words."""
    fid = fleet["id"]
    state = client.patch(f"/fleets/{fid}", json={"speed": 5, "objective": "makespan"}).json()
    assert (state["speed"], state["objective"]) == (5.0, "makespan")
    assert state["metrics"]["num_replans"] == fleet["metrics"]["num_replans"] + 1
    assert_error(client.patch(f"/fleets/{fid}", json={"speed": 0}), 422, "speed")
    assert_error(client.patch(f"/fleets/{fid}", json={"objective": "fun"}), 422, "'fun'")
    assert_error(client.patch(f"/fleets/{fid}", json={"running": "yes"}), 422, "running")
    assert_error(client.patch(f"/fleets/{fid}", json={"colour": 1}), 422, "unknown field 'colour'")


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        ({"map": "/etc/passwd"}, 422, ["unknown map"]),
        ({"policy": "random"}, 422, ["unknown policy 'random'"]),
        ({"objective": "fun"}, 422, ["unknown objective 'fun'"]),
        ({"speed": -1}, 422, ["speed"]),
        ({"robots": [{"id": "r0"}]}, 422, ["robot 'r0': missing field 'start'"]),
        ({"robots": []}, 422, ["no robots"]),
        ({"robots": [{"id": "r0", "start": [-0.45, 5.0]}]}, 422, ["obstacle"]),
        ({"tasks": [{"id": "t", "pickup": [1, 1]}]}, 422, ["task 't': missing field 'dropoff'"]),
        ({"tasks": {}}, 422, ["must be a list"]),
        ({"replan_budget": 0}, 422, ["replan_budget must be a positive number"]),
        ({"replan_budget": 11}, 422, ["exceeds this server's limit of 10 s"]),
        ({"robots": [{"id": f"r{i}", "start": [0.0, 0.0]} for i in range(101)]}, 413, ["101"]),
        ({"tasks": [{"pickup": [1, 1], "dropoff": [2, 2]}] * 51}, 413, ["at most 50"]),
        ({"seed": -2}, 422, ["seed"]),
        ({"colour": 1}, 422, ["unknown field 'colour'"]),
    ],
)
def test_bad_fleets_are_refused(
    client: TestClient, body: dict[str, Any], status: int, words: list[str], assert_error: Any
) -> None:
    """Every bad fleet option is a JSON error naming the field."""
    assert_error(client.post("/fleets", json=body), status, *words)


def test_bad_tasks_and_unknown_ids(
    client: TestClient, fleet: dict[str, Any], assert_error: Any
) -> None:
    """Malformed tasks are 400/422; unknown fleets and robots are 404; a repeat id is 422."""
    fid = fleet["id"]
    assert_error(client.post(f"/fleets/{fid}/tasks", content=b"{"), 400, "not valid JSON")
    assert_error(client.post(f"/fleets/{fid}/tasks", json=[1]), 422, "JSON object")
    assert_error(
        client.post(f"/fleets/{fid}/tasks", json={"pickup": [1, "x"], "dropoff": [2, 2]}),
        422,
        "pickup",
        "not a number",
    )
    assert_error(
        client.post(f"/fleets/{fid}/tasks", json={"id": "a", "pickup": [1, 1], "dropoff": [2, 2]}),
        422,
        "'a'",
    )
    assert_error(
        client.post(f"/fleets/{fid}/tasks", json={"pickup": [1, 1], "dropoff": [2, 2], "x": 1}),
        422,
        "unknown field 'x'",
    )
    assert_error(client.get("/fleets/nope"), 404, "unknown fleet 'nope'")
    assert_error(client.post(f"/fleets/{fid}/robots/r9/fail"), 404, "no robot 'r9'")
    assert client.delete(f"/fleets/{fid}").json() == {"deleted": fid}
    assert_error(client.get(f"/fleets/{fid}"), 404, "unknown fleet")


def test_fleet_cap(make_client: Any, assert_error: Any) -> None:
    """Beyond max_fleets an idle fleet is forgotten; when all are running, 503."""
    with make_client(max_fleets=1) as client:
        first = client.post("/fleets", json={}).json()["id"]
        second = client.post("/fleets", json={}).json()["id"]
        assert_error(client.get(f"/fleets/{first}"), 404, "unknown fleet")
        client.post(f"/fleets/{second}/start")
        assert_error(client.post("/fleets", json={}), 503, "at most 1 fleets")
        assert client.get("/health").json()["fleets"] == 1


def test_fleet_memory_is_bounded(make_client: Any, assert_error: Any) -> None:
    """Distance fields of fleets on maps stay within max_fleet_mb: idle fleets make room, else 413.

    On the default map (320 x 220 cells) 16 task slots of fields take 9.1 MB.
    """
    with make_client(max_fleet_mb=20) as client:
        running = client.post("/fleets", json={}).json()["id"]
        client.post(f"/fleets/{running}/start")
        idle = client.post("/fleets", json={}).json()["id"]
        third = client.post("/fleets", json={}).json()["id"]  # 3 x 9.1 MB: the idle one goes
        assert_error(client.get(f"/fleets/{idle}"), 404, "unknown fleet")
        assert client.get(f"/fleets/{running}").status_code == 200
        tasks = [{"pickup": [1.0, 1.0 + 0.1 * k], "dropoff": [2.0, 2.0]} for k in range(17)]
        r = client.post(f"/fleets/{third}/tasks", json=tasks)  # 32 slots: 18.3 MB, no room
        assert_error(r, 413, "18.3 MB", "--max-fleet-mb")
        assert client.get(f"/fleets/{third}").json()["tasks"] == []  # nothing was released
        assert client.get("/health").json()["fleets"] == 2
        r = client.post("/fleets", json={"map": None, "tasks": tasks})  # no map: no fields
        assert r.status_code == 201, r.text
