"""Property tests: no request body, however odd, gets a server error or a traceback."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from([1e308, -1e308, 1e-320])
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)
FUZZ = settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
SMALL = {
    "robots": [{"id": "r0", "start": [0.0, 0.0]}],
    "tasks": [{"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0]}],
}
SOLVE_FIELDS = ["instance", "solver", "objective", "time_limit", "seed", "map", "params"]
FLEET_FIELDS = ["robots", "tasks", "map", "objective", "policy", "speed", "seed", "replan_budget"]
ROBOT_FIELDS = ["id", "start", "speed", "skills", "ready"]


def _check(response: Any) -> None:
    assert response.status_code < 500, response.text
    if response.status_code >= 400:
        body = response.json()
        assert set(body) == {"error", "detail"} and "Traceback" not in body["detail"]


@FUZZ
@given(field=st.sampled_from(SOLVE_FIELDS), value=JSON)
def test_solve_options(client: TestClient, field: str, value: Any) -> None:
    """Any JSON value in any field of a solve body is answered without a server error."""
    body = {"instance": SMALL, "solver": "greedy", "time_limit": 1, field: value}
    _check(client.post("/solve", json=body))


@FUZZ
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@given(field=st.sampled_from(ROBOT_FIELDS), value=JSON)
def test_instance_fields(client: TestClient, field: str, value: Any) -> None:
    """Any JSON value in a robot of the instance is a 422 or a plan, never a 500."""
    robot = {"id": "r0", "start": [0.0, 0.0], field: value}
    body = {"instance": {**SMALL, "robots": [robot]}, "solver": "greedy", "time_limit": 1}
    _check(client.post("/solve", json=body))


@FUZZ
@given(field=st.sampled_from(FLEET_FIELDS), value=JSON)
def test_fleet_options(client: TestClient, field: str, value: Any) -> None:
    """Any JSON value in any field of a fleet body is answered without a server error."""
    body = {"map": None, "replan_budget": 0.05, field: value}
    _check(client.post("/fleets", json=body))


@FUZZ
@given(field=st.sampled_from(["id", "pickup", "dropoff", "skills", "pickup_service"]), value=JSON)
def test_released_tasks(client: TestClient, field: str, value: Any) -> None:
    """Any JSON value in a released task, or in a fleet change, is answered without a 500."""
    fleet = client.post("/fleets", json={"map": None, "replan_budget": 0.05}).json()["id"]
    task = {"pickup": [1.0, 1.0], "dropoff": [2.0, 2.0], field: value}
    _check(client.post(f"/fleets/{fleet}/tasks", json=task))
    _check(client.patch(f"/fleets/{fleet}", json={field: value}))
    _check(client.patch(f"/fleets/{fleet}", json={"objective": value}))
    _check(client.patch(f"/fleets/{fleet}", json={"speed": value}))
    _check(client.post("/waypoints", json={"instance": SMALL, "plan": value}))
