"""The service with a store: fleets and jobs come back after a stop, as they were."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from mrta.serve.app import create_app
from mrta.serve.config import ServeConfig
from mrta.store import Store, StoreError

TASKS = [
    {"id": f"t{k}", "pickup": [1.0 + k, 1.0], "dropoff": [2.0 + k, 6.0 + 0.5 * k]} for k in range(5)
]
ROBOTS = [{"id": "r0", "start": [0.5, 0.5], "speed": 1.0}, {"id": "r1", "start": [8, 1]}]


@pytest.fixture
def serve_on(server_maps: Any) -> Callable[..., Any]:
    """Factory: a context giving a test client of an app whose store is the file ``path``."""

    @contextmanager
    def run(path: Path, **settings: Any) -> Iterator[TestClient]:
        store = Store.open(path)
        try:
            app = create_app(ServeConfig(max_time_limit=10.0, **settings), server_maps, store)
            with TestClient(app) as client:
                yield client
        finally:
            store.close()

    return run


def _wait_job(client: TestClient, job_id: str, states: tuple[str, ...]) -> dict[str, Any]:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        job: dict[str, Any] = client.get(f"/jobs/{job_id}").json()
        if job["status"] in states:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} never reached {states}")


def _tasks(state: dict[str, Any]) -> dict[str, tuple[str, Any]]:
    return {t["id"]: (t["status"], t["robot"]) for t in state["tasks"]}


def test_fleets_and_finished_jobs_come_back(
    serve_on: Callable[..., Any], tmp_path: Path, paper10: dict[str, Any]
) -> None:
    """5 tasks (one picked, a robot failed) and a done job: the same after a restart, paused."""
    path = tmp_path / "serve.db"
    with serve_on(path) as c:
        fleet = c.post("/fleets", json={"robots": ROBOTS, "tasks": TASKS, "map": None}).json()
        fid = fleet["id"]
        c.post(f"/fleets/{fid}/robots/r1/fail")
        c.patch(f"/fleets/{fid}", json={"speed": 200, "objective": "makespan"})
        c.post(f"/fleets/{fid}/start")
        deadline = time.monotonic() + 30
        while not any(
            t["status"] in ("picked", "delivered") for t in c.get(f"/fleets/{fid}").json()["tasks"]
        ):
            assert time.monotonic() < deadline
            time.sleep(0.05)
        before = c.post(f"/fleets/{fid}/pause").json()
        job = c.post("/jobs", json={"instance": paper10, "solver": "greedy"}).json()
        done = _wait_job(c, job["id"], ("done",))
    with serve_on(path) as c:
        health = c.get("/health").json()
        assert health["restored"] == {"fleets": 1, "tasks": 5, "jobs": 1, "interrupted": 0}
        assert health["store"] == str(path)
        after = c.get(f"/fleets/{fid}").json()
        assert _tasks(after) == _tasks(before) and after["running"] is False
        assert after["time"] == before["time"] and after["objective"] == "makespan"
        assert [r["position"] for r in after["robots"]] == [r["position"] for r in before["robots"]]
        assert after["plan"] == before["plan"] and after["speed"] == 200
        assert after["metrics"]["distance_m"] == pytest.approx(before["metrics"]["distance_m"])
        assert c.get(f"/jobs/{job['id']}").json()["result"] == done["result"]
        c.post(f"/fleets/{fid}/robots/r1/recover")
        c.post(f"/fleets/{fid}/start")  # the operator resumes the shift
        deadline = time.monotonic() + 60
        while c.get(f"/fleets/{fid}").json()["metrics"]["num_delivered"] < 5:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        c.delete(f"/fleets/{fid}")
    with serve_on(path) as c:
        assert c.get("/health").json()["restored"]["fleets"] == 0


def test_unfinished_jobs_come_back_interrupted_and_re_run(
    serve_on: Callable[..., Any], tmp_path: Path, paper10: dict[str, Any]
) -> None:
    """A job running when the server stopped is interrupted; POST .../rerun runs it again."""
    path = tmp_path / "serve.db"
    body = {"instance": paper10, "solver": "greedy"}
    with Store.open(path) as st:  # what a killed server leaves: a job still "running"
        st.save_job("j1", {**body, "time_limit": 5}, "running", created=1.0, started=1.0)
        st.save_job("j2", {**body, "map": "hall"}, "queued", created=2.0)
    with serve_on(path) as c:
        health = c.get("/health").json()
        assert health["restored"] == {"fleets": 0, "tasks": 0, "jobs": 1, "interrupted": 1}
        assert c.app.state.jobs.not_restored[0][0] == "j2"  # type: ignore[attr-defined]
        assert c.get("/jobs/j1").json()["status"] == "interrupted"
        r = c.post("/jobs/j1/rerun")
        assert r.status_code == 202 and r.headers["location"] == "/jobs/j1"
        assert _wait_job(c, "j1", ("done",))["result"]["routes"]
        again = c.post("/jobs/j1/rerun")
        assert again.status_code == 409 and again.json()["error"] == "conflict"
        assert "only an interrupted job" in again.json()["detail"]
    with Store.open(path) as st:
        assert {j.id: j.status for j in st.jobs()} == {"j1": "done", "j2": "queued"}


def test_a_fleet_on_a_map_the_server_lacks_is_refused(
    serve_on: Callable[..., Any], tmp_path: Path
) -> None:
    """A stored fleet whose map this server does not offer stops the start with one line."""
    path = tmp_path / "serve.db"
    with serve_on(path) as c:
        fid = c.post("/fleets", json={"tasks": TASKS[:1]}).json()["id"]
    with Store.open(path) as st:
        (stored,) = st.fleets()
        st.save_fleet(fid, "serve", {**stored.spec, "map": "hall"}, stored.state)
    with pytest.raises(StoreError, match="drives on map 'hall'"), serve_on(path):
        pass


def test_without_a_store_nothing_is_restored(make_client: Callable[..., TestClient]) -> None:
    """No store: /health says so and restores nothing."""
    with make_client() as c:
        health = c.get("/health").json()
    assert health["store"] is None and health["restored"]["fleets"] == 0


def test_a_store_that_cannot_be_written_pauses_the_shift(tmp_path: Path) -> None:
    """A commit that fails in the clock step pauses the fleet and says why; nothing crashes."""
    from mrta.problem import Robot
    from mrta.serve.fleet import LiveFleet

    class FullDisk:
        path = tmp_path / "full.db"

        def save_fleet(self, *args: Any) -> None:
            raise OSError(28, "No space left on device")

    fleet = LiveFleet("f", [Robot("r0", (0, 0), speed=1.0)], None, policy="insertion", speed=100)
    fleet.release([{"id": "t0", "pickup": [1, 0], "dropoff": [2, 0]}])
    fleet.store = FullDisk()  # type: ignore[assignment]
    fleet.set_running(True)
    time.sleep(0.05)
    fleet.step()
    state = fleet.state()
    assert state["running"] is False
    assert "the store cannot be written: OSError" in state["error"]
