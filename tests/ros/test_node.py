"""The Nav2 commander node's ROS-free parts: mission files, messages, progress."""

from __future__ import annotations

import doctest
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

import mrta.ros.node as node
import mrta.ros.poses
from mrta.generate import paper_scenario
from mrta.result import solve
from mrta.ros import export_nav2, load_mission
from mrta.ros.node import MissionError, fill_pose_stamped, main, progress_line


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


def test_module_does_not_import_ros() -> None:
    """Importing the node module (in a fresh interpreter) does not import rclpy or Nav2."""
    code = (
        "import sys, mrta.ros.node; "
        "print(any(m.split('.')[0] in ('rclpy', 'nav2_simple_commander', 'geometry_msgs') "
        "for m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(Path(node.__file__).parents[2])},
    )
    assert out.stdout.strip() == "False"


def test_node_runs_as_a_plain_script(mission_dir: Path) -> None:
    """`python3 node.py MISSION` works without mrta installed (as on a ROS machine)."""
    out = subprocess.run(
        [sys.executable, node.__file__, str(mission_dir), "--no-wait"],
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin"},
        cwd=mission_dir,
    )
    assert out.returncode == 2
    assert "rclpy" in out.stderr and "humble" in out.stderr


def test_fill_pose_stamped_copies_every_field(mission_dir: Path) -> None:
    """A PoseStamped-like object gets frame, stamp, position and orientation."""
    m = load_mission(mission_dir)[busiest(mission_dir)]

    def fake() -> SimpleNamespace:
        return SimpleNamespace(
            header=SimpleNamespace(frame_id="", stamp=SimpleNamespace(sec=-1, nanosec=-1)),
            pose=SimpleNamespace(
                position=SimpleNamespace(x=0.0, y=0.0, z=0.0),
                orientation=SimpleNamespace(x=0.0, y=0.0, z=0.0, w=0.0),
            ),
        )

    raw = m.raw_waypoints[0]
    msg = fill_pose_stamped(fake(), raw)
    assert msg.header.frame_id == "map" and msg.header.stamp.sec == 0
    assert msg.pose.position.x == raw["pose"]["position"]["x"]
    assert msg.pose.orientation.w == raw["pose"]["orientation"]["w"]
    stamp = SimpleNamespace(sec=5, nanosec=7)
    assert fill_pose_stamped(fake(), raw, stamp).header.stamp is stamp


def test_progress_line_names_the_task(mission_dir: Path) -> None:
    """Progress reports give the waypoint count and the task of the stop."""
    rid = busiest(mission_dir)
    m = load_mission(mission_dir)[rid]
    first = m.stops[1]
    line = progress_line(m, first.index, 12.4)
    assert line.startswith(f"{rid} [/{rid}]: waypoint {first.index + 1}/{len(m.waypoints)}")
    assert f"({first.kind} {first.task})" in line and line.endswith("12 s")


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
    """A folder without mission.yaml is reported, and main() exits 2."""
    with pytest.raises(MissionError, match=r"holds no mission\.yaml"):
        load_mission(tmp_path)
    assert main([str(tmp_path)]) == 2


def test_main_without_ros_says_what_is_missing(
    mission_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without ROS 2 the node stops with a one-line hint (rclpy is not installed here)."""
    pytest.importorskip("yaml")
    if "rclpy" in sys.modules:  # pragma: no cover - only on a ROS machine
        pytest.skip("ROS 2 is installed")
    assert main([str(mission_dir), "--no-wait"]) == 2
    err = capsys.readouterr().err
    assert "rclpy" in err and "source /opt/ros/humble/setup.bash" in err


def test_unknown_robot_selected(mission_dir: Path) -> None:
    """Selecting a robot the mission lacks fails before ROS is needed."""
    with pytest.raises(MissionError, match="no robot"):
        node.run(mission_dir, robots=["r9"])


@pytest.mark.parametrize("module", [node, mrta.ros.poses])
def test_doctests(module: object) -> None:
    """The examples in the ROS modules' docstrings hold."""
    failures, _ = doctest.testmod(module)  # type: ignore[arg-type]
    assert failures == 0
