"""The demo's pieces in-process: --fail specs, the report table, stopping children, early refusal.

The whole demo, run as processes over DDS, is in ``test_processes.py``.
"""

from __future__ import annotations

import signal
import subprocess
from typing import Any

import pytest

import mrta.ros.demo as demo
from mrta.errors import InputError
from mrta.generate import paper_scenario
from mrta.ros.demo import DemoResult, FailSpec, delivery_table, parse_fail


@pytest.mark.parametrize(
    ("text", "spec"),
    [
        ("r1@40", FailSpec("r1", 40.0, None)),
        ("r1@0", FailSpec("r1", 0.0, None)),
        ("tb3_2@12.5:60", FailSpec("tb3_2", 12.5, 60.0)),
    ],
)
def test_parse_fail(text: str, spec: FailSpec) -> None:
    """ROBOT@SECONDS, with an optional :RECOVER, becomes a FailSpec."""
    assert parse_fail(text) == spec


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("r1", "expected ROBOT@SECONDS"),
        ("@5", "expected ROBOT@SECONDS"),
        ("r1@", "expected ROBOT@SECONDS"),
        ("r1@soon", "expected ROBOT@SECONDS"),
        ("r1@-1", "expected ROBOT@SECONDS"),
        ("r1@inf", "expected ROBOT@SECONDS"),
        ("r1@nan", "expected ROBOT@SECONDS"),
        ("r1@40:later", "expected ROBOT@SECONDS"),
        ("r1@40:30", "the recovery must come after the failure"),
        ("r1@40:40", "the recovery must come after the failure"),
        ("r1@40:inf", "the recovery must come after the failure"),
    ],
)
def test_parse_fail_refuses(text: str, words: str) -> None:
    """A malformed spec or a recovery not after the failure: one line naming --fail."""
    with pytest.raises(InputError) as info:
        parse_fail(text)
    message = str(info.value)
    assert message.startswith("--fail") and words in message and "\n" not in message


def _task(status: str, robot: str | None, rel: float, pick: Any, drop: Any) -> dict[str, Any]:
    return {"status": status, "robot": robot, "release_s": rel, "pickup_s": pick, "dropoff_s": drop}


def test_delivered_and_settled() -> None:
    """Delivered tasks, and those delivered or rejected, in the order first seen."""
    result = DemoResult(
        tasks={
            "a": _task("delivered", "r0", 0, 1, 2),
            "b": _task("rejected", None, 0, None, None),
            "c": _task("assigned", "r1", 0, None, None),
            "d": _task("delivered", "r1", 0, 1, 3),
        }
    )
    assert result.delivered == ["a", "d"]
    assert result.settled == ["a", "b", "d"]


def test_delivery_table_rows_and_summary() -> None:
    """Rows in release order with '-' for what did not happen; the summary's mean and max."""
    result = DemoResult(
        tasks={
            "t3": _task("rejected", None, 7.0, None, 30.0),
            "t1": _task("delivered", "r0", 5.0, 8.0, 20.0),
            "t2": _task("assigned", None, 5.0, None, None),
            "t0": _task("delivered", "r1", 0.0, 3.0, 10.0),
        },
        sim_s=100.0,
        wall_s=5.5,
        startup_s=1.5,
    )
    lines = delivery_table(result)
    assert lines[0].split() == ["task", "robot", "released", "picked", "delivered", "took"]
    assert [line.split() for line in lines[1:5]] == [
        ["t0", "r1", "0.0", "3.0", "10.0", "10.0"],
        ["t1", "r0", "5.0", "8.0", "20.0", "15.0"],
        ["t2", "-", "5.0", "-", "-", "-"],
        ["t3", "-", "7.0", "-", "-", "-"],  # rejected: its drop-off time is not a delivery
    ]
    took = [10.0 - 0.0, 20.0 - 5.0]
    assert lines[5] == (
        f"delivered 2/4 tasks; delivery time mean {sum(took) / 2:.1f} s, max {max(took):.1f} s "
        "(simulated seconds); 100 simulated s in 4.0 wall s after a start-up of 1.5 s"
    )
    assert len(lines) == 6


def test_delivery_table_without_deliveries_has_no_summary() -> None:
    """Nothing delivered: the header and the rows only."""
    lines = delivery_table(DemoResult(tasks={"t0": _task("assigned", "r0", 1.0, None, None)}))
    assert len(lines) == 2 and lines[1].split() == ["t0", "r0", "1.0", "-", "-", "-"]


def test_stop_interrupts_children_and_kills_the_stubborn() -> None:
    """Ctrl-C ends a child that heeds it; one that ignores it is killed after the grace time."""
    polite = subprocess.Popen(["sleep", "30"])
    stubborn = subprocess.Popen(
        ["sh", "-c", 'trap "" INT; echo ready; exec sleep 30'], stdout=subprocess.PIPE
    )
    try:
        assert stubborn.stdout is not None and stubborn.stdout.readline() == b"ready\n"
        done = subprocess.Popen(["true"])
        done.wait()
        demo._stop([done, polite, stubborn], grace_s=0.2)
        assert polite.returncode == -signal.SIGINT
        assert stubborn.returncode == -signal.SIGKILL
        assert done.returncode == 0
    finally:
        for p in (polite, stubborn):
            if p.poll() is None:
                p.kill()
                p.wait()
        if stubborn.stdout is not None:
            stubborn.stdout.close()


def test_an_unknown_failing_robot_is_refused_before_anything_starts(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """--fail naming a robot the scenario lacks: InputError, no context, no child process."""
    pytest.importorskip("rclpy")
    pytest.importorskip("rosgraph_msgs.msg")

    def forbidden(*_args: Any, **_kwargs: Any) -> Any:
        raise AssertionError("started before the options were checked")

    monkeypatch.setattr(demo, "init_context", forbidden)
    monkeypatch.setattr(demo.subprocess, "Popen", forbidden)
    problem = paper_scenario(2, seed=0)
    with pytest.raises(InputError, match=r"^--fail: no robot 'r7' \(robots: r0, r1, r2\)$"):
        demo.run_demo(problem, fail=FailSpec("r7", 1.0))
