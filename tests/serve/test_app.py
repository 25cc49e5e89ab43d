"""The HTTP API through FastAPI's test client: every endpoint and every class of error."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from test_problem import BAD_FILES

import mrta
from mrta.errors import InputError
from mrta.io import no_duplicate_keys
from mrta.problem import problem_from_dict, read_instance


def test_health(client: TestClient) -> None:
    """/health answers ok with the pool's load."""
    body = client.get("/health").json()
    assert body["status"] == "ok" and body["workers"] == 2
    assert body["running"] == 0 and body["queued"] == 0


def test_info_and_docs(client: TestClient) -> None:
    """/info lists solvers and maps; the OpenAPI schema documents the endpoints."""
    info = client.get("/info").json()
    assert info["solvers"] == list(mrta.SOLVERS) and info["maps"][0]["name"] == "default"
    schema = client.get("/openapi.json").json()
    assert {"/solve", "/jobs", "/jobs/{job_id}", "/health"} <= set(schema["paths"])
    body = schema["paths"]["/solve"]["post"]["requestBody"]["content"]["application/json"]
    assert "instance" in body["schema"]["properties"]
    page = client.get("/docs").text
    assert "/docs-assets/swagger-ui-bundle.js" in page and "cdn" not in page.lower()
    assert client.get("/docs-assets/swagger-ui-bundle.js").status_code == 200


def test_solve_returns_the_cli_plan(
    client: TestClient, paper10: dict[str, Any], tmp_path: Path
) -> None:
    """POST /solve answers exactly what `mrta solve --out` writes, but for the runtime."""
    from helpers import run_cli

    (tmp_path / "i.json").write_text(json.dumps(paper10))
    inst, out = str(tmp_path / "i.json"), str(tmp_path / "p.json")
    code = run_cli(["solve", inst, "--solver", "milp", "--seed", "3", "--out", out])
    assert code == 0
    cli = json.loads((tmp_path / "p.json").read_text())
    r = client.post("/solve", json={"instance": paper10, "solver": "milp", "seed": 3})
    assert r.status_code == 200
    http = r.json()
    assert list(http) == list(cli)
    for key in ("routes", "total_distance", "robots", "makespan", "status", "params", "seed"):
        assert http[key] == cli[key]


def test_solve_finds_the_optimum_at_20_tasks(client: TestClient) -> None:
    """The default solver gives the library's plan, here the proven optimum of 20 tasks.

    Stopped by iterations rather than time, so that a loaded machine cannot change it.
    """
    problem = mrta.paper_scenario(20, 1)
    optimum = mrta.solve(problem, "milp").cost
    params = {"iterations": 40}
    library = mrta.solve(problem, seed=0, params=params)
    body = {"instance": mrta.problem_to_dict(problem), "seed": 0, "params": params}
    r = client.post("/solve", json=body)
    assert r.status_code == 200
    assert r.json()["routes"] == {k: list(v) for k, v in library.plan.routes.items()}
    assert r.json()["total_distance"] == pytest.approx(optimum, rel=1e-9)


def test_solve_on_a_map_is_geodesic(client: TestClient) -> None:
    """With "map", distances go around the map's walls."""
    problem = mrta.paper_scenario(6, 2, mrta.default_map())
    inst = mrta.problem_to_dict(problem)
    flat = client.post("/solve", json={"instance": inst, "solver": "milp"}).json()
    geo = client.post("/solve", json={"instance": inst, "solver": "milp", "map": "default"}).json()
    assert flat["metric"] == "euclidean" and geo["metric"] == "geodesic"
    assert geo["total_distance"] >= flat["total_distance"] - 1e-9


def test_unknown_instance_keys_come_back_as_warnings(
    client: TestClient, paper10: dict[str, Any]
) -> None:
    """The library's warning about an unknown key is passed back in X-Mrta-Warnings."""
    inst = json.loads(json.dumps(paper10))
    inst["robots"][0]["colour"] = "red"
    r = client.post("/solve", json={"instance": inst, "solver": "greedy"})
    assert r.status_code == 200
    notes = json.loads(r.headers["x-mrta-warnings"])
    assert notes == ["robot 'r0': ignoring unknown key(s) 'colour'"]


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_instance_files_are_refused_like_the_cli(
    client: TestClient, data_dir: Path, name: str, assert_error: Any
) -> None:
    """Every broken instance file gets 400 (not JSON) or 422 with the library's message."""
    raw = (data_dir / "bad" / name).read_bytes()
    r = client.post("/solve", content=b'{"instance": ' + raw + b', "solver": "greedy"}')
    try:
        json.loads(raw.decode("utf-8"), object_pairs_hook=no_duplicate_keys)
        if any(word in raw for word in (b"NaN", b"Infinity")):
            raise ValueError("not strict JSON")
    except (ValueError, UnicodeDecodeError):
        assert_error(r, 400)
        return
    assert_error(r, 422)
    # the same words as the CLI's, which also names the file
    path = data_dir / "bad" / name
    cli = str(_cli_error(path))
    assert r.json()["detail"] == cli.replace(f"instance {str(path)!r}", "instance")


def _cli_error(path: Path) -> InputError:
    try:
        read_instance(path)
    except InputError as exc:
        return exc
    raise AssertionError(f"{path} was read")


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_a_plan_json_cannot_hold_is_422(client: TestClient, assert_error: Any) -> None:
    """A robot so slow that its times would overflow gets a 422 naming the field, not a 500."""
    inst = {
        "robots": [{"id": "r0", "start": [0.0, 0.0], "speed": 1e-320}],
        "tasks": [{"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0]}],
    }
    r = client.post("/solve", json={"instance": inst, "solver": "greedy"})
    assert_error(r, 422, "robot 'r0': speed must be positive and finite")


def test_point_in_a_wall_is_422(client: TestClient, assert_error: Any) -> None:
    """On a map, a pickup inside a shelf is refused with the library's message."""
    inst = {
        "robots": [{"id": "r0", "start": [0.0, 0.0]}],
        "tasks": [{"id": "t0", "pickup": [-0.45, 5.0], "dropoff": [1.0, 1.0]}],
    }
    r = client.post("/solve", json={"instance": inst, "map": "default"})
    assert_error(r, 422, "task 't0': pickup", "obstacle")


def test_size_caps_are_413(client: TestClient, paper10: dict[str, Any], assert_error: Any) -> None:
    """A body over the byte cap, or an instance over the task cap, is 413."""
    big = b'{"instance": "' + b"x" * 20_000_000 + b'"}'
    assert_error(client.post("/solve", content=big), 413, "exceeds")
    many = mrta.problem_to_dict(mrta.paper_scenario(51, 0))
    assert_error(client.post("/solve", json={"instance": many}), 413, "51 tasks", "at most 50")
    assert client.get("/health").json()["status"] == "ok"


def test_unknown_ids_and_paths_are_404(client: TestClient, assert_error: Any) -> None:
    """Unknown jobs, maps and endpoints are 404 in JSON; a wrong method is 405."""
    assert_error(client.get("/jobs/nope"), 404, "unknown job 'nope'")
    assert_error(client.delete("/jobs/nope"), 404, "unknown job")
    assert_error(client.get("/maps/nope.png"), 404, "unknown map 'nope'")
    assert_error(client.get("/nowhere"), 404, "/nowhere")
    assert_error(client.get("/solve"), 405, "GET")


def test_job_runs_to_done(client: TestClient, paper10: dict[str, Any]) -> None:
    """POST /jobs answers 202 at once; the job ends done with the same plan as /solve."""
    body = {"instance": paper10, "solver": "aco", "seed": 5}
    r = client.post("/jobs", json=body)
    assert r.status_code == 202 and r.headers["location"] == f"/jobs/{r.json()['id']}"
    job = _wait(client, r.json()["id"], ("done",))
    assert job["result"]["routes"] == client.post("/solve", json=body).json()["routes"]
    assert job["progress"]["iteration"] > 0
    assert job["progress"]["best_value"] == job["result"]["objective"]["value"]


def _wait(client: TestClient, job_id: str, states: tuple[str, ...]) -> dict[str, Any]:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        job: dict[str, Any] = client.get(f"/jobs/{job_id}").json()
        if job["status"] in states:
            return job
        time.sleep(0.02)
    raise AssertionError(f"job {job_id} did not reach {states}")


def test_cancel_keeps_the_best_plan_and_a_full_queue_is_503(
    make_client: Any, paper10: dict[str, Any], assert_error: Any
) -> None:
    """With one worker and no queue, a second solve is 503; cancelling frees the worker."""
    long = {
        "instance": paper10,
        "solver": "aco",
        "time_limit": 10,
        "params": {"iterations": 10_000_000, "patience": 0},
    }
    with make_client(workers=1, max_queue=0) as client:
        first = client.post("/jobs", json=long).json()
        running = _wait(client, first["id"], ("running",))
        assert running["status"] == "running"
        assert_error(client.post("/jobs", json=long), 503, "busy")
        assert_error(client.post("/solve", json={"instance": paper10}), 503, "busy")
        assert client.delete(f"/jobs/{first['id']}").status_code == 200
        job = _wait(client, first["id"], ("cancelled",))
        assert job["result"]["status"] == "interrupted"
        assert sorted(t for r in job["result"]["routes"].values() for t in r) == sorted(
            t["id"] for t in paper10["tasks"]
        )
        assert job["progress"]["elapsed_s"] < 10
        ok = client.post("/solve", json={"instance": paper10, "solver": "greedy"})
        assert ok.status_code == 200


def test_cancel_a_queued_job(make_client: Any, paper10: dict[str, Any]) -> None:
    """A job cancelled while queued never runs."""
    long = {
        "instance": paper10,
        "time_limit": 10,
        "params": {"iterations": 10_000_000, "patience": 0},
    }
    with make_client(workers=1, max_queue=1) as client:
        first = client.post("/jobs", json=long).json()
        second = client.post("/jobs", json=long).json()
        assert client.delete(f"/jobs/{second['id']}").json()["status"] == "cancelled"
        client.delete(f"/jobs/{first['id']}")
        _wait(client, first["id"], ("cancelled",))
        job = client.get(f"/jobs/{second['id']}").json()
        assert job["status"] == "cancelled" and job["result"] is None
        assert job["progress"]["elapsed_s"] is None


def test_stopping_the_server_interrupts_running_jobs(
    make_client: Any, paper10: dict[str, Any]
) -> None:
    """Leaving the app's lifespan stops a running job early as interrupted, with its best plan."""
    params = {"iterations": 10_000_000, "patience": 0}  # runs until stopped
    long = {"instance": paper10, "time_limit": 10, "params": params}
    with make_client(workers=1) as client:
        job_id = client.post("/jobs", json=long).json()["id"]
        _wait(client, job_id, ("running",))
        jobs = client.app.state.jobs  # type: ignore[attr-defined]
    job = jobs.get(job_id).to_dict()
    assert job["status"] == "interrupted" and job["progress"]["elapsed_s"] < 10
    assert job["result"]["status"] == "interrupted"


def test_failed_job_reports_the_error(client: TestClient) -> None:
    """A job whose instance cannot be planned on the map ends failed with a 422 body."""
    inst = {
        "robots": [{"id": "r0", "start": [0.0, 0.0]}],
        "tasks": [{"id": "t0", "pickup": [-0.45, 5.0], "dropoff": [1.0, 1.0]}],
    }
    r = client.post("/jobs", json={"instance": inst, "map": "default"})
    job = _wait(client, r.json()["id"], ("failed",))
    assert job["error"]["error"] == "invalid_input" and "obstacle" in job["error"]["detail"]


def test_token_guards_every_endpoint(make_client: Any, assert_error: Any) -> None:
    """With a token, requests without it or with a wrong one are 401; the query sets a cookie."""
    with make_client(token="s3cret") as client:
        for path in ("/health", "/", "/docs", "/openapi.json", "/maps/default.png", "/jobs/x"):
            assert_error(client.get(path), 401, "bearer token")
        assert_error(client.get("/health", headers={"Authorization": "Bearer nope"}), 401, "wrong")
        ok = client.get("/health", headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 200
        page = client.get("/?token=s3cret")
        assert page.status_code == 200 and "mrta_token" in page.headers["set-cookie"]
        assert client.get("/health").status_code == 200  # the cookie now carries it


def test_maps_and_scenario(client: TestClient, assert_error: Any) -> None:
    """The map picture is a PNG of the grid; /scenario gives a valid instance on the map."""
    png = client.get("/maps/default.png")
    assert png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
    inst = client.get("/scenario", params={"tasks": 7, "seed": 2, "map": "default"}).json()
    problem = problem_from_dict(inst)
    assert problem == mrta.paper_scenario(7, 2, server_maps_space(client))
    assert_error(client.get("/scenario", params={"tasks": "x"}), 422, "tasks")
    assert_error(client.get("/scenario", params={"tasks": 999}), 413, "999")


def server_maps_space(client: TestClient) -> Any:
    """The free space of the client's default map."""
    return client.app.state.maps["default"].space  # type: ignore[attr-defined]


def test_waypoints_go_around_walls(client: TestClient, assert_error: Any) -> None:
    """/waypoints gives each robot's stops, with via points on a map."""
    problem = mrta.paper_scenario(5, 3, mrta.default_map())
    inst = mrta.problem_to_dict(problem)
    plan = client.post("/solve", json={"instance": inst, "solver": "greedy", "map": "default"})
    r = client.post("/waypoints", json={"instance": inst, "plan": plan.json(), "map": "default"})
    routes = r.json()["routes"]
    stops = [w for pts in routes.values() for w in pts if w["kind"] in ("pickup", "dropoff")]
    assert len(stops) == 10
    assert any(w["kind"] == "via" for pts in routes.values() for w in pts)
    bad = client.post("/waypoints", json={"instance": inst, "plan": {"routes": {"r9": []}}})
    assert_error(bad, 422, "unknown robot 'r9'")
