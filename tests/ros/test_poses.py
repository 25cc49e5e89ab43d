"""Poses for ROS: headings along a route, namespaces and frame ids."""

from __future__ import annotations

import math

import pytest

from mrta.errors import InputError, MrtaWarning
from mrta.paths import Waypoint
from mrta.ros.poses import check_frame_id, ros_namespace, waypoint_poses


def test_each_pose_faces_the_next_point_and_the_last_keeps_its_heading() -> None:
    """Yaw points at the next waypoint; the final pose keeps the arrival yaw."""
    pts = [
        Waypoint(0, 0, "start"),
        Waypoint(1, 1, "via"),
        Waypoint(1, 3, "pickup", "t0"),
        Waypoint(0, 3, "dropoff", "t0"),
    ]
    poses = waypoint_poses(pts)
    assert [p.yaw for p in poses] == pytest.approx([math.pi / 4, math.pi / 2, math.pi, math.pi])
    assert [(p.kind, p.task) for p in poses][2:] == [("pickup", "t0"), ("dropoff", "t0")]


def test_a_repeated_point_keeps_the_heading_before_it() -> None:
    """A stop at the same place as the previous one does not turn the robot."""
    pts = [Waypoint(0, 0, "start"), Waypoint(0, 0, "pickup", "t0"), Waypoint(2, 0, "dropoff", "t0")]
    assert [p.yaw for p in waypoint_poses(pts)] == [0.0, 0.0, 0.0]
    assert waypoint_poses([Waypoint(5, 5, "start")])[0].yaw == 0.0


def test_ros_namespaces() -> None:
    """Valid ids become ``/id``; others are made valid with a warning."""
    assert ros_namespace("r0") == "/r0"
    with pytest.warns(
        MrtaWarning, match="'robot-1' is not a valid ROS name; using namespace '/robot_1'"
    ):
        assert ros_namespace("robot-1") == "/robot_1"
    with pytest.warns(MrtaWarning):
        assert ros_namespace("7") == "/robot_7"


def test_frame_ids() -> None:
    """TF frame names pass; anything else is an InputError."""
    assert check_frame_id("map") == "map"
    assert check_frame_id("robot/odom") == "robot/odom"
    for bad in ("", "1map", "my map"):
        with pytest.raises(InputError, match="frame id must be a TF frame name"):
            check_frame_id(bad)
