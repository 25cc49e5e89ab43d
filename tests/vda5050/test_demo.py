"""``mrta vda5050 demo``: the scenario, the child command, and a whole run."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import pytest

from mrta.vda5050.demo import (
    demo_instance,
    fake_agv_command,
    run_demo,
    spawn_fake_agv,
    stop_process,
)


def test_demo_instance() -> None:
    """3 robots: the paper's starts; else random; the given speed; releases interval apart."""
    inst = demo_instance(3, 5, 0, 1.5, 2.0)
    assert [r.start for r in inst.problem.robots] == [(0.0, 0.0), (5.0, 0.0), (0.0, 4.0)]
    assert {r.speed for r in inst.problem.robots} == {1.5}
    assert [t.release for t in inst.problem.tasks] == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert demo_instance(2, 1, 0, 1.0, 0.0).problem.num_robots == 2


def test_fake_agv_command_runs_and_stops_gracefully(broker: Any, spy: Any) -> None:
    """The child command starts a fake AGV; SIGTERM makes it say OFFLINE."""
    cmd = fake_agv_command(broker.url, "acme", "r7", (1.0, 2.0), speed_mps=1.0, action_s=0.1)
    p = spawn_fake_agv(cmd)
    spy.wait_for(lambda: spy.messages("state", "r7"), 30)
    stop_process(p)
    assert p.returncode == 0
    spy.wait_for(
        lambda: (
            [m.data["connectionState"] for m in spy.messages("connection", "r7")]
            == ["ONLINE", "OFFLINE"]
        ),
        10,
    )


@pytest.mark.slow
def test_demo_delivers_every_task() -> None:
    """Broker, master and 2 fake AGV processes: every task delivered, nothing refused."""
    inst = demo_instance(2, 3, 1, 4.0, 0.5)
    run = run_demo(inst, speed_mps=4.0, action_s=0.1, timeout_s=120, policy="insertion")
    m = run.metrics()
    assert m["num_delivered"] == 3 and m["lost_tasks"] == 0
    assert run.executor_report["messages_refused"] == 0


@pytest.mark.slow
def test_demo_command_line() -> None:
    """``mrta vda5050 demo`` exits 0 and prints the table and the message counts."""
    from mrta.vda5050.demo import child_environment

    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "mrta",
            "vda5050",
            "demo",
            "--robots",
            "2",
            "--tasks",
            "2",
            "--speed",
            "4",
            "--policy",
            "insertion",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=child_environment(),
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "2 delivered of 2 released" in out.stdout
    assert "messages: sent" in out.stdout
