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

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from mrta.errors import InputError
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
) -> list[Path]:
    """Write ``mission.yaml`` and one waypoint file per robot into ``folder``; return the paths.

    Raises
    ------
    InputError
        If the plan does not fit the problem or the frame id is not a frame name.
    """
    check_plan(problem, plan)
    check_frame_id(frame_id)
    wps = plan_waypoints(problem, plan) if waypoints is None else waypoints
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    entries: list[dict[str, Any]] = []
    for robot in problem.robots:
        pts = list(wps.get(robot.id, ()))
        if not pts:
            raise InputError(f"no waypoints for robot {robot.id!r}")
        doc = robot_mission_dict(
            robot.id, pts, frame_id=frame_id, with_via=with_via, instance=problem.name
        )
        name = f"{doc['namespace'].strip('/')}.yaml"
        if any(e["file"] == name for e in entries):
            raise InputError(f"robots {entries[-1]['id']!r} and {robot.id!r} map to one namespace")
        path = folder / name
        header = (
            f"# mrta Nav2 waypoints of robot {robot.id} ({problem.name}): "
            f"{len(plan.route(robot.id))} tasks, {len(doc['waypoints'])} waypoints.\n"
            "# waypoints: geometry_msgs/PoseStamped for BasicNavigator.followWaypoints\n"
        )
        path.write_text(header + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        written.append(path)
        entries.append(
            {
                "id": robot.id,
                "namespace": doc["namespace"],
                "file": name,
                "num_tasks": len(plan.route(robot.id)),
                "num_waypoints": len(doc["waypoints"]),
            }
        )
    index = {
        "mrta_mission": MISSION_VERSION,
        "instance": problem.name,
        "frame_id": frame_id,
        "map": map_name,
        "robots": entries,
    }
    path = folder / MISSION_FILE
    path.write_text(
        "# mrta mission: Nav2 waypoints per robot (read back with mrta.ros.load_mission)\n"
        + yaml.safe_dump(index, sort_keys=False),
        encoding="utf-8",
    )
    written.insert(0, path)
    return written
