"""The SQLite store: what it keeps, what it refuses to open (and leaves as it was)."""

from __future__ import annotations

import contextlib
import os
import sqlite3
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from mrta import store as store_module
from mrta.dispatch import Dispatcher
from mrta.problem import Robot, Task
from mrta.store import SCHEMA_VERSION, Store, StoreError, open_store


def _dispatcher() -> Dispatcher:
    robots = [Robot("a", (0, 0), speed=1.0), Robot("b", (10, 0), speed=1.0)]
    return Dispatcher(robots, policy="insertion")


def _state(d: Dispatcher) -> dict[str, Any]:
    return {"dispatcher": d.snapshot(), "extra": [1, 2]}


def test_a_fleet_round_trip_with_history_failures_and_plan(tmp_path: Path) -> None:
    """Saved states come back; history grows only on changes; failures and plan are recorded."""
    d = _dispatcher()
    d.release_many([Task("t0", (1, 0), (2, 0)), Task("t1", (9, 0), (9, 5))], 0.0)
    path = tmp_path / "s.db"
    with Store.open(path) as st:
        st.save_fleet("f", "serve", {"robots": 2}, _state(d))
        st.save_fleet("f", "serve", {"robots": 2}, _state(d))  # nothing changed
        assert [h["status"] for h in st.history("f")] == ["assigned", "assigned"]
        d.reached_pickup("a", "t0", 1.0)
        d.delivered("a", "t0", 2.0)
        d.fail("b", 3.0)
        st.save_fleet("f", "serve", {"robots": 2}, _state(d))
        d.recover("b", 4.0)
        st.save_fleet("f", "serve", {"robots": 2}, _state(d))
        assert [h["status"] for h in st.history("f", "t0")] == ["assigned", "delivered"]
        assert [(e["robot"], e["event"], e["time_s"]) for e in st.robot_events("f")] == [
            ("b", "failed", 3.0),
            ("b", "recovered", 4.0),
        ]
        plan = st.plan("f")
        assert plan is not None and plan["routes"] == {k: list(v) for k, v in d.plan.routes.items()}
    with Store.open(path) as st:
        (fleet,) = st.fleets("serve")
        assert st.fleets("ros") == []
        assert (fleet.id, fleet.spec, fleet.state["extra"], fleet.num_tasks) == (
            "f",
            {"robots": 2},
            [1, 2],
            2,
        )
        again = _dispatcher()
        again.restore(fleet.state["dispatcher"])
        assert again.state() == d.state()
        st.save_fleet("f", "serve", {}, _state(d))  # known after the restart: no new history
        assert len(st.history("f")) == 4
        st.delete_fleet("f")
        assert st.fleets() == [] and st.history("f") == [] and st.plan("f") is None


def test_jobs_round_trip_and_deletion(tmp_path: Path) -> None:
    """A job's request, status, times, plan or error come back as saved."""
    with Store.open(tmp_path / "s.db") as st:
        st.save_job("j1", {"solver": "greedy"}, "queued", created=1.0)
        st.save_job("j2", {"solver": "milp"}, "failed", created=2.0, error={"error": "x"})
        st.save_job("j1", {"solver": "greedy"}, "done", created=1.0, started=1.5, finished=2.5,
                    result={"routes": {"r0": ["t0"]}})  # fmt: skip
        jobs = st.jobs()
        assert [(j.id, j.status) for j in jobs] == [("j1", "done"), ("j2", "failed")]
        assert jobs[0].result == {"routes": {"r0": ["t0"]}} and jobs[0].finished == 2.5
        assert jobs[1].error == {"error": "x"} and jobs[1].result is None
        st.delete_jobs(["j1"])
        assert [j.id for j in st.jobs()] == ["j2"]


def test_a_new_or_empty_file_becomes_a_store_in_wal_mode(tmp_path: Path) -> None:
    """An empty file is taken as a new store, WAL journal, current schema version."""
    path = tmp_path / "empty.db"
    path.touch()
    with Store.open(path) as st:
        assert st.version == SCHEMA_VERSION and st.migrated_from is None
    with sqlite3.connect(path) as c:
        assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert c.execute("PRAGMA application_id").fetchone()[0] == store_module.APPLICATION_ID
    assert open_store(":memory:") is None and open_store(None) is None


def _valid_store(path: Path) -> bytes:
    d = _dispatcher()
    d.release(Task("t0", (1, 0), (2, 0)), 0.0)
    with Store.open(path) as st:
        for k in range(30):  # a few pages
            st.save_fleet(f"f{k}", "serve", {"k": k}, _state(d))
    return path.read_bytes()


def _other_version(path: Path) -> None:
    _valid_store(path)
    with contextlib.closing(sqlite3.connect(path)) as c:
        c.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 6}")


def _foreign(path: Path) -> None:
    with contextlib.closing(sqlite3.connect(path)) as c:
        c.execute("CREATE TABLE invoices (n INTEGER)")
        c.commit()


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda p: p.write_bytes(os.urandom(8192)), "not an SQLite database"),
        (lambda p: p.write_bytes(_valid_store(p)[:6000]), "is truncated"),
        (lambda p: p.write_bytes(_valid_store(p)[:50]), "is truncated"),
        (_other_version, f"schema version {SCHEMA_VERSION + 6}"),
        (_foreign, r"another program \(tables invoices\)"),
    ],
    ids=["random-bytes", "truncated", "truncated-header", "other-version", "foreign"],
)
def test_a_bad_file_is_refused_in_one_line_and_left_as_it_was(
    tmp_path: Path, make: Any, words: str
) -> None:
    """Random bytes, a cut file, a newer schema, another program's database: StoreError."""
    path = tmp_path / "bad.db"
    make(path)
    before = path.read_bytes()
    with pytest.raises(StoreError, match=words) as info:
        Store.open(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.db"]


def test_a_damaged_page_is_refused(tmp_path: Path) -> None:
    """A file whose header is intact but whose pages are garbage is 'damaged'."""
    path = tmp_path / "s.db"
    data = bytearray(_valid_store(path))
    data[4096:] = os.urandom(len(data) - 4096)
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="damaged"):
        Store.open(path)
    assert path.read_bytes() == bytes(data)


def test_a_store_held_by_another_process_is_refused(tmp_path: Path) -> None:
    """While one process holds the store, opening it elsewhere names the file and the holder."""
    path = tmp_path / "s.db"
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time; from mrta.store import Store; s = Store.open(sys.argv[1]); "
         "print('open', flush=True); time.sleep(60)", str(path)],
        stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": "src"},
    )  # fmt: skip
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "open"
        with pytest.raises(StoreError, match=f"in use by another process \\(pid {holder.pid}\\)"):
            Store.open(path)
    finally:
        holder.kill()
        holder.wait()
    Store.open(path).close()  # a killed holder lets go of it


def test_an_older_schema_is_migrated_in_one_transaction(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A version-1 file opened by a version-2 mrta gets the migration; its rows stay."""
    path = tmp_path / "s.db"
    with Store.open(path) as st:
        st.save_job("j1", {"solver": "greedy"}, "done", created=1.0)
    v2 = "ALTER TABLE jobs ADD COLUMN owner TEXT; CREATE INDEX jobs_by_status ON jobs (status)"
    monkeypatch.setattr(store_module, "MIGRATIONS", (*store_module.MIGRATIONS, v2))
    monkeypatch.setattr(store_module, "SCHEMA_VERSION", 2)
    with Store.open(path) as st:
        assert st.version == 2 and st.migrated_from == 1
        assert [j.id for j in st.jobs()] == ["j1"]
    broken = "ALTER TABLE jobs ADD COLUMN tag TEXT; THIS IS NOT SQL"
    monkeypatch.setattr(store_module, "MIGRATIONS", (*store_module.MIGRATIONS, broken))
    monkeypatch.setattr(store_module, "SCHEMA_VERSION", 3)
    with pytest.raises(sqlite3.OperationalError):
        Store.open(path)
    with sqlite3.connect(path) as c:  # rolled back: version 2, no half-done column
        assert c.execute("PRAGMA user_version").fetchone()[0] == 2
        assert "tag" not in [r[1] for r in c.execute("PRAGMA table_info(jobs)")]


def test_folders_and_missing_parents_are_refused(tmp_path: Path) -> None:
    """A folder, or a file in a folder that does not exist, is a one-line StoreError."""
    with pytest.raises(StoreError, match="is a folder"):
        Store.open(tmp_path)
    with pytest.raises(StoreError, match="does not exist"):
        Store.open(tmp_path / "nope" / "s.db")
    with pytest.raises(StoreError, match="means no store"):
        Store.open(":memory:")


def test_an_online_backup_while_the_store_is_held(tmp_path: Path) -> None:
    """SQLite's backup API copies a store that a process holds; the copy opens as a store."""
    path = tmp_path / "s.db"
    d = _dispatcher()
    d.release(Task("t0", (1, 0), (2, 0)), 0.0)
    with Store.open(path) as st:
        st.save_fleet("f", "serve", {}, _state(d))
        with (
            contextlib.closing(sqlite3.connect(path)) as src,
            contextlib.closing(sqlite3.connect(tmp_path / "copy.db")) as dst,
        ):
            src.backup(dst)
        st.save_job("j", {}, "queued", created=0.0)  # the holder goes on writing
    with Store.open(tmp_path / "copy.db") as copy:
        assert [f.id for f in copy.fleets()] == ["f"] and copy.jobs() == []
