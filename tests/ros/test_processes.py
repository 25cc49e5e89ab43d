"""``mrta ros run`` and ``mrta ros demo`` as separate processes, talking over DDS."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from helpers import run_mrta
from ros_helpers import TASKS, Fleet, Ros, ros_or_skip, visits

ros_or_skip()

from std_msgs.msg import String  # noqa: E402

from mrta.ros.runtime import child_environment  # noqa: E402

#: Wall-clock seconds a child process may take before the test fails.
PROCESS_TIMEOUT_S = 240


@pytest.fixture
def dispatcher_process(ros_domain: int) -> Iterator[subprocess.Popen[str]]:
    """``python -m mrta.ros run --robots r0,r1,r2`` in a child process, stopped with Ctrl-C."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "mrta.ros", "run", "--robots", "r0,r1,r2"],
        env=child_environment(ros_domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        assert proc.stdout is not None
        print(proc.stdout.read())  # the node's log, shown when the test fails


def test_run_serves_another_process(ros: Ros, dispatcher_process: subprocess.Popen[str]) -> None:
    """Poses + 5 requests from this process: paths on each used robot; bad requests answered."""
    fleet = Fleet(ros)  # waits until the node's subscriptions have matched
    assert fleet.located(60.0), "the node never started dispatching"
    for tid, (p, d) in TASKS.items():
        fleet.request(tid, p, d)
    sent = time.monotonic()
    assert ros.wait(lambda: fleet.covered(set(TASKS)))
    routes = {r: tids for r, tids in fleet.routes().items() if tids}

    def paths_follow_routes() -> bool:
        return all(
            bool(fleet.plans[r]) and visits(fleet, r) == [f"{k}:{t}" for t in tids for k in "pd"]
            for r, tids in routes.items()
        )

    assert ros.wait(paths_follow_routes)
    print(f"paths for {len(routes)} robots {time.monotonic() - sent:.2f} s after the requests")
    fleet.requests.publish(String(data="[1, 2"))
    fleet.request("bad", (float("nan"), 1.0), (2.0, 2.0))
    fleet.request("weld", (1, 1), (2, 2), skills=["weld"])
    fleet.request("late", (3.0, 3.0), (4.0, 4.0))
    assert ros.wait(lambda: {None, "bad", "weld", "late"} <= set(fleet.answers()))
    answers = fleet.answers()
    assert not answers[None]["accepted"] and not answers["bad"]["accepted"]
    assert not answers["weld"]["accepted"] and answers["late"]["accepted"]
    assert ros.wait(lambda: fleet.covered({*TASKS, "late"}))
    assert dispatcher_process.poll() is None
    dispatcher_process.send_signal(signal.SIGTERM)  # a stop on request is a normal end
    assert dispatcher_process.wait(timeout=15) == 0


def run_demo(*args: str, domain: int) -> subprocess.CompletedProcess[str]:
    """``python -m mrta.ros demo ARGS`` to its end.

    The demo gets a ``--timeout`` a minute shorter than the test's, so that it
    gives up itself, stops its nodes and prints what it saw: killed by the
    test's timeout instead, it would say nothing (and, before its nodes
    watched their parent, leave them running with the output pipes open).
    """
    if "--timeout" not in args:
        args = (*args, "--timeout", str(PROCESS_TIMEOUT_S - 60))
    return subprocess.run(
        [sys.executable, "-m", "mrta.ros", "demo", *args],
        env=child_environment(domain),
        capture_output=True,
        text=True,
        timeout=PROCESS_TIMEOUT_S,
    )


def delivered_rows(stdout: str) -> dict[str, list[str]]:
    """Task rows of the demo's table that show a delivery time."""
    rows = {}
    for line in stdout.splitlines():
        cells = line.split()
        if len(cells) == 6 and re.fullmatch(r"t\d+", cells[0]) and cells[-1] != "-":
            rows[cells[0]] = cells
    return rows


@pytest.mark.slow
def test_demo_delivers_every_task(ros_domain: int) -> None:
    """Dispatcher + 3 fake robots + 10 requests over ROS 2: all delivered, exit 0."""
    out = run_demo("--tasks", "10", "--time-scale", "50", "--interval", "5", domain=ros_domain)
    assert out.returncode == 0, out.stdout + out.stderr
    rows = delivered_rows(out.stdout)
    assert sorted(rows) == sorted(f"t{k}" for k in range(10))
    assert all(float(r[4]) >= float(r[3]) >= float(r[2]) for r in rows.values())
    assert "delivered 10/10 tasks" in out.stdout
    assert "Traceback" not in out.stderr  # every node also stops cleanly


@pytest.mark.slow
def test_decentral_demo_delivers_every_task_once(ros_domain: int) -> None:
    """3 CBBA agents + 3 fake robots, no dispatcher node, 10 requests: each delivered once.

    At the demo's own pace (time x20, a request every 10 s): at x50 on a machine loaded
    far beyond its cores the agents, starved of CPU, settle slower than the robots drive.
    """
    out = run_demo("--decentral", "--robots", "3", "--tasks", "10", domain=ros_domain)
    assert out.returncode == 0, out.stdout + out.stderr
    rows = delivered_rows(out.stdout)
    assert sorted(rows) == sorted(f"t{k}" for k in range(10)), out.stdout + out.stderr
    assert "delivered 10/10 tasks" in out.stdout
    assert "delivered twice" not in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fail", "extra"),
    [("r1@15:120", []), ("r2@20", ["--map", "default"])],
    ids=["recovers", "for-good-on-the-map"],
)
def test_demo_survives_a_robot_failure(ros_domain: int, fail: str, extra: list[str]) -> None:
    """A robot fails while busy (and recovers, or not, on the map): all tasks are delivered."""
    out = run_demo(
        "--tasks",
        "6",
        "--time-scale",
        "50",
        "--interval",
        "4",
        "--fail",
        fail,
        *extra,
        domain=ros_domain,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert sorted(delivered_rows(out.stdout)) == sorted(f"t{k}" for k in range(6))
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["ros", "run", "--robots", "r-0,r1"], "cannot name a ROS namespace"),
        (["ros", "run", "--replan-budget", "0"], "must be a positive number"),
        (["ros", "demo", "--fail", "r1"], "expected ROBOT@SECONDS"),
        (["ros", "demo", "--fail", "r7@3"], "no robot 'r7'"),
        (["ros", "demo", "--policy", "fastest"], "policy 'fastest'"),
        (["ros", "fake-robot", "r0", "--start", "1"], "expected X,Y"),
        (["ros", "fake-robot", "r-0"], "cannot name a ROS namespace"),
        (["ros", "fake-robot", "r0", "--recover-at", "5"], "needs a --fail-at"),
    ],
)
def test_cli_refuses_bad_options(args: list[str], words: str, capsys) -> None:
    """Bad options: one line on stderr, exit 2, before any node starts."""
    code, _, err = run_mrta(args, capsys)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err


def test_python_m_mrta_ros_is_mrta_ros() -> None:
    """``python -m mrta.ros --help`` lists the three commands of ``mrta ros``."""
    out = subprocess.run(
        [sys.executable, "-m", "mrta.ros", "--help"],
        env=child_environment(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and all(c in out.stdout for c in ("run", "fake-robot", "demo"))


def test_run_refuses_options_the_dispatcher_refuses(ros_domain: int) -> None:
    """An objective the dispatcher does not know: one line, exit 2, no node left running."""
    out = subprocess.run(
        [sys.executable, "-m", "mrta.ros", "run", "--objective", "speed"],
        env=child_environment(ros_domain),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr.startswith("mrta: error: ") and "objective 'speed'" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
