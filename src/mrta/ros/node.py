"""Send an exported mrta mission to Nav2: every robot follows its waypoints.

This file runs on a ROS 2 Humble machine with Nav2 up, one namespace per
robot (e.g. ``nav2_bringup``'s multi-robot launch, or one ``bringup_launch``
per robot with ``namespace:=r0``)::

    source /opt/ros/humble/setup.bash
    python3 node.py MISSION_DIR              # MISSION_DIR from `mrta export nav2`
    python3 -m mrta.ros.node MISSION_DIR     # the same, where mrta is installed

For each robot in ``MISSION_DIR/mission.yaml`` it creates
``nav2_simple_commander.robot_navigator.BasicNavigator(namespace=...)``,
optionally publishes the robot's start as its initial pose, waits until that
robot's Nav2 is active, sends all its waypoints with ``followWaypoints`` and
then reports progress (current waypoint, the task it belongs to) until every
robot has finished. Exit code 0 when every waypoint was reached.

It needs only the Python standard library, PyYAML (``python3-yaml``, part of
every ROS install), ``rclpy`` and ``nav2_simple_commander``; the ROS modules
are imported inside :func:`run` only, so the file parses and its helpers run
(and are tested) without ROS. It keeps to Python 3.10, Humble's Python.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections.abc import Callable, Sequence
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


def progress_line(mission: RobotMission, current: int, elapsed_s: float) -> str:
    """One progress report: ``r0 [/r0]: waypoint 3/8 (dropoff t2), 41 s``."""
    total = len(mission.waypoints)
    stop = mission.stop_at(current)
    what = f" ({stop.kind} {stop.task})" if stop else " (via point)" if total else ""
    shown = min(current + 1, total)
    return (
        f"{mission.robot} [{mission.namespace}]: waypoint {shown}/{total}{what}, {elapsed_s:.0f} s"
    )


def fill_pose_stamped(msg: Any, data: dict[str, Any], stamp: Any | None = None) -> Any:
    """Copy a PoseStamped-shaped mapping into a ``geometry_msgs.msg.PoseStamped`` ``msg``.

    ``stamp`` (a ``builtin_interfaces/Time``), when given, replaces the file's stamp
    (0 in exported files: "now" is only known on the robot).
    """
    msg.header.frame_id = data["header"]["frame_id"]
    if stamp is not None:
        msg.header.stamp = stamp
    else:
        msg.header.stamp.sec = int(data["header"]["stamp"]["sec"])
        msg.header.stamp.nanosec = int(data["header"]["stamp"]["nanosec"])
    for k in ("x", "y", "z"):
        setattr(msg.pose.position, k, float(data["pose"]["position"][k]))
    for k in ("x", "y", "z", "w"):
        setattr(msg.pose.orientation, k, float(data["pose"]["orientation"][k]))
    return msg


@dataclass
class _Running:
    mission: RobotMission
    navigator: Any
    started: float
    last_report: int = -1
    done: bool = False
    outcome: str = "running"
    missed: list[int] = field(default_factory=list)


def run(
    folder: str | Path,
    *,
    robots: Sequence[str] | None = None,
    set_initial_pose: bool = False,
    wait_active: bool = True,
    timeout_s: float | None = None,
    report: Callable[[str], None] = print,
) -> int:
    """Send each robot's waypoints through its namespaced ``BasicNavigator``; 0 if all reached.

    Needs ROS 2 (``rclpy``) and ``nav2_simple_commander``; see the module docstring.
    """
    missions = load_mission(folder)
    chosen = list(missions) if robots is None else list(robots)
    unknown = [r for r in chosen if r not in missions]
    if unknown:
        raise MissionError(
            f"mission has no robot(s) {', '.join(unknown)}; it has {', '.join(missions)}"
        )
    # imported here, and by name, so that the module runs and is checked without ROS
    rclpy = importlib.import_module("rclpy")
    PoseStamped = importlib.import_module("geometry_msgs.msg").PoseStamped
    commander = importlib.import_module("nav2_simple_commander.robot_navigator")
    BasicNavigator, TaskResult = commander.BasicNavigator, commander.TaskResult

    rclpy.init()
    fleet: list[_Running] = []
    try:
        for rid in chosen:
            m = missions[rid]
            if not m.waypoints:
                report(f"{rid} [{m.namespace}]: no waypoints, nothing to do")
                continue
            nav = BasicNavigator(node_name=f"mrta_commander_{len(fleet)}", namespace=m.namespace)
            if set_initial_pose:
                nav.setInitialPose(
                    fill_pose_stamped(
                        PoseStamped(), m.raw_initial_pose, nav.get_clock().now().to_msg()
                    )
                )
            if wait_active:
                report(f"{rid} [{m.namespace}]: waiting for Nav2 to become active")
                nav.waitUntilNav2Active()
            now = nav.get_clock().now().to_msg()
            poses = [fill_pose_stamped(PoseStamped(), w, now) for w in m.raw_waypoints]
            if not nav.followWaypoints(poses):
                report(f"{rid} [{m.namespace}]: followWaypoints was rejected")
                nav.destroy_node()
                return 1
            report(f"{rid} [{m.namespace}]: following {len(poses)} waypoints")
            fleet.append(_Running(m, nav, time.monotonic()))
        start = time.monotonic()
        while not all(r.done for r in fleet):
            for r in fleet:
                if r.done:
                    continue
                if r.navigator.isTaskComplete():
                    r.done = True
                    result = r.navigator.getResult()
                    res = r.navigator.result_future.result() if r.navigator.result_future else None
                    r.missed = list(
                        getattr(getattr(res, "result", None), "missed_waypoints", []) or []
                    )
                    r.outcome = {
                        TaskResult.SUCCEEDED: "succeeded",
                        TaskResult.CANCELED: "canceled",
                        TaskResult.FAILED: "failed",
                    }.get(result, "unknown")
                    report(
                        f"{r.mission.robot} [{r.mission.namespace}]: {r.outcome} after "
                        f"{time.monotonic() - r.started:.0f} s, "
                        f"missed waypoints {r.missed or 'none'}"
                    )
                    continue
                feedback = r.navigator.getFeedback()
                current = int(getattr(feedback, "current_waypoint", 0)) if feedback else 0
                if current != r.last_report:
                    r.last_report = current
                    report(progress_line(r.mission, current, time.monotonic() - r.started))
            if timeout_s is not None and time.monotonic() - start > timeout_s:
                for r in fleet:
                    if not r.done:
                        r.navigator.cancelTask()
                        r.done, r.outcome = True, "timed out"
                        report(f"{r.mission.robot} [{r.mission.namespace}]: timed out, canceled")
        ok = all(r.outcome == "succeeded" and not r.missed for r in fleet)
        report(
            "all robots reached all their waypoints" if ok else "some waypoints were not reached"
        )
        return 0 if ok else 1
    finally:
        for r in fleet:
            r.navigator.destroy_node()
        rclpy.shutdown()


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``node.py MISSION_DIR [--robots ...] [--set-initial-pose] [--timeout S]``."""
    parser = argparse.ArgumentParser(
        prog="mrta-nav2", description="Send an mrta mission (from mrta export nav2) to Nav2."
    )
    parser.add_argument("mission", help="folder written by `mrta export nav2`")
    parser.add_argument("--robots", nargs="+", metavar="ID", help="only these robots")
    parser.add_argument(
        "--set-initial-pose",
        action="store_true",
        help="publish each robot's start as its AMCL initial pose",
    )
    parser.add_argument("--no-wait", action="store_true", help="do not wait for Nav2 to be active")
    parser.add_argument(
        "--timeout", type=float, default=None, metavar="S", help="cancel after S seconds"
    )
    args = parser.parse_args(argv)
    try:
        return run(
            args.mission,
            robots=args.robots,
            set_initial_pose=args.set_initial_pose,
            wait_active=not args.no_wait,
            timeout_s=args.timeout,
        )
    except MissionError as exc:
        print(f"mrta-nav2: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        print(f"mrta-nav2: error: {exc} (source /opt/ros/humble/setup.bash first)", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
