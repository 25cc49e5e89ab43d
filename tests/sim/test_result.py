"""Simulation results: fleet figures, the JSON file and the printed table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrta.sim.config import SimConfig
from mrta.sim.result import RobotSimStats, SimEvent, SimResult, format_sim_table


def _result(stuck: bool = False) -> SimResult:
    robots = {
        "r0": RobotSimStats("r0", 10.0, 50.0, 2.0, 10.5, 47.7, 2, 2, num_waits=1),
        "r1": RobotSimStats(
            "r1", 4.0, 30.0, 0.0, 4.0, 18.2, 1, 0 if stuck else 1, stuck=stuck,
            stuck_reason="no progress for 60 s" if stuck else None,
        ),
        "r2": RobotSimStats("r2", 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0),
    }  # fmt: skip
    events = [SimEvent(12.0, "r0", "pickup", "t0"), SimEvent(30.0, "r1", "dropoff", "t1")]
    return SimResult(robots, 0, 50.0, 0.5, events=events, config=SimConfig(dwell_pickup=1))


def test_fleet_figures_add_up_the_robots() -> None:
    """Makespan is the latest finish, sums add, planned figures likewise."""
    r = _result()
    assert r.makespan == 50.0
    assert r.sum_completion_times == 80.0
    assert r.total_distance == 14.0 and r.planned_distance == 14.5
    assert r.planned_makespan == 47.7 and r.planned_sum_times == pytest.approx(65.9)
    assert r.waiting_time == 2.0
    assert r.all_done and r.stuck == []
    stuck = _result(stuck=True)
    assert not stuck.all_done and stuck.stuck == ["r1"]
    assert "STUCK: r1" in stuck.summary()


def test_json_holds_every_figure_setting_and_event(tmp_path: Path) -> None:
    """``write`` writes ``to_dict``; settings and events are all there."""
    r = _result()
    path = tmp_path / "sim.json"
    r.write(path)
    data = json.loads(path.read_text())
    assert data == json.loads(json.dumps(r.to_dict()))
    assert data["robots"]["r0"]["num_waits"] == 1
    assert data["planned"] == {"total_distance": 14.5, "makespan": 47.7, "sum_times": 65.9}
    assert data["config"]["dwell_pickup"] == 1.0
    assert data["events"][1] == {"time": 30.0, "robot": "r1", "kind": "dropoff", "task": "t1"}


def test_table_has_a_row_per_robot_and_a_fleet_row() -> None:
    """Rows for r0, r1, r2, then fleet; a stuck robot shows its reason."""
    lines = format_sim_table(_result(stuck=True)).splitlines()
    assert lines[0].split()[:2] == ["robot", "tasks"]
    assert [line.split()[0] for line in lines[2:5]] == ["r0", "r1", "r2"]
    assert "stuck: no progress for 60 s" in lines[3]
    assert lines[6].split()[:2] == ["fleet", "2/3"] and lines[6].endswith("1 stuck")
    assert lines[7] == (
        "makespan 50.0 s (planned 47.7 s), sum of completion times 80.0 s (planned 65.9 s)"
    )
