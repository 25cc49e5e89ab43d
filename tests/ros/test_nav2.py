"""Nav2 waypoint files: one robot's file, the mission folder, and what is refused."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest
import yaml

from mrta.errors import InputError, OutputError
from mrta.generate import paper_scenario
from mrta.paths import Waypoint, plan_waypoints
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.ros import export_nav2, load_mission, waypoint_poses
from mrta.ros.mission import pose_stamped_dict
from mrta.ros.nav2 import check_namespaces, robot_mission_dict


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


def test_bad_frame_id(planned: tuple[Problem, Plan], tmp_path: Path) -> None:
    """A frame id that is not a TF frame name is refused."""
    problem, plan = planned
    with pytest.raises(InputError, match="frame id"):
        export_nav2(problem, plan, tmp_path, frame_id="my map")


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


def test_nav2_rejects_a_plan_of_another_instance(tmp_path: Path) -> None:
    """The export validates the plan against the problem."""
    problem = paper_scenario(3, seed=0)
    with pytest.raises(InputError, match="unknown task"):
        export_nav2(problem, Plan({"r0": ["t0", "t1", "t2", "t7"]}), tmp_path / "n")


def test_robot_mission_dict_of_one_robot() -> None:
    """Start as initial pose facing the first point; via points only on request; stops indexed."""
    half = math.pi / 2
    pts = [
        Waypoint(0, 0, "start"),
        Waypoint(0, 2, "via"),
        Waypoint(2, 2, "pickup", "t0"),
        Waypoint(2, -1, "dropoff", "t0"),
    ]
    doc = robot_mission_dict("tb3", pts, frame_id="odom", instance="inst")
    assert {k: doc[k] for k in ("robot", "namespace", "frame_id", "instance")} == {
        "robot": "tb3",
        "namespace": "/tb3",
        "frame_id": "odom",
        "instance": "inst",
    }
    assert doc["initial_pose"] == pose_stamped_dict(0, 0, half, "odom")
    stops = [
        pose_stamped_dict(2, 2, -half, "odom"),
        pose_stamped_dict(2, -1, -half, "odom"),
    ]
    assert doc["waypoints"] == stops
    assert doc["stops"] == [
        {"index": 0, "kind": "pickup", "task": "t0"},
        {"index": 1, "kind": "dropoff", "task": "t0"},
    ]
    via = robot_mission_dict("tb3", pts, frame_id="odom", with_via=True)
    assert via["waypoints"] == [pose_stamped_dict(0, 2, 0.0, "odom"), *stops]
    assert [s["index"] for s in via["stops"]] == [1, 2] and via["instance"] is None


def test_mission_index_counts_each_robots_tasks(
    planned: tuple[Problem, Plan], tmp_path: Path
) -> None:
    """mission.yaml names the instance and map and counts each robot's tasks and waypoints."""
    problem, plan = planned
    export_nav2(problem, plan, tmp_path, map_name="default")
    index = yaml.safe_load((tmp_path / "mission.yaml").read_text())
    assert (index["instance"], index["map"], index["frame_id"]) == (problem.name, "default", "map")
    assert index["robots"] == [
        {
            "id": r.id,
            "namespace": f"/{r.id}",
            "file": f"{r.id}.yaml",
            "num_tasks": len(plan.route(r.id)),
            "num_waypoints": 2 * len(plan.route(r.id)),
        }
        for r in problem.robots
    ]


def test_two_ids_of_one_namespace_are_refused() -> None:
    """'r-1' and 'r_1' would share /r_1: refused naming both; one renamed id alone passes."""
    task = (Task("t0", (1, 1), (2, 2)),)
    clash = Problem((Robot("r-1", (0, 0)), Robot("r_1", (1, 0))), task)
    with pytest.raises(InputError, match=r"robots 'r-1' and 'r_1' map to one ROS namespace '/r_1'"):
        check_namespaces(clash)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_namespaces(Problem((Robot("r-1", (0, 0)), Robot("r2", (1, 0))), task))


def test_a_robot_without_waypoints_is_refused_and_nothing_written(tmp_path: Path) -> None:
    """Waypoints that leave out a robot: InputError naming it, and no mission folder."""
    problem = Problem((Robot("r0", (0, 0)), Robot("r1", (5, 0))), (Task("a", (1, 0), (2, 0)),))
    wps = {"r0": [Waypoint(0, 0, "start"), Waypoint(1, 0, "pickup", "a")]}
    with pytest.raises(InputError, match="no waypoints for robot 'r1'"):
        export_nav2(problem, Plan({"r0": ["a"]}), tmp_path / "m", waypoints=wps)
    assert list(tmp_path.iterdir()) == []
