"""Exported Nav2 missions: the files ``mrta export nav2`` writes, read back and checked.

A mission folder holds ``mission.yaml`` (the index) and one file per robot
with its namespace, initial pose and waypoints as ``geometry_msgs/PoseStamped``
data (see :mod:`mrta.ros.nav2`). :func:`load_mission` reads such a folder and
rejects malformed files with :class:`MissionError`. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Name of the index file of an exported mission.
MISSION_FILE = "mission.yaml"
#: Format version written into ``mission.yaml``.
MISSION_VERSION = 1


class MissionError(ValueError):
    """An exported mission folder or file is unreadable or malformed."""


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` radians about z.

    Examples
    --------
    >>> [round(c, 4) for c in yaw_to_quaternion(math.pi / 2)]
    [0.0, 0.0, 0.7071, 0.7071]
    """
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z, radians in ``(-pi, pi]``) of a quaternion.

    Examples
    --------
    >>> round(quaternion_to_yaw(*yaw_to_quaternion(-2.0)), 6)
    -2.0
    """
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_stamped_dict(
    x: float, y: float, yaw: float, frame_id: str = "map", stamp_ns: int = 0
) -> dict[str, Any]:
    """A ``geometry_msgs/PoseStamped`` as plain data (the layout of ``ros2 topic echo``)."""
    qx, qy, qz, qw = yaw_to_quaternion(yaw)
    return {
        "header": {
            "stamp": {
                "sec": int(stamp_ns // 1_000_000_000),
                "nanosec": int(stamp_ns % 1_000_000_000),
            },
            "frame_id": frame_id,
        },
        "pose": {
            "position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


@dataclass(frozen=True)
class Pose2D:
    """A planar pose read from a PoseStamped: metres and radians, in ``frame_id``."""

    x: float
    y: float
    yaw: float
    frame_id: str = "map"


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MissionError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise MissionError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def pose_from_dict(data: Any, where: str) -> Pose2D:
    """Read a PoseStamped-shaped mapping (``header``, ``pose.position``, ``pose.orientation``)."""
    d = _mapping(data, where)
    header = _mapping(d.get("header"), f"{where}.header")
    frame = header.get("frame_id")
    if not isinstance(frame, str) or not frame:
        raise MissionError(f"{where}.header.frame_id: expected a frame name, got {frame!r}")
    pose = _mapping(d.get("pose"), f"{where}.pose")
    pos = _mapping(pose.get("position"), f"{where}.pose.position")
    ori = _mapping(pose.get("orientation"), f"{where}.pose.orientation")
    q = [_number(ori.get(k), f"{where}.pose.orientation.{k}") for k in ("x", "y", "z", "w")]
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > 1e-3:
        raise MissionError(f"{where}.pose.orientation: not a unit quaternion (norm {norm:.4f})")
    return Pose2D(
        _number(pos.get("x"), f"{where}.pose.position.x"),
        _number(pos.get("y"), f"{where}.pose.position.y"),
        quaternion_to_yaw(*q),
        frame,
    )


@dataclass(frozen=True)
class Stop:
    """Waypoint ``index`` of a route is the ``kind`` (pickup / dropoff) of ``task``."""

    index: int
    kind: str
    task: str


@dataclass(frozen=True)
class RobotMission:
    """What one robot is sent: its namespace, start and waypoints, as exported."""

    robot: str
    namespace: str
    frame_id: str
    initial_pose: Pose2D
    waypoints: list[Pose2D]
    stops: list[Stop] = field(default_factory=list)
    raw_initial_pose: dict[str, Any] = field(default_factory=dict, repr=False)
    raw_waypoints: list[dict[str, Any]] = field(default_factory=list, repr=False)

    def stop_at(self, index: int) -> Stop | None:
        """The task stop at waypoint ``index``, if it is one (not a via point)."""
        for s in self.stops:
            if s.index == index:
                return s
        return None


def _load_yaml(path: Path) -> Any:
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MissionError(f"{str(path)!r} is not valid YAML: {exc}") from None


def read_robot_mission(path: str | Path) -> RobotMission:
    """Read one robot's waypoint file written by ``mrta export nav2``.

    Raises
    ------
    MissionError
        If the file is missing, not YAML, or not shaped as exported.
    """
    path = Path(path)
    where = path.name
    d = _mapping(_load_yaml(path), where)
    robot, ns, frame = d.get("robot"), d.get("namespace"), d.get("frame_id")
    for key, value in (("robot", robot), ("namespace", ns), ("frame_id", frame)):
        if not isinstance(value, str) or not value:
            raise MissionError(f"{where}: {key!r} must be a non-empty string, got {value!r}")
    assert isinstance(robot, str) and isinstance(ns, str) and isinstance(frame, str)
    raw_wps = d.get("waypoints")
    if not isinstance(raw_wps, list):
        raise MissionError(f"{where}: 'waypoints' must be a list of PoseStamped mappings")
    waypoints = [pose_from_dict(w, f"{where}: waypoints[{k}]") for k, w in enumerate(raw_wps)]
    for k, w in enumerate(waypoints):
        if w.frame_id != frame:
            raise MissionError(f"{where}: waypoints[{k}] is in frame {w.frame_id!r}, not {frame!r}")
    initial = pose_from_dict(d.get("initial_pose"), f"{where}: initial_pose")
    stops = []
    raw_stops = d.get("stops", [])
    if not isinstance(raw_stops, list):
        raise MissionError(f"{where}: 'stops' must be a list")
    for k, s in enumerate(raw_stops):
        s = _mapping(s, f"{where}: stops[{k}]")
        index, kind, task = s.get("index"), s.get("kind"), s.get("task")
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(waypoints):
            raise MissionError(f"{where}: stops[{k}].index {index!r} is not a waypoint index")
        if kind not in ("pickup", "dropoff") or not isinstance(task, str):
            raise MissionError(f"{where}: stops[{k}] needs kind pickup/dropoff and a task id")
        stops.append(Stop(index, kind, task))
    return RobotMission(robot, ns, frame, initial, waypoints, stops, d["initial_pose"], raw_wps)


def load_mission(folder: str | Path) -> dict[str, RobotMission]:
    """Read every robot of an exported mission folder (``mission.yaml`` + one file per robot).

    Raises
    ------
    MissionError
        If the folder, its index or a robot file is missing or malformed.
    """
    folder = Path(folder)
    index_path = folder / MISSION_FILE
    if not index_path.is_file():
        raise MissionError(
            f"{str(folder)!r} holds no {MISSION_FILE} (write it with mrta export nav2)"
        )
    index = _mapping(_load_yaml(index_path), MISSION_FILE)
    if index.get("mrta_mission") != MISSION_VERSION:
        raise MissionError(
            f"{MISSION_FILE}: unsupported mission format {index.get('mrta_mission')!r} "
            f"(expected {MISSION_VERSION})"
        )
    robots = index.get("robots")
    if not isinstance(robots, list) or not robots:
        raise MissionError(f"{MISSION_FILE}: 'robots' must be a non-empty list")
    out: dict[str, RobotMission] = {}
    for k, entry in enumerate(robots):
        entry = _mapping(entry, f"{MISSION_FILE}: robots[{k}]")
        name = entry.get("file")
        if not isinstance(name, str) or "/" in name or name.startswith("."):
            raise MissionError(
                f"{MISSION_FILE}: robots[{k}].file must be a file name, got {name!r}"
            )
        mission = read_robot_mission(folder / name)
        if mission.robot != entry.get("id"):
            raise MissionError(
                f"{name}: robot {mission.robot!r} does not match its index entry "
                f"{entry.get('id')!r}"
            )
        out[mission.robot] = mission
    return out
