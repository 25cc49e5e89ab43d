"""Exported Nav2 missions read back: index, robot files and their defects."""

from __future__ import annotations

import doctest
import math
from pathlib import Path

import pytest
import yaml

import mrta.ros.mission as mission
import mrta.ros.poses
from mrta.generate import paper_scenario
from mrta.result import solve
from mrta.ros import export_nav2, load_mission
from mrta.ros.mission import MissionError, quaternion_to_yaw, yaw_to_quaternion


@pytest.fixture
def mission_dir(tmp_path: Path) -> Path:
    """An exported mission of a 4-task paper plan."""
    problem = paper_scenario(4, seed=5)
    plan = solve(problem, "aco-paper", seed=5, params={"iterations": 10}).plan
    export_nav2(problem, plan, tmp_path)
    return tmp_path


def busiest(folder: Path) -> str:
    """Id of the robot with the most waypoints in an exported mission."""
    missions = load_mission(folder)
    return max(missions, key=lambda r: len(missions[r].waypoints))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("waypoints"), "'waypoints' must be a list"),
        (lambda d: d["waypoints"][0]["pose"]["orientation"].update(w=3.0), "unit quaternion"),
        (lambda d: d["waypoints"][0]["header"].update(frame_id="odom"), "frame 'odom'"),
        (lambda d: d["stops"][0].update(index=99), "not a waypoint index"),
        (lambda d: d["waypoints"][0]["pose"]["position"].update(x="1"), "finite number"),
    ],
)
def test_malformed_robot_file(mission_dir: Path, edit, message: str) -> None:
    """Each defect of a robot file is named in the error."""
    path = mission_dir / f"{busiest(mission_dir)}.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(MissionError, match=message):
        load_mission(mission_dir)


def test_missing_mission(tmp_path: Path) -> None:
    """A folder without mission.yaml is reported."""
    with pytest.raises(MissionError, match=r"holds no mission\.yaml"):
        load_mission(tmp_path)


def test_quaternion_round_trip() -> None:
    """yaw -> quaternion -> yaw is the identity on (-pi, pi]; quaternions are unit."""
    for k in range(-15, 16):
        yaw = k * math.pi / 15.5
        q = yaw_to_quaternion(yaw)
        assert math.isclose(sum(c * c for c in q), 1.0)
        assert quaternion_to_yaw(*q) == pytest.approx(yaw)


@pytest.mark.parametrize("module", [mission, mrta.ros.poses])
def test_doctests(module: object) -> None:
    """The examples in the ROS modules' docstrings hold."""
    failures, _ = doctest.testmod(module)  # type: ignore[arg-type]
    assert failures == 0
