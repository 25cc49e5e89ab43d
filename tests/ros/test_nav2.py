"""Nav2 waypoint files and the rosbag2 export: round trips and errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from mrta.errors import InputError, MrtaWarning, OutputError
from mrta.generate import paper_scenario
from mrta.paths import Waypoint, plan_waypoints
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.result import solve
from mrta.ros import (
    bag_info,
    export_nav2,
    export_rosbag,
    load_mission,
    read_rosbag,
    ros_namespace,
    waypoint_poses,
)
from mrta.ros.mission import quaternion_to_yaw, yaw_to_quaternion


@pytest.fixture(scope="module")
def planned() -> tuple[Problem, Plan]:
    """Paper scenario, 6 tasks, seed 3, planned by the paper's ACO."""
    problem = paper_scenario(6, seed=3)
    return problem, solve(problem, "aco-paper", seed=3, params={"iterations": 10}).plan


def test_poses_face_the_next_point() -> None:
    """Each pose's yaw points at the next point; the last keeps its arrival heading."""
    pts = [
        Waypoint(0, 0, "start"),
        Waypoint(1, 1, "pickup", "t0"),
        Waypoint(1, 1, "dropoff", "t0"),  # same place: keeps the heading before it
        Waypoint(1, 3, "pickup", "t1"),
        Waypoint(-1, 3, "dropoff", "t1"),
    ]
    yaws = [p.yaw for p in waypoint_poses(pts)]
    assert yaws == pytest.approx([math.pi / 4, math.pi / 4, math.pi / 2, math.pi, math.pi])


def test_quaternion_round_trip() -> None:
    """yaw -> quaternion -> yaw is the identity on (-pi, pi]; quaternions are unit."""
    for k in range(-15, 16):
        yaw = k * math.pi / 15.5
        q = yaw_to_quaternion(yaw)
        assert math.isclose(sum(c * c for c in q), 1.0)
        assert quaternion_to_yaw(*q) == pytest.approx(yaw)


def test_nav2_round_trip(planned: tuple[Problem, Plan], tmp_path: Path) -> None:
    """Reading the exported files back gives the planned stops as poses, in map frame."""
    problem, plan = planned
    files = export_nav2(problem, plan, tmp_path)
    assert [f.name for f in files] == ["mission.yaml", "r0.yaml", "r1.yaml", "r2.yaml"]
    missions = load_mission(tmp_path)
    wps = plan_waypoints(problem, plan)
    for robot in problem.robots:
        m = missions[robot.id]
        assert m.namespace == f"/{robot.id}" and m.frame_id == "map"
        expected = waypoint_poses(wps[robot.id])
        assert (m.initial_pose.x, m.initial_pose.y) == pytest.approx(robot.start)
        assert m.initial_pose.yaw == pytest.approx(expected[0].yaw)
        assert len(m.waypoints) == 2 * len(plan.route(robot.id))
        for got, want in zip(m.waypoints, expected[1:], strict=True):
            assert (got.x, got.y, got.yaw) == pytest.approx((want.x, want.y, want.yaw))
            assert got.frame_id == "map"
        tasks = [(s.kind, s.task) for s in m.stops]
        assert tasks == [(k, t) for t in plan.route(robot.id) for k in ("pickup", "dropoff")]


def test_nav2_files_are_pose_stamped_shaped(planned: tuple[Problem, Plan], tmp_path: Path) -> None:
    """Every waypoint has header.frame_id/stamp and pose.position/orientation fields."""
    problem, plan = planned
    export_nav2(problem, plan, tmp_path, frame_id="world")
    doc = yaml.safe_load((tmp_path / "r1.yaml").read_text())
    for w in doc["waypoints"]:
        assert set(w) == {"header", "pose"}
        assert w["header"]["frame_id"] == "world"
        assert set(w["header"]["stamp"]) == {"sec", "nanosec"}
        assert set(w["pose"]["position"]) == {"x", "y", "z"}
        assert set(w["pose"]["orientation"]) == {"x", "y", "z", "w"}


def test_nav2_via_points_only_on_request(tmp_path: Path) -> None:
    """Via points are sent only with with_via; stops keep pointing at the tasks."""
    problem = Problem((Robot("r0", (0, 0)),), (Task("a", (2, 0), (2, 1)),))
    plan = Plan({"r0": ["a"]})
    wps = {
        "r0": [
            Waypoint(0, 0, "start"),
            Waypoint(1, 1, "via"),
            Waypoint(2, 0, "pickup", "a"),
            Waypoint(2, 1, "dropoff", "a"),
        ]
    }
    export_nav2(problem, plan, tmp_path / "a", waypoints=wps)
    export_nav2(problem, plan, tmp_path / "b", waypoints=wps, with_via=True)
    plain, via = load_mission(tmp_path / "a")["r0"], load_mission(tmp_path / "b")["r0"]
    assert len(plain.waypoints) == 2 and len(via.waypoints) == 3
    assert [s.index for s in via.stops] == [1, 2]
    assert via.stop_at(0) is None and via.stop_at(1) is not None


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbag_round_trip(planned: tuple[Problem, Plan], tmp_path: Path, storage: str) -> None:
    """The bag holds one nav_msgs/Path per robot with exactly the planned poses."""
    problem, plan = planned
    folder = export_rosbag(
        problem, plan, tmp_path / "bag", storage=storage, stamp_ns=1_700_000_000_5
    )
    info = bag_info(folder)
    assert info["version"] == 8 and info["storage"] == storage
    assert info["topics"] == ["/r0/plan", "/r1/plan", "/r2/plan"]
    paths = read_rosbag(folder)
    wps = plan_waypoints(problem, plan)
    for robot in problem.robots:
        bag = paths[f"/{robot.id}/plan"]
        assert bag.frame_id == "map" and bag.stamp_ns == 1_700_000_000_5
        want = [(p.x, p.y, p.yaw) for p in waypoint_poses(wps[robot.id])]
        assert len(bag.poses) == len(want) == 1 + 2 * len(plan.route(robot.id))
        for got, exp in zip(bag.poses, want, strict=True):
            assert got == pytest.approx(exp)


def test_rosbag_refuses_a_foreign_folder(planned: tuple[Problem, Plan], tmp_path: Path) -> None:
    """A folder with files mrta did not write is kept and refused; force replaces it whole."""
    problem, plan = planned
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "data.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"data\.txt"):
        export_rosbag(problem, plan, tmp_path / "bag")
    assert (tmp_path / "bag" / "data.txt").read_text() == "mine"
    export_rosbag(problem, plan, tmp_path / "bag", force=True)
    assert not (tmp_path / "bag" / "data.txt").exists()
    assert set(read_rosbag(tmp_path / "bag")) == {"/r0/plan", "/r1/plan", "/r2/plan"}


def test_export_rejects_plan_of_another_instance(tmp_path: Path) -> None:
    """Exports validate the plan against the problem."""
    problem = paper_scenario(3, seed=0)
    with pytest.raises(InputError, match="unknown task"):
        export_nav2(problem, Plan({"r0": ["t0", "t1", "t2", "t7"]}), tmp_path / "n")
    with pytest.raises(InputError, match="unknown robot 'rx'"):
        export_rosbag(problem, Plan({"rx": ["t0", "t1", "t2"]}), tmp_path / "b")


def test_bad_frame_id(planned: tuple[Problem, Plan], tmp_path: Path) -> None:
    """A frame id that is not a TF frame name is refused."""
    problem, plan = planned
    with pytest.raises(InputError, match="frame id"):
        export_nav2(problem, plan, tmp_path, frame_id="my map")


def test_robot_ids_that_are_not_ros_names_warn() -> None:
    """An id like 'robot-1' becomes namespace /robot_1 with a warning."""
    assert ros_namespace("r0") == "/r0"
    with pytest.warns(MrtaWarning, match="not a valid ROS name"):
        assert ros_namespace("robot-1") == "/robot_1"
    with pytest.warns(MrtaWarning):
        assert ros_namespace("7") == "/robot_7"


def test_rosbag_full_disk_leaves_no_partial_bag(
    planned: tuple[Problem, Plan], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """sqlite failing half-way (a full disk) is one OutputError, and no partial bag is left."""
    import sqlite3

    from rosbags.rosbag2 import Writer

    problem, plan = planned

    def full(self: object, *args: object, **kwargs: object) -> None:
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(Writer, "write", full)
    with pytest.raises(OutputError, match="database or disk is full"):
        export_rosbag(problem, plan, tmp_path / "bag")
    assert list(tmp_path.iterdir()) == []


def test_nav2_failure_half_way_keeps_the_old_mission(
    planned: tuple[Problem, Plan], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A failure after the first robot file leaves the old mission folder as it was."""
    import mrta.ros.nav2 as nav2

    problem, plan = planned
    export_nav2(problem, plan, tmp_path / "m")
    before = {p.name: p.read_bytes() for p in (tmp_path / "m").iterdir()}
    calls = []
    real = nav2.robot_mission_dict

    def fail_second(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(nav2, "robot_mission_dict", fail_second)
    with pytest.raises(OutputError, match="No space left"):
        export_nav2(problem, plan, tmp_path / "m")
    assert {p.name: p.read_bytes() for p in (tmp_path / "m").iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["m"]
