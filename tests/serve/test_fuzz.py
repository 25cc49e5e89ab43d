"""Property tests: no request body, however odd, gets a server error or a traceback."""

from __future__ import annotations

from typing import Any
from urllib.parse import quote

import pytest
from fastapi.testclient import TestClient
from hostile import hostile_query, hostile_values, raw_json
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


# --- hostile values: huge integers, edge and non-finite numbers, surrogates, odd digits ---

#: What every numeric option must refuse, naming itself (issue 25, classes 1 and 3).
NUMBER_PROBES = [10**400, -(10**400), 2**64, 1e308, -1e308, "\ud800", "²", "١٢", "1" * 5000]
#: What every id or name must refuse, naming itself (issue 25, class 2).
NAME_PROBES = [10**400, "\ud800", "a\udfffb", "x" * 300, "1" * 5000]
#: What every integer query parameter must refuse (issue 25, class 3).
QUERY_PROBES = ["²", "١٢", "1" * 5000, "9" * 19, "-1", "1e3", " 7", "0x10", "+3", "1_0"]


def _robot(**extra: Any) -> dict[str, Any]:
    return {"id": "r0", "start": [0.0, 0.0], **extra}


def _task(**extra: Any) -> dict[str, Any]:
    return {"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0], **extra}


def _solve(**extra: Any) -> dict[str, Any]:
    return {"instance": SMALL, "solver": "greedy", "time_limit": 1, **extra}


def _in_instance(**instance: Any) -> dict[str, Any]:
    return _solve(instance={**SMALL, **instance})


#: (name, what to send for value v, a word the refusal must hold): every body field.
NUMBER_FIELDS: list[tuple[str, Any, str]] = [
    ("POST /solve time_limit", lambda v: ("post", "/solve", _solve(time_limit=v)), "time_limit"),
    ("POST /jobs time_limit", lambda v: ("post", "/jobs", _solve(time_limit=v)), "time_limit"),
    ("POST /solve seed", lambda v: ("post", "/solve", _solve(seed=v)), "seed"),
    ("POST /jobs seed", lambda v: ("post", "/jobs", _solve(seed=v)), "seed"),
    ("POST /solve params.ants",
     lambda v: ("post", "/solve", _solve(solver="aco", params={"ants": v})), "'ants'"),
    ("POST /solve params.rho",
     lambda v: ("post", "/solve", _solve(solver="aco", params={"rho": v})), "'rho'"),
    ("POST /solve objective weight",
     lambda v: ("post", "/solve", _solve(objective={"makespan": v})), "makespan"),
    ("robot speed", lambda v: ("post", "/solve", _in_instance(robots=[_robot(speed=v)])), "speed"),
    ("robot ready", lambda v: ("post", "/solve", _in_instance(robots=[_robot(ready=v)])), "ready"),
    ("robot start", lambda v: ("post", "/solve", _in_instance(robots=[_robot(start=[v, 0])])),
     "start"),
    ("task release", lambda v: ("post", "/solve", _in_instance(tasks=[_task(release=v)])),
     "release"),
    ("task pickup_service",
     lambda v: ("post", "/solve", _in_instance(tasks=[_task(pickup_service=v)])),
     "pickup_service"),
    ("POST /fleets speed", lambda v: ("post", "/fleets", {"map": None, "speed": v}), "speed"),
    ("POST /fleets replan_budget",
     lambda v: ("post", "/fleets", {"map": None, "replan_budget": v}), "replan_budget"),
    ("POST /fleets seed", lambda v: ("post", "/fleets", {"map": None, "seed": v}), "seed"),
    ("PATCH /fleets speed", lambda v: ("patch", "/fleets/{fleet}", {"speed": v}), "speed"),
    ("fleet task dropoff_service",
     lambda v: ("post", "/fleets/{fleet}/tasks", _task(id="n0", dropoff_service=v)),
     "dropoff_service"),
]  # fmt: skip
NAME_FIELDS: list[tuple[str, Any, str]] = [
    ("instance name", lambda v: ("post", "/solve", _in_instance(name=v)), "name"),
    ("jobs instance name", lambda v: ("post", "/jobs", _in_instance(name=v)), "name"),
    ("robot id", lambda v: ("post", "/solve", _in_instance(robots=[_robot(id=v)])), "id"),
    ("task id", lambda v: ("post", "/solve", _in_instance(tasks=[_task(id=v)])), "id"),
    ("robot skill",
     lambda v: ("post", "/solve", _in_instance(robots=[_robot(skills=[v])])), "skill"),
    ("task skill",
     lambda v: ("post", "/jobs", _in_instance(tasks=[_task(skills=[v])])), "skill"),
    ("POST /fleets robot id",
     lambda v: ("post", "/fleets", {"map": None, "robots": [_robot(id=v)]}), "id"),
    ("POST /fleets task id",
     lambda v: ("post", "/fleets", {"map": None, "tasks": [_task(id=v)]}), "id"),
    ("fleet task id", lambda v: ("post", "/fleets/{fleet}/tasks", _task(id=v)), "id"),
    ("fleet task skill",
     lambda v: ("post", "/fleets/{fleet}/tasks", _task(id="n1", skills=[v])), "skill"),
    ("waypoints plan robot",
     lambda v: ("post", "/waypoints", {"instance": SMALL, "plan": {"routes": {v: []}}}),
     "robot id"),
    ("waypoints plan task",
     lambda v: ("post", "/waypoints", {"instance": SMALL, "plan": {"routes": {"r0": [v]}}}),
     "task id"),
]  # fmt: skip


@pytest.fixture(scope="module")
def hostile_client(make_client: Any) -> Any:
    """One app for the hostile probes, with one live fleet to change."""
    with make_client() as c:
        fleet = c.post("/fleets", json={"map": None, "replan_budget": 0.05}).json()["id"]
        yield c, fleet


def _send(client: TestClient, fleet: str, request: tuple[str, str, Any]) -> Any:
    method, path, body = request
    return client.request(
        method.upper(),
        path.format(fleet=fleet),
        content=raw_json(body),
        headers={"Content-Type": "application/json"},
    )


def _refused(response: Any, word: str) -> None:
    assert 400 <= response.status_code < 500, response.text
    body = response.json()
    assert set(body) == {"error", "detail"}, body
    assert "\n" not in body["detail"] and "Traceback" not in body["detail"]
    assert word in body["detail"], body["detail"]
    assert len(body["detail"]) < 600, body["detail"]


@pytest.mark.parametrize(("name", "make", "word"), NUMBER_FIELDS, ids=[f[0] for f in NUMBER_FIELDS])
def test_every_number_option_refuses_hostile_numbers(
    hostile_client: Any, name: str, make: Any, word: str
) -> None:
    """Huge integers, 1e308 and digits as text in any numeric option: a 4xx naming it."""
    client, fleet = hostile_client
    for value in NUMBER_PROBES:
        _refused(_send(client, fleet, make(value)), word)
    assert client.get("/health").status_code == 200


@pytest.mark.parametrize(("name", "make", "word"), NAME_FIELDS, ids=[f[0] for f in NAME_FIELDS])
def test_every_id_and_name_refuses_surrogates(
    hostile_client: Any, name: str, make: Any, word: str
) -> None:
    """A lone surrogate, a huge integer or 300+ characters as an id or name: a 4xx naming it."""
    client, fleet = hostile_client
    for value in NAME_PROBES:
        _refused(_send(client, fleet, make(value)), word)
    assert client.get("/health").status_code == 200


def test_non_ascii_ids_that_are_valid_unicode_are_kept(client: TestClient) -> None:
    """Refusing surrogates is not refusing Unicode: '²', 'é' and '١٢' stay ids, unchanged."""
    robots = [_robot(id="r²"), _robot(id="١٢")]
    body = _in_instance(name="entrepôt", robots=robots, tasks=[_task(id="tâche")])
    r = client.post("/solve", json=body)
    assert r.status_code == 200, r.text
    assert set(r.json()["routes"]) == {"r²", "١٢"} and r.json()["instance"] == "entrepôt"


@pytest.mark.parametrize("value", QUERY_PROBES)
def test_integer_query_parameters_take_ascii_digits_only(hostile_client: Any, value: str) -> None:
    """?tasks=, ?seed= and ?limit= refuse superscripts, other scripts, signs and 19+ digits."""
    client, fleet = hostile_client
    for path, key in (
        ("/scenario", "tasks"),
        ("/scenario", "seed"),
        (f"/fleets/{fleet}/events", "limit"),
    ):
        _refused(client.get(path, params={key: value}), key)
    assert client.get("/health").status_code == 200


def test_a_fleet_over_the_task_cap_states_the_count(client: TestClient) -> None:
    """The 413 for one task too many says how many the fleet would have (51, cap 50)."""
    tasks = [{"pickup": [1.0, 1.0], "dropoff": [2.0, 2.0]}] * 51
    r = client.post("/fleets", json={"map": None, "tasks": tasks})
    assert r.status_code == 413 and "51 tasks" in r.json()["detail"], r.text
    fleet = client.post("/fleets", json={"map": None, "tasks": tasks[:49]}).json()["id"]
    r = client.post(f"/fleets/{fleet}/tasks", json=tasks[:2])
    assert r.status_code == 413, r.text
    assert "51 tasks (it has 49)" in r.json()["detail"] and "at most 50" in r.json()["detail"]


HOSTILE_FUZZ = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@HOSTILE_FUZZ
@given(field=st.sampled_from(SOLVE_FIELDS), value=hostile_values)
def test_solve_and_jobs_take_any_hostile_value(client: TestClient, field: str, value: Any) -> None:
    """Any hostile value in any field of /solve or /jobs: never a 500, a one-line JSON error."""
    for path in ("/solve", "/jobs"):
        r = client.post(path, content=raw_json(_solve(**{field: value})),
                        headers={"Content-Type": "application/json"})  # fmt: skip
        _check(r)


@HOSTILE_FUZZ
@given(
    where=st.sampled_from(["robot", "task"]),
    field=st.sampled_from(sorted(set(ROBOT_FIELDS) | {"pickup", "dropoff", "release"})),
    value=hostile_values,
)
def test_instances_take_any_hostile_value(
    client: TestClient, where: str, field: str, value: Any
) -> None:
    """Any hostile value in any robot or task field: a 4xx naming the item, never a 500."""
    instance = (
        {"robots": [_robot(**{field: value})]}
        if where == "robot"
        else {"tasks": [_task(**{field: value})]}
    )
    r = client.post("/solve", content=raw_json(_in_instance(**instance)),
                    headers={"Content-Type": "application/json"})  # fmt: skip
    _check(r)


@HOSTILE_FUZZ
@given(field=st.sampled_from([*FLEET_FIELDS, "running"]), value=hostile_values)
def test_fleets_take_any_hostile_value(client: TestClient, field: str, value: Any) -> None:
    """Any hostile value in a fleet body, a fleet change or a released task: never a 500."""
    headers = {"Content-Type": "application/json"}
    _check(client.post("/fleets", content=raw_json({"map": None, field: value}), headers=headers))
    fleet = client.post("/fleets", json={"map": None, "replan_budget": 0.05}).json()["id"]
    _check(client.patch(f"/fleets/{fleet}", content=raw_json({field: value}), headers=headers))
    task = {"pickup": [1.0, 1.0], "dropoff": [2.0, 2.0], "id": value}
    _check(client.post(f"/fleets/{fleet}/tasks", content=raw_json(task), headers=headers))
    robot = quote(str(value)[:50].encode("utf-8", "surrogatepass"), safe="")  # raw bytes
    _check(client.post(f"/fleets/{fleet}/robots/{robot}/fail"))


@HOSTILE_FUZZ
@given(key=st.sampled_from(["tasks", "seed", "map", "limit"]), value=hostile_query)
def test_query_parameters_take_any_hostile_text(client: TestClient, key: str, value: str) -> None:
    """Any text in a query parameter of /scenario or /fleets/{id}/events: never a 500."""
    fleet = client.post("/fleets", json={"map": None, "replan_budget": 0.05}).json()["id"]
    if key == "limit":
        r = client.get(f"/fleets/{fleet}/events", params={"limit": value})
        if r.status_code == 200:  # a valid limit: the stream ends after that many events
            assert value.isascii() and value.isdigit()
        _check(r)
    else:
        _check(client.get("/scenario", params={key: value}))
    assert client.get("/health").status_code == 200
