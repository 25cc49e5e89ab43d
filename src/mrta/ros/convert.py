"""ROS 2 messages to and from mrta's plain data: poses, paths, JSON strings, time.

Imports the message packages; load it after :func:`mrta.ros.runtime.require_ros`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import String

from mrta.errors import InputError
from mrta.limits import coordinate
from mrta.paths import Waypoint
from mrta.problem import Point
from mrta.ros.mission import yaw_to_quaternion
from mrta.ros.poses import waypoint_poses


def pose_point(msg: Any, where: str) -> Point:
    """``(x, y)`` of a ``PoseStamped`` or ``PoseWithCovarianceStamped``.

    Raises
    ------
    InputError
        If the position is not finite.
    """
    pose = msg.pose.pose if hasattr(msg.pose, "covariance") else msg.pose
    x, y = float(pose.position.x), float(pose.position.y)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{where}: ({x}, {y}) is not a finite point")
    return (coordinate(x, f"{where}: x"), coordinate(y, f"{where}: y"))  # 1e308 is finite


def stamp_of(seconds_ns: int) -> Any:
    """A ``builtin_interfaces/Time`` of ``seconds_ns`` nanoseconds."""
    from builtin_interfaces.msg import Time

    return Time(sec=int(seconds_ns // 1_000_000_000), nanosec=int(seconds_ns % 1_000_000_000))


def stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def pose_stamped(x: float, y: float, yaw: float, frame_id: str, stamp: Any) -> Any:
    """A ``geometry_msgs/PoseStamped`` at ``(x, y)`` facing ``yaw`` radians."""
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    qx, qy, qz, qw = yaw_to_quaternion(yaw)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    return msg


def path_message(points: Sequence[Waypoint], frame_id: str, stamp: Any) -> Any:
    """A ``nav_msgs/Path`` through ``points``, each pose facing the next one.

    An empty ``points`` gives an empty path: the robot has nothing to do.
    """
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.poses = [pose_stamped(p.x, p.y, p.yaw, frame_id, stamp) for p in waypoint_poses(points)]
    return msg


def path_points(msg: Any) -> list[Point]:
    """The ``(x, y)`` of every pose of a ``nav_msgs/Path``."""
    return [(float(p.pose.position.x), float(p.pose.position.y)) for p in msg.poses]


def _finite(data: Any) -> Any:
    """``data`` with every infinite or NaN float replaced by ``None`` (strict JSON)."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data


def json_message(data: Any) -> Any:
    """A ``std_msgs/String`` carrying ``data`` as strict JSON (non-finite numbers as null).

    Examples
    --------
    >>> json_message({"eta_s": float("inf"), "route": ["t0"]}).data
    '{"eta_s": null, "route": ["t0"]}'
    """
    return String(data=json.dumps(_finite(data), allow_nan=False))


def text_message(text: str) -> Any:
    """A ``std_msgs/String`` carrying ``text``."""
    return String(data=text)
