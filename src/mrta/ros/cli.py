"""``mrta export nav2|rosbag``: hand a plan to ROS 2."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from mrta.sim.cli import load_grid, load_plan_for

if TYPE_CHECKING:
    from mrta.paths import Waypoint
    from mrta.plan import Plan
    from mrta.problem import Problem


def _waypoints(problem: Problem, plan: Plan, spec: str | None) -> dict[str, list[Waypoint]]:
    """Straight lines, or paths around the walls of the map named by ``--map``."""
    from mrta.paths import plan_waypoints

    return plan_waypoints(problem, plan, load_grid(spec))


def cmd_export_nav2(args: argparse.Namespace) -> int:
    """``mrta export nav2``: one Nav2 waypoint YAML per robot namespace."""
    from mrta.problem import read_instance
    from mrta.ros.nav2 import export_nav2

    problem = read_instance(args.instance)
    plan = load_plan_for(problem, args.plan)
    files = export_nav2(
        problem,
        plan,
        args.out,
        waypoints=_waypoints(problem, plan, args.map),
        frame_id=args.frame_id,
        with_via=args.with_via,
        map_name=args.map,
    )
    for path in files:
        print(f"wrote {path}")
    print(
        f"send it on ROS 2 Humble with: python3 -m mrta.ros.node {args.out} "
        "(or python3 src/mrta/ros/node.py)"
    )
    return 0


def cmd_export_rosbag(args: argparse.Namespace) -> int:
    """``mrta export rosbag``: a rosbag2 folder with one nav_msgs/Path per robot."""
    from mrta.problem import read_instance
    from mrta.ros.rosbag import bag_info, export_rosbag

    problem = read_instance(args.instance)
    plan = load_plan_for(problem, args.plan)
    folder = export_rosbag(
        problem,
        plan,
        args.out,
        waypoints=_waypoints(problem, plan, args.map),
        frame_id=args.frame_id,
        storage=args.storage,
    )
    info = bag_info(folder)
    print(
        f"wrote rosbag2 bag {folder} (version {info['version']}, {info['storage']} storage, "
        f"{info['message_count']} messages): {', '.join(info['topics'])}"
    )
    print(f"replay on ROS 2 Humble with: ros2 bag play {folder}")
    return 0


def register(sub: Any) -> None:
    """Add ``mrta export`` (``nav2``, ``rosbag``) to the ``mrta`` subcommands."""
    p = sub.add_parser("export", help="hand a plan to ROS 2 (Nav2 waypoints, rosbag2)")
    kinds = p.add_subparsers(dest="export_kind", required=True, parser_class=type(p))

    for name, func, help_text, out_help in (
        (
            "nav2",
            cmd_export_nav2,
            "one Nav2 waypoint YAML per robot (geometry_msgs/PoseStamped poses)",
            "folder for mission.yaml and the robot files",
        ),
        (
            "rosbag",
            cmd_export_rosbag,
            "a ROS 2 bag with a nav_msgs/Path per robot on /<robot>/plan",
            "bag folder to create (must not exist)",
        ),
    ):
        q = kinds.add_parser(name, help=help_text, description=help_text)
        q.add_argument("instance", help="instance JSON file")
        q.add_argument("plan", help="plan JSON file (from mrta solve --out)")
        q.add_argument("--out", required=True, metavar="DIR", help=out_help)
        q.add_argument(
            "--map",
            metavar="M",
            help="ROS map (YAML + image) or 'default': route the paths around its walls",
        )
        q.add_argument("--frame-id", default="map", help="TF frame of the poses (default map)")
        if name == "nav2":
            q.add_argument(
                "--with-via",
                action="store_true",
                help="also send the via points that route around obstacles",
            )
        else:
            q.add_argument(
                "--storage",
                choices=["sqlite3", "mcap"],
                default="sqlite3",
                help="rosbag2 storage plugin (default sqlite3, Humble's default)",
            )
        q.set_defaults(func=func)
