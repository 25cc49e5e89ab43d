"""Whole runs: the floors of every policy, determinism, interruption."""

from __future__ import annotations

import json

import pytest
from dispatch.checks import check_run

from mrta.dispatch import POLICIES, Dispatcher, KinematicFleet
from mrta.dispatch.run import RunResult, run_dispatch
from mrta.dispatch.scenario import DynamicInstance, stream_scenario


def _run(inst: DynamicInstance, policy: str, **kw: object) -> RunResult:
    d = Dispatcher(inst.problem.robots, policy=policy, **kw)  # type: ignore[arg-type]
    return run_dispatch(inst, d, KinematicFleet(d))


@pytest.mark.parametrize("policy", POLICIES)
def test_every_policy_meets_the_floors(failing_stream: DynamicInstance, policy: str) -> None:
    """Each task delivered once, times ordered, loaded legs driven, no stop while down."""
    run = _run(failing_stream, policy, replan_iterations=30)
    check_run(failing_stream, run.to_dict())
    assert run.to_dict()["robots"][1]["failures"] == [[200.0, 400.0]]


def test_replan_beats_the_baselines(failing_stream: DynamicInstance) -> None:
    """On the 80 % load stream with a failure, replan delivers sooner than both baselines."""
    mean = {
        p: _run(failing_stream, p, replan_iterations=30).metrics()["mean_delivery_s"]
        for p in ("replan", "insertion", "nearest-idle")
    }
    assert mean["replan"] <= 0.85 * mean["nearest-idle"]
    assert mean["replan"] <= mean["insertion"]


def test_same_seed_and_iterations_give_the_same_run() -> None:
    """With --replan-iterations the run depends on the seed only, not on timing."""
    inst = stream_scenario(0.05, 400.0, seed=5, failures=1, downtime=100.0)
    a, b = (_run(inst, "replan", replan_iterations=15, seed=4).to_dict() for _ in range(2))
    for run in (a, b):
        run.pop("wall_s")
        run["metrics"].pop("replan_latency_s")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_interrupted_run_reports_every_task() -> None:
    """Stopping early keeps what happened; undone tasks carry the reason, none is lost."""
    inst = stream_scenario(0.05, 400.0, seed=6)
    d = Dispatcher(inst.problem.robots, policy="insertion")
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 12

    run = run_dispatch(inst, d, KinematicFleet(d), should_stop=stop)
    m = run.metrics()
    assert run.interrupted
    assert m["lost_tasks"] == 0
    assert m["num_undelivered"] > 0
    assert m["num_unreleased"] > 0
    assert all("interrupted" in t["reason"] for t in run.tasks if t["status"] == "undelivered")


def test_run_json_and_csv(tmp_path: object, failing_stream: DynamicInstance) -> None:
    """RUN.json has the per-task, per-robot and metric fields; the CSV one row per task."""
    run = _run(failing_stream, "insertion")
    out = tmp_path / "run.json"  # type: ignore[operator]
    run.write(out)
    data = json.loads(out.read_text())
    assert set(data["tasks"][0]) >= {"robot", "release_s", "pickup_s", "dropoff_s", "status"}
    assert set(data["robots"][0]) >= {"distance_m", "busy_s"}
    assert set(data["metrics"]) >= {
        "mean_delivery_s",
        "p95_delivery_s",
        "mean_wait_s",
        "makespan_s",
        "total_distance_m",
        "num_replans",
        "replan_latency_s",
        "num_reassignments",
        "lost_tasks",
    }
    busy = sum(r["busy_s"] for r in data["robots"])
    assert busy > data["metrics"]["total_distance_m"] / 0.22 - 1e-6
    csv_path = tmp_path / "tasks.csv"  # type: ignore[operator]
    run.write_csv(csv_path)
    assert len(csv_path.read_text().splitlines()) == len(failing_stream.problem.tasks) + 1


def test_batch_run_ends_when_nobody_can_reach_the_work() -> None:
    """A batch run whose last task no working robot can do still ends, reporting it."""
    from mrta.dispatch.scenario import FleetEvent
    from mrta.problem import Problem, Robot, Task

    problem = Problem(
        (Robot("a", (0, 0), speed=1.0, skills=("lift",)), Robot("b", (1, 0), speed=1.0)),
        (
            Task("t0", (1, 1), (2, 2), release=1.0),
            Task("lift", (3, 3), (4, 4), ("lift",), release=50.0),
        ),
    )
    inst = DynamicInstance(problem, (FleetEvent(10.0, "a", "fail"),))
    run = _run(inst, "batch", batch_window=5.0)
    status = {t["id"]: (t["status"], t["reason"]) for t in run.tasks}
    assert status["t0"][0] == "delivered"
    assert status["lift"][0] == "undelivered" and "has failed" in status["lift"][1]
    assert run.metrics()["lost_tasks"] == 0


def test_batch_run_ends_when_the_work_is_walled_off() -> None:
    """Work only a failed robot could reach: the batch run ends and reports it."""
    import numpy as np

    from mrta.dispatch.scenario import FleetEvent
    from mrta.maps import OccupancyGrid
    from mrta.problem import Problem, Robot, Task

    blocked = np.zeros((60, 100), bool)
    blocked[:, 48:52] = True  # a wall from bottom to top at x 2.4..2.6 m
    grid = OccupancyGrid.from_blocked(blocked, 0.05)
    problem = Problem(
        (Robot("a", (1.0, 1.0), speed=1.0), Robot("b", (4.0, 1.0), speed=1.0)),
        (Task("far", (4.0, 2.0), (4.5, 2.5), release=20.0),),
    )
    inst = DynamicInstance(problem, (FleetEvent(10.0, "b", "fail"),))
    d = Dispatcher(problem.robots, policy="batch", batch_window=5.0, costs=grid)
    run = run_dispatch(inst, d, KinematicFleet(d))
    assert run.tasks[0]["status"] == "undelivered"
    assert run.metrics()["lost_tasks"] == 0
