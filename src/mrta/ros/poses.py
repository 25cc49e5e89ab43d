"""Waypoints to planar poses: each pose faces the next point of the path."""

from __future__ import annotations

import itertools
import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

from mrta.errors import InputError, MrtaWarning
from mrta.paths import Waypoint

_ROS_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class PlannedPose:
    """A pose of a robot's route: position (m), yaw (rad), and what it is.

    ``kind`` is a :data:`mrta.paths.WAYPOINT_KINDS` entry; ``task`` the task of
    a pickup or drop-off.
    """

    x: float
    y: float
    yaw: float
    kind: str
    task: str | None = None


def waypoint_poses(points: Sequence[Waypoint]) -> list[PlannedPose]:
    """Poses through ``points``, each turned towards the next point.

    The last pose keeps the heading it arrived with; a point repeated in place
    keeps the heading before it (a lone point faces +x).

    Examples
    --------
    >>> pts = [Waypoint(0, 0, "start"), Waypoint(0, 2, "pickup", "t0")]
    >>> pts.append(Waypoint(1, 2, "dropoff", "t0"))
    >>> [round(p.yaw, 4) for p in waypoint_poses(pts)]
    [1.5708, 0.0, 0.0]
    """
    out: list[PlannedPose] = []
    yaw = 0.0
    headings: list[float | None] = []
    for a, b in itertools.pairwise(points):
        d = math.hypot(b.x - a.x, b.y - a.y)
        headings.append(math.atan2(b.y - a.y, b.x - a.x) if d > 1e-9 else None)
    # a pose without a heading of its own takes the one before it (or the next one at the start)
    first = next((h for h in headings if h is not None), 0.0)
    yaw = first
    for k, p in enumerate(points):
        h = headings[k] if k < len(headings) else None
        if h is not None:
            yaw = h
        out.append(PlannedPose(float(p.x), float(p.y), yaw, p.kind, p.task))
    return out


def ros_namespace(robot_id: str) -> str:
    """The ROS namespace of a robot: ``/<robot_id>``.

    An id that is not a valid ROS name (letters, digits, underscores, starting
    with a letter) is made into one, with a warning naming the change.
    """
    if _ROS_NAME.match(robot_id):
        return f"/{robot_id}"
    name = re.sub(r"[^A-Za-z0-9_]", "_", robot_id)
    if not name or not name[0].isalpha():
        name = f"robot_{name}"
    warnings.warn(
        f"robot id {robot_id!r} is not a valid ROS name; using namespace '/{name}'",
        MrtaWarning,
        stacklevel=2,
    )
    return f"/{name}"


def check_frame_id(frame_id: str) -> str:
    """``frame_id`` if it is a usable TF frame name, else :class:`InputError`."""
    if not isinstance(frame_id, str) or not re.match(r"^[A-Za-z][A-Za-z0-9_/]*$", frame_id):
        raise InputError(f"frame id must be a TF frame name such as 'map', got {frame_id!r}")
    return frame_id
