"""The stand-in robot under real rclpy: it drives its /R/plan and reports its stops."""

from __future__ import annotations

import json
import math

import pytest
from ros_helpers import Ros, ros_or_skip

ros_or_skip()

from geometry_msgs.msg import PoseStamped  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from mrta.paths import Waypoint  # noqa: E402
from mrta.ros.convert import json_message, path_message, stamp_of  # noqa: E402
from mrta.ros.fake_robot import FakeRobot, stops_from_assignment  # noqa: E402
from mrta.ros.runtime import latched_qos  # noqa: E402


def send_plan(ros: Ros, robot: str, points: list[Waypoint], stamp: int, services=None) -> None:
    """Publish a path and its assignment entry the way the dispatcher node does."""
    from nav_msgs.msg import Path

    plan = ros.probe.create_publisher(Path, f"/{robot}/plan", latched_qos(1))
    assign = ros.probe.create_publisher(String, "/mrta/assignments", latched_qos(1))
    stops = [
        {"index": k, "kind": p.kind, "task": p.task, "service_s": (services or {}).get(k, 0.0)}
        for k, p in enumerate(points)
        if p.kind in ("pickup", "dropoff")
    ]
    assign.publish(
        json_message({"robots": [{"id": robot, "path_stamp_ns": stamp, "stops": stops}]})
    )
    plan.publish(path_message(points, "map", stamp_of(stamp)))


def test_follows_its_plan_and_reports_stops(ros: Ros) -> None:
    """At 2 m/s along 1 m + 1 m the robot reports the pickup, then the delivery, in order."""
    robot = ros.add(FakeRobot("r0", (0.0, 0.0), speed=2.0, rate_hz=50.0, context=ros.context))
    status = ros.listen(String, "/r0/status")
    poses = ros.listen(PoseStamped, "/r0/pose")
    pts = [
        Waypoint(0, 0, "start"),
        Waypoint(1, 0, "pickup", "t0"),
        Waypoint(1, 1, "dropoff", "t0"),
    ]
    send_plan(ros, "r0", pts, 5)
    assert ros.wait(lambda: len(status) >= 2)
    events = [json.loads(m.data) for m in status]
    assert [(e["event"], e["task"]) for e in events] == [
        ("reached_pickup", "t0"),
        ("delivered", "t0"),
    ]
    assert math.dist(events[1]["position"], (1, 1)) < 1e-6
    assert poses and math.dist(robot.position, (1.0, 1.0)) < 1e-6


def test_waits_for_the_assignment_of_its_path(ros: Ros) -> None:
    """A path whose assignment entry has another stamp is not driven."""
    robot = ros.add(FakeRobot("r1", (0.0, 0.0), speed=5.0, rate_hz=50.0, context=ros.context))
    send_plan(ros, "r1", [Waypoint(0, 0, "start"), Waypoint(1, 0, "pickup", "t0")], 7)
    from nav_msgs.msg import Path

    pub = ros.probe.create_publisher(Path, "/r1/plan", latched_qos(1))
    pub.publish(
        path_message([Waypoint(0, 0, "start"), Waypoint(0, 3, "pickup", "t9")], "map", stamp_of(8))
    )
    ros.spin_for(1.0)
    assert robot.position == (0.0, 0.0) and robot.events == []


def test_dwell_then_fail_and_recover(ros: Ros) -> None:
    """Service time delays the delivery; a failure stops the robot until it recovers."""
    robot = ros.add(
        FakeRobot(
            "r2",
            (0.0, 0.0),
            speed=1.0,
            rate_hz=50.0,
            fail_at=1.5,
            recover_at=2.5,
            context=ros.context,
        )
    )
    pts = [
        Waypoint(0, 0, "start"),
        Waypoint(0.5, 0, "pickup", "t0"),
        Waypoint(4, 0, "dropoff", "t0"),
    ]
    send_plan(ros, "r2", pts, 3, services={1: 0.5})
    assert ros.wait(lambda: ("recovered", None) in robot.events)
    kinds = [e for e, _ in robot.events]
    assert kinds[:3] == ["reached_pickup", "failed", "recovered"]
    # 0.5 m + 0.5 s dwell + (1.5 - 1.0) s driving before the failure: 1.0 m, frozen until 2.5 s
    assert robot.position[0] == pytest.approx(1.0, abs=0.15)


def test_stops_from_assignment_reads_its_entry() -> None:
    """Only the robot's own entry counts; a malformed message gives nothing."""
    data = {
        "robots": [
            {
                "id": "r1",
                "path_stamp_ns": 4,
                "stops": [{"index": 2, "kind": "dropoff", "task": "t1", "service_s": 3.0}],
            }
        ]
    }
    stamp, stops = stops_from_assignment(data, "r1")
    assert stamp == 4 and stops[2].task == "t1" and stops[2].service_s == 3.0
    assert stops_from_assignment(data, "r0") is None
    assert stops_from_assignment([], "r1") is None
