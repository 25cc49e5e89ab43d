"""Nav2 waypoint files: one YAML per robot namespace, poses shaped like ``PoseStamped``.

``mrta export nav2 INSTANCE PLAN --out DIR`` writes::

    DIR/mission.yaml     index: instance, frame, robots and their files
    DIR/r0.yaml          robot r0: namespace, initial pose, waypoints, stops
    ...

Each waypoint is a ``geometry_msgs/PoseStamped`` written as plain data
(``header.frame_id``, ``header.stamp``, ``pose.position``,
``pose.orientation`` as a quaternion facing the next point), the list
Nav2's ``FollowWaypoints`` action (or ``nav2_simple_commander``'s
``BasicNavigator.followWaypoints``) takes once each mapping is turned into a
message. Stamps are 0: whoever sends them stamps them with the robot's clock.
:func:`mrta.ros.mission.load_mission` reads such a folder back.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from mrta.errors import InputError, MrtaWarning
from mrta.io import atomic_folder
from mrta.paths import Waypoint, plan_waypoints
from mrta.plan import Plan, check_plan
from mrta.problem import Problem
from mrta.ros.mission import MISSION_FILE, MISSION_VERSION, pose_stamped_dict
from mrta.ros.poses import check_frame_id, ros_namespace, waypoint_poses


def robot_mission_dict(
    robot_id: str,
    points: Sequence[Waypoint],
    *,
    frame_id: str = "map",
    with_via: bool = False,
    instance: str | None = None,
) -> dict[str, Any]:
    """The Nav2 file of one robot: its start as ``initial_pose``, then its waypoints.

    Without ``with_via`` only pickups and drop-offs are sent (Nav2 plans the
    way between them itself); with it the via points that route around
    obstacles are sent too.
    """
    poses = waypoint_poses(points)
    start, rest = poses[0], poses[1:]
    if not with_via:
        rest = [p for p in rest if p.kind != "via"]
    stops = [
        {"index": k, "kind": p.kind, "task": p.task}
        for k, p in enumerate(rest)
        if p.kind in ("pickup", "dropoff")
    ]
    return {
        "robot": robot_id,
        "namespace": ros_namespace(robot_id),
        "frame_id": frame_id,
        "instance": instance,
        "initial_pose": pose_stamped_dict(start.x, start.y, start.yaw, frame_id),
        "waypoints": [pose_stamped_dict(p.x, p.y, p.yaw, frame_id) for p in rest],
        "stops": stops,
    }


def export_nav2(
    problem: Problem,
    plan: Plan,
    folder: str | Path,
    *,
    waypoints: Mapping[str, Sequence[Waypoint]] | None = None,
    frame_id: str = "map",
    with_via: bool = False,
    map_name: str | None = None,
    force: bool = False,
) -> list[Path]:
    """Write ``mission.yaml`` and one waypoint file per robot into ``folder``; return the paths.

    The folder is written beside and renamed into place when complete
    (:func:`mrta.io.atomic_folder`): a failure leaves no partial folder, and
    an old mission folder is replaced as a whole (no robot file of another
    instance stays beside the new ones). A folder holding files mrta did not
    write is refused unless ``force``.

    Raises
    ------
    InputError
        If the plan does not fit the problem, the frame id is not a frame
        name, or two robots map to one ROS namespace.
    OutputError
        If the folder cannot be written (the old one is then kept).
    """
    check_plan(problem, plan)
    check_frame_id(frame_id)
    check_namespaces(problem)
    wps = plan_waypoints(problem, plan) if waypoints is None else waypoints
    folder = Path(folder)
    with atomic_folder(folder, "Nav2 mission folder", force=force) as tmp:
        entries = _write_robot_files(problem, plan, tmp, wps, frame_id, with_via)
        index = {
            "mrta_mission": MISSION_VERSION,
            "instance": problem.name,
            "frame_id": frame_id,
            "map": map_name,
            "robots": entries,
        }
        (tmp / MISSION_FILE).write_text(
            "# mrta mission: Nav2 waypoints per robot (read back with mrta.ros.load_mission)\n"
            + yaml.safe_dump(index, sort_keys=False),
            encoding="utf-8",
        )
    return [folder / MISSION_FILE, *(folder / e["file"] for e in entries)]


def check_namespaces(problem: Problem) -> None:
    """Raise :class:`InputError` if two robot ids map to one ROS namespace (``r-1``, ``r_1``)."""
    seen: dict[str, str] = {}
    for robot in problem.robots:
        with warnings.catch_warnings():  # the export warns about renamed ids, once
            warnings.simplefilter("ignore", MrtaWarning)
            ns = ros_namespace(robot.id)
        if ns in seen:
            raise InputError(
                f"robots {seen[ns]!r} and {robot.id!r} map to one ROS namespace {ns!r}; "
                "rename one of them"
            )
        seen[ns] = robot.id


def _write_robot_files(
    problem: Problem,
    plan: Plan,
    folder: Path,
    wps: Mapping[str, Sequence[Waypoint]],
    frame_id: str,
    with_via: bool,
) -> list[dict[str, Any]]:
    """Write one waypoint file per robot into ``folder``; return the mission's robot entries."""
    entries: list[dict[str, Any]] = []
    for robot in problem.robots:
        pts = list(wps.get(robot.id, ()))
        if not pts:
            raise InputError(f"no waypoints for robot {robot.id!r}")
        doc = robot_mission_dict(
            robot.id, pts, frame_id=frame_id, with_via=with_via, instance=problem.name
        )
        name = f"{doc['namespace'].strip('/')}.yaml"
        path = folder / name
        header = (
            f"# mrta Nav2 waypoints of robot {robot.id} ({problem.name}): "
            f"{len(plan.route(robot.id))} tasks, {len(doc['waypoints'])} waypoints.\n"
            "# waypoints: geometry_msgs/PoseStamped for BasicNavigator.followWaypoints\n"
        )
        path.write_text(header + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        entries.append(
            {
                "id": robot.id,
                "namespace": doc["namespace"],
                "file": name,
                "num_tasks": len(plan.route(robot.id)),
                "num_waypoints": len(doc["waypoints"]),
            }
        )
    return entries
