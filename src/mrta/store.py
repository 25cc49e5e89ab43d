"""Durable state of the live interfaces: fleets, tasks and their history, plans, jobs.

A :class:`Store` is one SQLite file (the standard library's :mod:`sqlite3`)
in WAL mode, written by one process at a time. The HTTP service, the ROS 2
node (and any other interface on a :class:`~mrta.dispatch.Dispatcher`) write
through it *before* they answer, so what they acknowledged survives a crash
of the process. The dispatcher knows nothing of it: an interface hands over
:meth:`mrta.dispatch.Dispatcher.snapshot` (plain data) with what it needs
itself, and takes it back with :meth:`~mrta.dispatch.Dispatcher.restore`.

What is kept (schema version :data:`SCHEMA_VERSION`, in ``PRAGMA user_version``):

- ``fleets``: one row per fleet: the interface that owns it (``kind``), how
  to rebuild it (``spec``: robots, objective, policy, map, ...) and its last
  committed state (the dispatcher's snapshot, less its tasks, plus the
  interface's extras);
- ``tasks`` and ``task_history``: every task of a fleet as it stands (its
  entry of the snapshot, rewritten only when it changed), and one row for
  each status it went through (time, robot);
- ``robot_events``: every failure and recovery of a robot (time, position);
- ``plans``: each fleet's current routes and schedule;
- ``jobs``: asynchronous solves: request, status, times, plan or error.

Opening a file checks it without writing to it: a file that is not SQLite,
is truncated or damaged, belongs to another program, or carries a schema
version this mrta does not know is refused with one line
(:class:`StoreError`) and left exactly as it was. An older mrta schema is
migrated in one transaction. A file held by another running process is
refused too (an advisory ``flock`` next to SQLite's own locks, so that
``sqlite3 FILE ".backup COPY"`` still works while a server runs).

Examples
--------
>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "state.db"
>>> with Store.open(path) as store:
...     store.save_job("j1", {"solver": "greedy"}, "queued", created=0.0)
...     [j.status for j in store.jobs()]
['queued']
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sqlite3
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrta.errors import InputError

#: Schema version this mrta writes (``PRAGMA user_version``).
SCHEMA_VERSION = 1
#: ``PRAGMA application_id`` of an mrta store (the bytes "mrta").
APPLICATION_ID = 0x6D727461
#: What ``--db`` takes for no store at all.
MEMORY = ":memory:"
#: SQLite's file header.
_MAGIC = b"SQLite format 3\x00"

_SCHEMA_V1 = """
CREATE TABLE fleets (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    spec TEXT NOT NULL,
    state TEXT NOT NULL,
    time_s REAL NOT NULL,
    created REAL NOT NULL,
    updated REAL NOT NULL
);
CREATE TABLE tasks (
    fleet TEXT NOT NULL REFERENCES fleets(id) ON DELETE CASCADE,
    id TEXT NOT NULL,
    seq INTEGER NOT NULL,
    state TEXT NOT NULL,
    status TEXT NOT NULL,
    robot TEXT,
    release_s REAL,
    updated REAL NOT NULL,
    PRIMARY KEY (fleet, id)
);
CREATE TABLE task_history (
    n INTEGER PRIMARY KEY AUTOINCREMENT,
    fleet TEXT NOT NULL REFERENCES fleets(id) ON DELETE CASCADE,
    task TEXT NOT NULL,
    status TEXT NOT NULL,
    robot TEXT,
    time_s REAL NOT NULL,
    wall REAL NOT NULL
);
CREATE INDEX task_history_of ON task_history (fleet, task);
CREATE TABLE robot_events (
    n INTEGER PRIMARY KEY AUTOINCREMENT,
    fleet TEXT NOT NULL REFERENCES fleets(id) ON DELETE CASCADE,
    robot TEXT NOT NULL,
    event TEXT NOT NULL,
    time_s REAL NOT NULL,
    position TEXT,
    wall REAL NOT NULL
);
CREATE TABLE plans (
    fleet TEXT PRIMARY KEY REFERENCES fleets(id) ON DELETE CASCADE,
    routes TEXT NOT NULL,
    schedule TEXT NOT NULL,
    time_s REAL NOT NULL
);
CREATE TABLE jobs (
    id TEXT PRIMARY KEY,
    request TEXT NOT NULL,
    status TEXT NOT NULL,
    created REAL NOT NULL,
    started REAL,
    finished REAL,
    result TEXT,
    error TEXT
);
"""

#: ``MIGRATIONS[v]`` takes a store from schema ``v`` to ``v + 1`` (SQL, run in one transaction).
MIGRATIONS: tuple[str, ...] = (_SCHEMA_V1,)


class StoreError(InputError):
    """A store file that cannot be used as it is; the message is one line naming it."""


@dataclass(frozen=True)
class StoredFleet:
    """A fleet as last committed.

    Attributes
    ----------
    id
        Its id.
    kind
        The interface that owns it (``"serve"``, ``"ros"``, ...).
    spec
        What the interface needs to rebuild it (robots, objective, policy, map, ...).
    state
        The interface's state: the dispatcher's snapshot under ``"dispatcher"``
        and whatever else the interface keeps.
    """

    id: str
    kind: str
    spec: dict[str, Any]
    state: dict[str, Any]

    @property
    def num_tasks(self) -> int:
        """Tasks of the fleet (every status)."""
        return len(self.state.get("dispatcher", {}).get("tasks", []))


@dataclass(frozen=True)
class StoredJob:
    """An asynchronous solve as last committed (``request`` as the interface wrote it)."""

    id: str
    request: dict[str, Any]
    status: str
    created: float
    started: float | None
    finished: float | None
    result: dict[str, Any] | None
    error: dict[str, Any] | None


def _dumps(data: Any) -> str:
    # inf (an ETA never reached) is written as Infinity and read back as inf
    return json.dumps(data, separators=(",", ":"))


def _holder(path: Path) -> str:
    """`` (pid N)`` of the process holding an flock on ``path``, if /proc/locks says."""
    try:
        inode = os.stat(path).st_ino
        for line in Path("/proc/locks").read_text().splitlines():
            parts = line.split()
            if len(parts) >= 6 and parts[1] == "FLOCK" and parts[5].endswith(f":{inode}"):
                return f" (pid {parts[4]})"
    except (OSError, IndexError):
        pass
    return ""


def check_file(path: Path) -> None:
    """Refuse, with one line, a file that is not an intact SQLite database; never write to it.

    An empty file passes (it becomes a new store).

    Raises
    ------
    StoreError
        If ``path`` is a folder, unreadable, not SQLite or shorter than its header says.
    """
    if path.is_dir():
        raise StoreError(f"store {path} is a folder, not a database file")
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(100)
    except OSError as exc:
        raise StoreError(f"store {path} cannot be read: {exc.strerror}") from None
    if size == 0:
        return
    if not head.startswith(_MAGIC) and not _MAGIC.startswith(head):
        raise StoreError(
            f"store {path} is not an SQLite database (it does not start with SQLite's header); "
            "it was left as it is"
        )
    if len(head) < 100:
        raise StoreError(
            f"store {path} is truncated: {size} bytes, shorter than SQLite's 100-byte header; "
            "it was left as it is"
        )
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    pages = int.from_bytes(head[28:32], "big")
    valid = head[24:28] == head[92:96]  # the header's page count is current
    if page < 512 or page & (page - 1):
        raise StoreError(f"store {path} is damaged: page size {page} in its header")
    if size % page or (valid and pages and size < pages * page):
        expected = f"{pages * page} bytes" if valid else f"a multiple of {page} bytes"
        raise StoreError(
            f"store {path} is truncated: {size} bytes where its header says {expected}; "
            "it was left as it is"
        )


class Store:
    """One SQLite store file, held by this process alone. Thread-safe.

    Open it with :meth:`open`. Every ``save_*`` and ``delete_*`` call is one
    transaction, committed (``synchronous=FULL``: on disk) when it returns.
    """

    def __init__(self, path: Path, conn: sqlite3.Connection, lock_fd: int) -> None:
        self.path = path
        self._conn = conn
        self._lock_fd = lock_fd
        self._lock = threading.Lock()
        # last committed entry of each task, failures of each robot and plan, per fleet
        self._known: dict[str, dict[str, dict[str, Any]]] = {}
        self._failures: dict[str, dict[str, list[list[Any]]]] = {}
        self._plans: dict[str, tuple[Any, Any]] = {}
        self.migrated_from: int | None = None

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> Store:
        """Open (or create) the store at ``path``; migrate an older schema.

        Raises
        ------
        StoreError
            If the file is not an intact mrta store of a known schema version,
            or another process holds it. The file is then left as it was.
        """
        p = Path(path).expanduser().absolute()
        if str(path) == MEMORY:
            raise StoreError(f"{MEMORY} means no store; open a file path")
        if not p.parent.is_dir():
            raise StoreError(f"store {p}: folder {p.parent} does not exist")
        if p.exists():
            check_file(p)
        try:
            fd = os.open(p, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StoreError(f"store {p} cannot be opened: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise StoreError(
                f"store {p} is in use by another process{_holder(p)} (a running mrta serve "
                "or mrta ros run?); stop it or give another --db"
            ) from None
        # fd stays open while SQLite works on the file: closing any descriptor of it
        # would drop SQLite's own POSIX locks (see SQLite's "How To Corrupt" page)
        conn: sqlite3.Connection | None = None
        try:
            version = cls._inspect(p)
            conn = sqlite3.connect(p, isolation_level=None, check_same_thread=False)
            store = cls(p, conn, fd)
            store._configure()
            if version < SCHEMA_VERSION:
                store._migrate(version)
                store.migrated_from = version if version else None
        except BaseException:
            if conn is not None:
                with contextlib.suppress(sqlite3.Error):
                    conn.close()
            os.close(fd)
            raise
        return store

    @staticmethod
    def _inspect(p: Path) -> int:
        """Schema version of the file at ``p``, read without writing (0: a new store)."""
        # Without a write-ahead log beside it the file alone is the database: read it as
        # immutable, so that not even SQLite's -wal and -shm files appear next to it.
        wal = p.with_name(p.name + "-wal").exists()
        try:
            ro = sqlite3.connect(f"{p.as_uri()}?{'mode=ro' if wal else 'immutable=1'}", uri=True)
        except sqlite3.Error as exc:
            raise StoreError(f"store {p} cannot be opened: {exc}") from None
        try:
            check = ro.execute("PRAGMA quick_check").fetchone()[0]
            if check != "ok":
                raise StoreError(f"store {p} is damaged ({check}); it was left as it is")
            version = int(ro.execute("PRAGMA user_version").fetchone()[0])
            app = int(ro.execute("PRAGMA application_id").fetchone()[0])
            tables = [r[0] for r in ro.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"store {p} is damaged ({exc}); it was left as it is") from None
        finally:
            ro.close()
        if tables and app != APPLICATION_ID:
            shown = ", ".join(sorted(tables)[:5])
            raise StoreError(
                f"store {p} is an SQLite database of another program (tables {shown}), "
                "not an mrta store; it was left as it is"
            )
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"store {p} has schema version {version}; this mrta knows versions up to "
                f"{SCHEMA_VERSION} (was it written by a newer mrta?); it was left as it is"
            )
        return version

    def _configure(self) -> None:
        c = self._conn
        c.execute("PRAGMA busy_timeout = 5000")
        mode = c.execute("PRAGMA journal_mode = WAL").fetchone()[0]
        if str(mode).lower() != "wal":
            raise StoreError(f"store {self.path}: SQLite cannot use WAL here (got {mode!r})")
        c.execute("PRAGMA synchronous = FULL")
        c.execute("PRAGMA foreign_keys = ON")

    def _migrate(self, version: int) -> None:
        c = self._conn
        c.execute("BEGIN IMMEDIATE")
        try:
            for v in range(version, SCHEMA_VERSION):
                for statement in _statements(MIGRATIONS[v]):
                    c.execute(statement)
            c.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            c.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            c.execute("COMMIT")
        except BaseException:
            c.execute("ROLLBACK")
            raise

    def close(self) -> None:
        """Commit nothing more; checkpoint the WAL into the file and let go of it."""
        with self._lock:
            if self._lock_fd < 0:
                return
            with contextlib.suppress(sqlite3.Error):
                self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            self._conn.close()
            os.close(self._lock_fd)
            self._lock_fd = -1

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def version(self) -> int:
        """The schema version of the file."""
        with self._lock:
            return int(self._conn.execute("PRAGMA user_version").fetchone()[0])

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            if self._lock_fd < 0:
                raise StoreError(f"store {self.path} is closed")
            c = self._conn
            c.execute("BEGIN IMMEDIATE")
            try:
                yield c
            except BaseException:
                c.execute("ROLLBACK")
                raise
            c.execute("COMMIT")

    # ------------------------------------------------------------------- fleets
    def save_fleet(
        self,
        fleet_id: str,
        kind: str,
        spec: Mapping[str, Any],
        state: Mapping[str, Any],
    ) -> None:
        """Commit a fleet's state: the fleet row, its changed tasks, failures and plan.

        ``state["dispatcher"]`` is a :meth:`~mrta.dispatch.Dispatcher.snapshot`;
        the rest of ``state`` is the interface's own. Each task is a row of its
        own, written only when it changed since the last call (so a save costs
        what changed, not the whole fleet); a task whose status or robot
        changed also gets a history row.
        """
        snap = state["dispatcher"]
        now = time.time()
        t = float(snap["time"])
        known = self._known.setdefault(fleet_id, {})
        rows, history = [], []
        current = set()
        for seq, entry in enumerate(snap["tasks"]):
            tid = entry["task"]["id"]
            current.add(tid)
            old = known.get(tid)
            if old == entry:
                continue
            mark = (entry["status"], entry["robot"] or entry.get("owner"))
            rows.append(
                (fleet_id, tid, seq, _dumps(entry), mark[0], mark[1], entry["release_s"], now)
            )
            if old is None or (old["status"], old["robot"] or old.get("owner")) != mark:
                history.append((fleet_id, tid, mark[0], mark[1], t, now))
        gone = [(fleet_id, tid) for tid in known if tid not in current]
        failures = self._failures.setdefault(fleet_id, {})
        events = []
        for r in snap["robots"]:
            old_failures = failures.get(r["id"], [])
            for k, (down, up) in enumerate(r["failures"]):
                was = old_failures[k] if k < len(old_failures) else [None, None]
                if was[0] is None:
                    events.append((fleet_id, r["id"], "failed", down, _dumps(r["position"]), now))
                if up is not None and was[1] is None:
                    events.append((fleet_id, r["id"], "recovered", up, _dumps(r["position"]), now))
        routes = {
            r["id"]: ([r["carrying"]] if r["carrying"] else []) + r["route"] for r in snap["robots"]
        }
        plan = (routes, snap["schedule"])
        fleet_state = {**state, "dispatcher": {**snap, "tasks": None}}  # tasks: in their rows
        with self._transaction() as c:
            c.execute(
                "INSERT INTO fleets (id, kind, spec, state, time_s, created, updated) "
                "VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT (id) DO UPDATE SET "
                "kind = excluded.kind, spec = excluded.spec, state = excluded.state, "
                "time_s = excluded.time_s, updated = excluded.updated",
                (fleet_id, kind, _dumps(spec), _dumps(fleet_state), t, now, now),
            )
            c.executemany(
                "INSERT INTO tasks (fleet, id, seq, state, status, robot, release_s, updated) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (fleet, id) DO UPDATE SET "
                "seq = excluded.seq, state = excluded.state, status = excluded.status, "
                "robot = excluded.robot, updated = excluded.updated",
                rows,
            )
            c.executemany("DELETE FROM tasks WHERE fleet = ? AND id = ?", gone)
            c.executemany(
                "INSERT INTO task_history (fleet, task, status, robot, time_s, wall) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                history,
            )
            c.executemany(
                "INSERT INTO robot_events (fleet, robot, event, time_s, position, wall) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                events,
            )
            if self._plans.get(fleet_id) != plan:
                c.execute(
                    "INSERT INTO plans (fleet, routes, schedule, time_s) VALUES (?, ?, ?, ?) "
                    "ON CONFLICT (fleet) DO UPDATE SET routes = excluded.routes, "
                    "schedule = excluded.schedule, time_s = excluded.time_s",
                    (fleet_id, _dumps(routes), _dumps(snap["schedule"]), t),
                )
        # only once committed: what a rolled-back save held is written again next time
        for entry in snap["tasks"]:
            known[entry["task"]["id"]] = entry
        for tid in [g[1] for g in gone]:
            del known[tid]
        for r in snap["robots"]:
            failures[r["id"]] = [list(f) for f in r["failures"]]
        self._plans[fleet_id] = plan

    def delete_fleet(self, fleet_id: str) -> None:
        """Forget a fleet with its tasks, history, robot events and plan."""
        with self._transaction() as c:
            c.execute("DELETE FROM fleets WHERE id = ?", (fleet_id,))
        self._known.pop(fleet_id, None)
        self._failures.pop(fleet_id, None)
        self._plans.pop(fleet_id, None)

    def fleets(self, kind: str | None = None) -> list[StoredFleet]:
        """Every stored fleet (of ``kind``, if given), oldest first, its tasks in order.

        Raises
        ------
        StoreError
            If a row cannot be read back (its JSON is damaged).
        """
        query = "SELECT id, kind, spec, state FROM fleets"
        args: tuple[Any, ...] = ()
        if kind is not None:
            query, args = query + " WHERE kind = ?", (kind,)
        with self._lock:
            rows = self._conn.execute(query + " ORDER BY created, id", args).fetchall()
            tasks = self._conn.execute(
                "SELECT fleet, state FROM tasks ORDER BY fleet, seq"
            ).fetchall()
        by_fleet: dict[str, list[dict[str, Any]]] = {}
        for fid, text in tasks:
            by_fleet.setdefault(fid, []).append(self._load(text, f"a task of fleet {fid}"))
        out = []
        for fid, k, spec, text in rows:
            state = self._load(text, f"fleet {fid}")
            entries = by_fleet.get(fid, [])
            if isinstance(state.get("dispatcher"), dict):
                state["dispatcher"]["tasks"] = entries
            out.append(StoredFleet(fid, k, self._load(spec, f"fleet {fid}"), state))
            self._known[fid] = {e["task"]["id"]: e for e in entries}
            snap = state.get("dispatcher", {})
            self._failures[fid] = {
                r["id"]: [list(x) for x in r.get("failures", [])] for r in snap.get("robots", [])
            }
        return out

    def history(self, fleet_id: str, task_id: str | None = None) -> list[dict[str, Any]]:
        """Status changes of a fleet's tasks (of ``task_id`` only, if given), in order."""
        query = "SELECT task, status, robot, time_s, wall FROM task_history WHERE fleet = ?"
        args: tuple[Any, ...] = (fleet_id,)
        if task_id is not None:
            query, args = query + " AND task = ?", (fleet_id, task_id)
        with self._lock:
            rows = self._conn.execute(query + " ORDER BY n", args).fetchall()
        return [
            dict(zip(("task", "status", "robot", "time_s", "wall"), r, strict=True)) for r in rows
        ]

    def robot_events(self, fleet_id: str) -> list[dict[str, Any]]:
        """Failures and recoveries of a fleet's robots, in order."""
        with self._lock:
            rows = self._conn.execute(
                "SELECT robot, event, time_s, position FROM robot_events WHERE fleet = ? "
                "ORDER BY n",
                (fleet_id,),
            ).fetchall()
        return [
            {"robot": r, "event": e, "time_s": t, "position": json.loads(p)} for r, e, t, p in rows
        ]

    def plan(self, fleet_id: str) -> dict[str, Any] | None:
        """A fleet's committed routes and schedule, or ``None``."""
        with self._lock:
            row = self._conn.execute(
                "SELECT routes, schedule, time_s FROM plans WHERE fleet = ?", (fleet_id,)
            ).fetchone()
        if row is None:
            return None
        return {"routes": json.loads(row[0]), "schedule": json.loads(row[1]), "time_s": row[2]}

    # --------------------------------------------------------------------- jobs
    def save_job(
        self,
        job_id: str,
        request: Mapping[str, Any],
        status: str,
        *,
        created: float,
        started: float | None = None,
        finished: float | None = None,
        result: Mapping[str, Any] | None = None,
        error: Mapping[str, Any] | None = None,
    ) -> None:
        """Commit a job as it stands now (inserted or replaced)."""
        with self._transaction() as c:
            c.execute(
                "INSERT OR REPLACE INTO jobs "
                "(id, request, status, created, started, finished, result, error) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    job_id,
                    _dumps(request),
                    status,
                    created,
                    started,
                    finished,
                    None if result is None else _dumps(result),
                    None if error is None else _dumps(error),
                ),
            )

    def delete_jobs(self, job_ids: Sequence[str]) -> None:
        """Forget jobs."""
        with self._transaction() as c:
            c.executemany("DELETE FROM jobs WHERE id = ?", [(j,) for j in job_ids])

    def jobs(self) -> list[StoredJob]:
        """Every stored job, oldest first.

        Raises
        ------
        StoreError
            If a row cannot be read back.
        """
        with self._lock:
            rows = self._conn.execute(
                "SELECT id, request, status, created, started, finished, result, error "
                "FROM jobs ORDER BY created, id"
            ).fetchall()
        out = []
        for jid, req, status, created, started, finished, result, error in rows:
            where = f"job {jid}"
            out.append(
                StoredJob(
                    jid,
                    self._load(req, where),
                    status,
                    created,
                    started,
                    finished,
                    None if result is None else self._load(result, where),
                    None if error is None else self._load(error, where),
                )
            )
        return out

    def _load(self, text: str, where: str) -> Any:
        try:
            return json.loads(text)
        except ValueError as exc:
            raise StoreError(f"store {self.path}: {where} cannot be read back ({exc})") from None


def _statements(script: str) -> list[str]:
    """The SQL statements of ``script`` (no statement of ours holds a ``;``)."""
    return [s.strip() for s in script.split(";") if s.strip()]


def open_store(spec: str | None) -> Store | None:
    """The store named by ``--db``: ``None`` for :data:`MEMORY` or ``None``, else the file's.

    Raises
    ------
    StoreError
        As :meth:`Store.open`.
    """
    if spec is None or spec == MEMORY:
        return None
    return Store.open(spec)


__all__ = [
    "APPLICATION_ID",
    "MEMORY",
    "MIGRATIONS",
    "SCHEMA_VERSION",
    "Store",
    "StoreError",
    "StoredFleet",
    "StoredJob",
    "check_file",
    "open_store",
]
