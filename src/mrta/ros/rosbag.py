"""ROS 2 bag of a plan: one ``nav_msgs/msg/Path`` per robot on ``/<robot>/plan``.

Written with ``rosbags`` and its ROS 2 Humble typestore
(``rosbags.typesys.Stores.ROS2_HUMBLE``) as a rosbag2 folder in metadata
format **version 8** (the oldest ``rosbags`` writes; Humble's rosbag2 reads it,
whereas version 9 stores QoS profiles in a layout Humble cannot parse) with
the **sqlite3** storage plugin (Humble's default; ``mcap`` needs
``ros-humble-rosbag2-storage-mcap``).

Each topic holds one message, offered with reliable, transient-local QoS so a
subscriber that joins late (RViz) still gets the path. Replay on Humble::

    source /opt/ros/humble/setup.bash
    ros2 bag info DIR
    ros2 bag play DIR          # then e.g. `ros2 topic echo /r0/plan --once`
"""

from __future__ import annotations

import errno
import sqlite3
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrta.errors import InputError
from mrta.io import atomic_folder
from mrta.paths import Waypoint, plan_waypoints
from mrta.plan import Plan, check_plan
from mrta.problem import Problem
from mrta.ros.mission import quaternion_to_yaw, yaw_to_quaternion
from mrta.ros.nav2 import check_namespaces
from mrta.ros.poses import check_frame_id, ros_namespace, waypoint_poses

#: Message type written per robot.
PATH_MSGTYPE = "nav_msgs/msg/Path"
#: Storage plugins ``export_rosbag`` can write.
STORAGES = ("sqlite3", "mcap")


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _latched_qos() -> Any:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    zero = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


def path_message(
    points: Sequence[Waypoint], frame_id: str, stamp_ns: int, typestore: Any | None = None
) -> Any:
    """A ``nav_msgs/msg/Path`` (rosbags Humble type) through ``points``, start included."""
    ts = typestore if typestore is not None else _typestore()
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    PoseStamped = ts.types["geometry_msgs/msg/PoseStamped"]
    Pose = ts.types["geometry_msgs/msg/Pose"]
    Point = ts.types["geometry_msgs/msg/Point"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    Path_ = ts.types[PATH_MSGTYPE]
    stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    poses = []
    for p in waypoint_poses(points):
        qx, qy, qz, qw = yaw_to_quaternion(p.yaw)
        poses.append(
            PoseStamped(
                header=Header(stamp=stamp, frame_id=frame_id),
                pose=Pose(
                    position=Point(x=p.x, y=p.y, z=0.0),
                    orientation=Quaternion(x=qx, y=qy, z=qz, w=qw),
                ),
            )
        )
    return Path_(header=Header(stamp=stamp, frame_id=frame_id), poses=poses)


def export_rosbag(
    problem: Problem,
    plan: Plan,
    folder: str | Path,
    *,
    waypoints: Mapping[str, Sequence[Waypoint]] | None = None,
    frame_id: str = "map",
    storage: str = "sqlite3",
    stamp_ns: int | None = None,
    force: bool = False,
) -> Path:
    """Write the plan as a rosbag2 folder (version 8) with ``/<robot>/plan`` topics.

    Parameters
    ----------
    folder
        Bag folder to write. It is written beside and renamed into place when
        complete (:func:`mrta.io.atomic_folder`), so a failure (a full disk)
        leaves no partial bag; an existing folder is refused unless it is an
        empty or mrta-made one, or ``force``.
    stamp_ns
        Message and bag time in nanoseconds since the epoch (now by default).

    Raises
    ------
    InputError
        If the plan does not fit the problem, two robots map to one topic,
        or the storage is unknown.
    OutputError
        If the folder cannot be written (what was there is kept).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.errors import WriterError

    check_plan(problem, plan)
    check_frame_id(frame_id)
    if storage not in STORAGES:
        raise InputError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
    check_namespaces(problem)
    folder = Path(folder)
    wps = plan_waypoints(problem, plan) if waypoints is None else waypoints
    for robot in problem.robots:
        if not wps.get(robot.id):
            raise InputError(f"no waypoints for robot {robot.id!r}")
    stamp = time.time_ns() if stamp_ns is None else int(stamp_ns)
    ts = _typestore()
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    with atomic_folder(folder, "bag folder", force=force, create=False) as tmp:
        try:
            with Writer(tmp, version=8, storage_plugin=plugin) as writer:
                for robot in problem.robots:
                    conn = writer.add_connection(
                        f"{ros_namespace(robot.id)}/plan",
                        PATH_MSGTYPE,
                        typestore=ts,
                        offered_qos_profiles=[_latched_qos()],
                    )
                    msg = path_message(list(wps[robot.id]), frame_id, stamp, ts)
                    writer.write(conn, stamp, ts.serialize_cdr(msg, PATH_MSGTYPE))
        except (sqlite3.Error, WriterError) as exc:  # e.g. a full disk inside sqlite
            raise OSError(errno.EIO, f"the bag writer failed: {exc}") from None
    return folder


@dataclass(frozen=True)
class BagPath:
    """A ``nav_msgs/Path`` read back from a bag: its topic, frame and ``(x, y, yaw)`` poses."""

    topic: str
    frame_id: str
    stamp_ns: int
    poses: list[tuple[float, float, float]]


def read_rosbag(folder: str | Path) -> dict[str, BagPath]:
    """Read every ``nav_msgs/msg/Path`` topic of a bag (last message per topic).

    Raises
    ------
    InputError
        If the folder is not a readable rosbag2 bag.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError

    ts = _typestore()
    out: dict[str, BagPath] = {}
    try:
        with Reader(Path(folder)) as reader:
            conns = [c for c in reader.connections if c.msgtype == PATH_MSGTYPE]
            for conn, stamp, raw in reader.messages(connections=conns):
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                poses = [
                    (
                        float(p.pose.position.x),
                        float(p.pose.position.y),
                        quaternion_to_yaw(
                            p.pose.orientation.x,
                            p.pose.orientation.y,
                            p.pose.orientation.z,
                            p.pose.orientation.w,
                        ),
                    )
                    for p in msg.poses
                ]
                out[conn.topic] = BagPath(conn.topic, msg.header.frame_id, int(stamp), poses)
    except (ReaderError, FileNotFoundError) as exc:  # rosbags: no folder or no metadata.yaml
        raise InputError(f"cannot read bag {str(folder)!r}: {exc}") from None
    return out


def bag_info(folder: str | Path) -> dict[str, Any]:
    """Format version, storage and topics of a bag, from its ``metadata.yaml``."""
    import yaml

    meta = yaml.safe_load((Path(folder) / "metadata.yaml").read_text(encoding="utf-8"))
    info = meta["rosbag2_bagfile_information"]
    return {
        "version": info["version"],
        "storage": info["storage_identifier"],
        "topics": sorted(t["topic_metadata"]["name"] for t in info["topics_with_message_count"]),
        "message_count": info["message_count"],
    }
