"""``mrta ros run --db``: a restarted node keeps its open tasks and plans them again."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from helpers import run_mrta
from ros_helpers import ROBOTS, TASKS, Fleet, Ros, ros_or_skip

ros_or_skip()

from mrta.errors import InputError  # noqa: E402
from mrta.ros.node import DispatcherNode  # noqa: E402
from mrta.ros.runtime import child_environment  # noqa: E402
from mrta.store import Store  # noqa: E402

THREE = {t: TASKS[t] for t in ("t0", "t1", "t2")}


def _statuses(fleet: Fleet) -> dict[str, str]:
    return {t["id"]: t["status"] for t in fleet.last().get("tasks", [])}


def test_a_new_node_on_the_store_takes_up_the_open_tasks(ros: Ros, tmp_path: Path) -> None:
    """Tasks answered by one node are in the store; the next node on it plans them again."""
    db = tmp_path / "node.db"
    first = ros.add(DispatcherNode({"robots": list(ROBOTS), "db": str(db)}, context=ros.context))
    fleet = Fleet(ros)
    assert fleet.located()
    for tid, (p, d) in THREE.items():
        fleet.request(tid, p, d)
    assert ros.wait(lambda: set(THREE) <= set(fleet.answers()))
    ros.executor.remove_node(first)
    ros.nodes.remove(first)
    first.destroy_node()  # lets go of the store
    with Store.open(db) as st:  # every answered task was committed
        (stored,) = st.fleets("ros")
        assert {t["task"]["id"] for t in stored.state["dispatcher"]["tasks"]} == set(THREE)
    fleet.assignments.clear()
    second = ros.add(DispatcherNode({"robots": list(ROBOTS), "db": str(db)}, context=ros.context))
    assert set(second._tasks) == set(THREE)  # a repeated request id is refused
    assert fleet.located()
    assert ros.wait(lambda: fleet.covered(set(THREE)))
    assert second.now_s() >= stored.state["dispatcher"]["time"]


def test_a_store_of_other_robots_is_refused(ros: Ros, tmp_path: Path) -> None:
    """A store written for robots r0..r2 is refused by a node for a and b, in one line."""
    db = tmp_path / "node.db"
    node = ros.add(DispatcherNode({"robots": list(ROBOTS), "db": str(db)}, context=ros.context))
    fleet = Fleet(ros)
    assert fleet.located()
    fleet.request("t0", *TASKS["t0"])
    assert ros.wait(lambda: "t0" in fleet.answers())
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()
    with pytest.raises(InputError, match="holds the tasks of robots r0, r1, r2"):
        DispatcherNode({"robots": ["a", "b"], "db": str(db)}, context=ros.context)


def test_ros_run_refuses_a_bad_store_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """mrta ros run --db on random bytes: exit 2, one line, before ROS starts; file unchanged."""
    db = tmp_path / "bad.db"
    db.write_bytes(os.urandom(5000))
    before = db.read_bytes()
    code, _, err = run_mrta(["ros", "run", "--db", str(db)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "not an SQLite database" in err
    assert db.read_bytes() == before


@pytest.fixture
def processes() -> Iterator[list[subprocess.Popen[str]]]:
    """Child processes of a test; any still running at its end is killed."""
    procs: list[subprocess.Popen[str]] = []
    yield procs
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()


def _spawn(procs: list[subprocess.Popen[str]], args: list[str], domain: int) -> Any:
    p = subprocess.Popen(
        [sys.executable, "-m", "mrta.ros", *args],
        env=child_environment(domain),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    procs.append(p)
    return p


@pytest.mark.slow
def test_a_killed_node_restarted_on_its_store_gets_the_tasks_delivered(
    ros: Ros, ros_domain: int, tmp_path: Path, processes: list[subprocess.Popen[str]]
) -> None:
    """3 fake robots, 3 answered tasks; SIGKILL the node; restart: the 3 are delivered."""
    db = tmp_path / "node.db"
    for r, (x, y) in ROBOTS.items():
        _spawn(processes, ["fake-robot", r, "--start", f"{x},{y}", "--speed", "0.5"], ros_domain)
    node = _spawn(processes, ["run", "--robots", ",".join(ROBOTS), "--db", str(db)], ros_domain)
    fleet = Fleet(ros)
    assert ros.wait(lambda: bool(fleet.assignments), 120), "the node never started dispatching"
    for tid, (p, d) in THREE.items():
        fleet.request(tid, p, d)
    assert ros.wait(lambda: set(THREE) <= set(fleet.answers()), 120)
    assert all(fleet.answers()[t]["accepted"] for t in THREE)
    assert not any(s == "delivered" for s in _statuses(fleet).values())
    os.kill(node.pid, signal.SIGKILL)
    node.wait(timeout=30)
    fleet.assignments.clear()
    _spawn(processes, ["run", "--robots", ",".join(ROBOTS), "--db", str(db)], ros_domain)

    def delivered() -> bool:
        st = _statuses(fleet)
        return set(THREE) <= set(st) and all(st[t] == "delivered" for t in THREE)

    assert ros.wait(delivered, 180), json.dumps(fleet.last())[:2000]
    assert sorted(_statuses(fleet)) == sorted(THREE)  # none lost, none twice
    print(f"delivered after the restart at {time.strftime('%X')}")
