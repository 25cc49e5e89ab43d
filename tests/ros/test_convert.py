"""ROS 2 messages to and from plain data, built without a context (no DDS needed)."""

from __future__ import annotations

import json
import math

import pytest
from ros_helpers import ros_or_skip

ros_or_skip()

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped  # noqa: E402

from mrta.errors import InputError  # noqa: E402
from mrta.paths import Waypoint  # noqa: E402
from mrta.ros.convert import (  # noqa: E402
    json_message,
    path_message,
    path_points,
    pose_point,
    pose_stamped,
    stamp_ns,
    stamp_of,
    text_message,
)
from mrta.ros.mission import quaternion_to_yaw  # noqa: E402


def _yaw(msg: PoseStamped) -> float:
    o = msg.pose.orientation
    return quaternion_to_yaw(o.x, o.y, o.z, o.w)


@pytest.mark.parametrize("ns", [0, 999_999_999, 1_000_000_000, 1_700_000_123_456_789_012])
def test_stamps_round_trip(ns: int) -> None:
    """Nanoseconds -> Time -> nanoseconds is the identity; sec and nanosec are divmod's."""
    stamp = stamp_of(ns)
    assert (stamp.sec, stamp.nanosec) == divmod(ns, 1_000_000_000)
    assert stamp_ns(stamp) == ns


def test_pose_stamped_then_pose_point() -> None:
    """A PoseStamped holds the position, frame, stamp and a unit quaternion of the yaw."""
    msg = pose_stamped(1.5, -2.0, 2.5, "odom", stamp_of(42))
    assert msg.header.frame_id == "odom" and stamp_ns(msg.header.stamp) == 42
    o = msg.pose.orientation
    assert math.isclose(o.x**2 + o.y**2 + o.z**2 + o.w**2, 1.0)
    assert _yaw(msg) == pytest.approx(2.5)
    assert pose_point(msg, "/r0/pose") == (1.5, -2.0)


def test_pose_point_reads_a_pose_with_covariance() -> None:
    """AMCL's PoseWithCovarianceStamped is read through its inner pose."""
    msg = PoseWithCovarianceStamped()
    msg.pose.pose.position.x, msg.pose.pose.position.y = 4.0, 5.0
    assert pose_point(msg, "/r0/amcl_pose") == (4.0, 5.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_pose_names_where_it_came_from(bad: float) -> None:
    """A NaN or infinite coordinate is one InputError naming the topic."""
    msg = pose_stamped(0.0, 0.0, 0.0, "map", stamp_of(0))
    msg.pose.position.y = bad
    with pytest.raises(InputError, match=r"^/r1/pose: \(0\.0, .*\) is not a finite point$"):
        pose_point(msg, "/r1/pose")


def test_path_round_trip_faces_each_next_point() -> None:
    """path_points gives the waypoints back; each pose faces the next, the last keeps its yaw."""
    pts = [
        Waypoint(0, 0, "start"),
        Waypoint(3, 4, "via"),  # its next point is in place: it keeps the heading before it
        Waypoint(3, 4, "pickup", "t0"),
        Waypoint(0, 4, "dropoff", "t0"),
    ]
    msg = path_message(pts, "map", stamp_of(7))
    assert path_points(msg) == [(p.x, p.y) for p in pts]
    heading = math.atan2(4, 3)
    assert [_yaw(p) for p in msg.poses] == pytest.approx([heading, heading, math.pi, math.pi])
    assert msg.header.frame_id == "map" and stamp_ns(msg.header.stamp) == 7
    assert all(p.header.frame_id == "map" and stamp_ns(p.header.stamp) == 7 for p in msg.poses)


def test_an_empty_path_has_no_poses() -> None:
    """No points: an empty Path in the frame (the robot has nothing to do)."""
    msg = path_message([], "map", stamp_of(0))
    assert msg.poses == [] and path_points(msg) == [] and msg.header.frame_id == "map"


def test_json_message_is_strict_json() -> None:
    """Non-finite numbers become null at any depth; tuples become lists; finite values stay."""
    data = {"a": [1.5, math.nan, (math.inf, "x")], "b": {"c": -math.inf, "d": 2}, "e": None}
    text = json_message(data).data
    parsed = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict {c}"))
    assert parsed == {"a": [1.5, None, [None, "x"]], "b": {"c": None, "d": 2}, "e": None}


def test_text_message_carries_the_text() -> None:
    """The String holds the text unchanged, non-ASCII included."""
    assert text_message('{"ok": "ü"}').data == '{"ok": "ü"}'
