"""Real ``mrta serve --db`` processes killed with SIGKILL: nothing they acknowledged is lost."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

pytestmark = pytest.mark.slow

SRC = str(Path(__file__).resolve().parents[2] / "src")
ROBOTS = [
    {"id": "r0", "start": [0.5, 0.5], "speed": 1.0},
    {"id": "r1", "start": [8.0, 1.0], "speed": 1.0},
    {"id": "r2", "start": [4.0, 12.0], "speed": 1.0},
]


def _task(tid: str, k: int) -> dict[str, Any]:
    return {
        "id": tid,
        "pickup": [1.0 + k % 8, 1.0 + k % 13],
        "dropoff": [9.0 - k % 7, 14.0 - k % 11],
    }


class Server:
    """``python -m mrta serve --db PATH`` on a free port; :meth:`kill` sends SIGKILL."""

    def __init__(self, db: Path) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = int(s.getsockname()[1])
        self.url = f"http://127.0.0.1:{port}"
        env = {**os.environ, "PYTHONPATH": SRC}
        env.pop("MRTA_SERVE_TOKEN", None)
        cmd = [sys.executable, "-m", "mrta", "serve", "--port", str(port), "--db", str(db)]
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while True:
            assert self.proc.poll() is None, f"mrta serve exited with {self.proc.returncode}"
            assert time.monotonic() < deadline, "mrta serve did not answer /health"
            try:
                if httpx.get(self.url + "/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.2)
        self.http = httpx.Client(base_url=self.url, timeout=60)

    def kill(self) -> None:
        """SIGKILL: no shutdown code runs, no buffer is flushed."""
        self.http.close()
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)
        assert self.proc.returncode == -signal.SIGKILL

    def get(self, path: str) -> Any:
        r = self.http.get(path)
        assert r.status_code == 200, r.text
        return r.json()


@pytest.fixture
def servers() -> Iterator[list[Server]]:
    """Servers started by a test; any still alive at its end is killed."""
    started: list[Server] = []
    yield started
    for s in started:
        if s.proc.poll() is None:
            s.kill()


def _start(servers: list[Server], db: Path) -> Server:
    server = Server(db)
    servers.append(server)
    return server


def _statuses(state: dict[str, Any]) -> dict[str, str]:
    return {t["id"]: t["status"] for t in state["tasks"]}


def test_five_tasks_and_a_job_plan_survive_kill_9(
    servers: list[Server], tmp_path: Path, paper10: dict[str, Any]
) -> None:
    """A fleet of 5 tasks and a finished job; SIGKILL; the same tasks, statuses and plan."""
    db = tmp_path / "serve.db"
    s = _start(servers, db)
    fleet = s.http.post("/fleets", json={"robots": ROBOTS, "map": None}).json()
    fid = fleet["id"]
    for k in range(5):
        assert s.http.post(f"/fleets/{fid}/tasks", json=_task(f"t{k}", k)).status_code == 201
    assert s.http.post(f"/fleets/{fid}/robots/r2/fail").status_code == 200
    job = s.http.post("/jobs", json={"instance": paper10, "solver": "milp"}).json()
    while (done := s.get(f"/jobs/{job['id']}"))["status"] != "done":
        time.sleep(0.05)
    before = s.get(f"/fleets/{fid}")
    s.kill()
    s = _start(servers, db)
    assert s.get("/health")["restored"] == {"fleets": 1, "tasks": 5, "jobs": 1, "interrupted": 0}
    after = s.get(f"/fleets/{fid}")
    assert _statuses(after) == _statuses(before) and len(after["tasks"]) == 5
    assert after["plan"] == before["plan"] and after["robots"] == before["robots"]
    assert s.get(f"/jobs/{job['id']}")["result"] == done["result"]


def test_sixteen_writers_killed_mid_stream_lose_nothing(
    servers: list[Server], tmp_path: Path
) -> None:
    """16 clients add tasks; SIGKILL after ~2 s: every task answered 2xx is there, once."""
    db = tmp_path / "serve.db"
    s = _start(servers, db)
    fid = s.http.post(
        "/fleets", json={"robots": ROBOTS, "map": None, "policy": "insertion"}
    ).json()["id"]
    acked: list[str] = []
    stop = threading.Event()

    def client(c: int) -> None:
        with httpx.Client(base_url=s.url, timeout=30) as http:
            k = 0
            while not stop.is_set():
                tid = f"c{c}-{k}"
                try:
                    r = http.post(f"/fleets/{fid}/tasks", json=_task(tid, 16 * k + c))
                except httpx.TransportError:
                    return  # the server died before answering: not acknowledged
                if r.status_code == 201:
                    acked.append(tid)
                k += 1

    # a first task warms the fleet up (on a busy machine the first insertion is slow)
    assert s.http.post(f"/fleets/{fid}/tasks", json=_task("warm", 0)).status_code == 201
    acked.append("warm")
    threads = [threading.Thread(target=client, args=(c,)) for c in range(16)]
    for t in threads:
        t.start()
    time.sleep(2.0)
    deadline = time.monotonic() + 60
    while len(acked) < 2 and time.monotonic() < deadline:  # kill mid-stream, not before it
        time.sleep(0.05)
    s.kill()
    stop.set()
    for t in threads:
        t.join(timeout=60)
    assert len(acked) >= 2
    s = _start(servers, db)
    ids = [t["id"] for t in s.get(f"/fleets/{fid}")["tasks"]]
    assert len(ids) == len(set(ids))  # none twice
    assert set(acked) <= set(ids)  # 0 lost
    print(f"{len(acked)} acknowledged, {len(ids)} restored")


def test_a_driving_fleet_killed_resumes_without_loss(servers: list[Server], tmp_path: Path) -> None:
    """Robots driving; SIGKILL; restart paused; resume: delivered stay delivered, all get done."""
    db = tmp_path / "serve.db"
    s = _start(servers, db)
    tasks = [_task(f"t{k}", k) for k in range(9)]
    body = {"robots": ROBOTS, "map": None, "tasks": tasks, "speed": 20, "policy": "insertion"}
    fid = s.http.post("/fleets", json=body).json()["id"]
    s.http.post(f"/fleets/{fid}/start")
    deadline = time.monotonic() + 60
    while True:
        seen = s.get(f"/fleets/{fid}")
        delivered = {t for t, st in _statuses(seen).items() if st == "delivered"}
        if len(delivered) >= 2:
            break
        assert time.monotonic() < deadline, "nothing was delivered"
        time.sleep(0.1)
    s.kill()
    s = _start(servers, db)
    after = s.get(f"/fleets/{fid}")
    assert after["running"] is False and after["time"] >= seen["time"]
    st = _statuses(after)
    assert sorted(st) == sorted(t["id"] for t in tasks) and len(after["tasks"]) == len(tasks)
    assert all(st[t] == "delivered" for t in delivered)
    s.http.post(f"/fleets/{fid}/start")
    deadline = time.monotonic() + 120
    while (m := s.get(f"/fleets/{fid}")["metrics"])["num_delivered"] < len(tasks):
        assert time.monotonic() < deadline
        time.sleep(0.2)
    final = s.get(f"/fleets/{fid}")
    assert m["num_released"] == len(tasks) and len(final["tasks"]) == len(tasks)
    for t in final["tasks"]:
        if t["id"] in delivered:  # delivered once, at the time seen before the kill
            assert t["dropoff_s"] <= seen["time"]


@pytest.mark.parametrize("kind", ["truncated", "random-bytes", "other-version"])
def test_a_bad_store_file_exits_2_in_one_line(tmp_path: Path, kind: str) -> None:
    """mrta serve --db on a truncated, random or newer-schema file: exit 2, one line, unchanged."""
    import contextlib
    import sqlite3

    from mrta.store import SCHEMA_VERSION, Store

    db = tmp_path / "serve.db"
    if kind == "random-bytes":
        db.write_bytes(os.urandom(10_000))
    else:
        with Store.open(db) as st:
            for k in range(40):
                st.save_job(f"j{k}", {"instance": "x" * 500}, "done", created=float(k))
        if kind == "truncated":
            db.write_bytes(db.read_bytes()[:5000])
        else:
            with contextlib.closing(sqlite3.connect(db)) as c:
                c.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    before = db.read_bytes()
    env = {**os.environ, "PYTHONPATH": SRC}
    r = subprocess.run(
        [sys.executable, "-m", "mrta", "serve", "--port", "0", "--db", str(db)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and str(db) in r.stderr
    assert db.read_bytes() == before


def test_a_second_server_on_the_same_store_is_refused(
    servers: list[Server], tmp_path: Path
) -> None:
    """While a server holds the store, another one on it exits 2 naming the file and the pid."""
    db = tmp_path / "serve.db"
    s = _start(servers, db)
    env = {**os.environ, "PYTHONPATH": SRC}
    r = subprocess.run(
        [sys.executable, "-m", "mrta", "serve", "--port", "0", "--db", str(db)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert f"store {db} is in use by another process (pid {s.proc.pid})" in r.stderr
