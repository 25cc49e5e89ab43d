"""``mrta export nav2|rosbag`` (hand a plan to ROS 2) and ``mrta ros run|fake-robot|demo``."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from typing import TYPE_CHECKING, Any

from mrta.argtypes import int_at_least, non_negative_float, positive_float
from mrta.errors import InputError
from mrta.io import check_output_folder
from mrta.loaders import load_grid, load_instance, load_plan_for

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
    from mrta.ros.nav2 import check_namespaces, export_nav2

    check_output_folder(args.out, "--out", force=args.force)
    problem = load_instance(args.instance)
    check_namespaces(problem)
    plan = load_plan_for(problem, args.plan)
    files = export_nav2(
        problem,
        plan,
        args.out,
        waypoints=_waypoints(problem, plan, args.map),
        frame_id=args.frame_id,
        with_via=args.with_via,
        map_name=args.map,
        force=args.force,
    )
    for path in files:
        print(f"wrote {path}")
    print(
        "each robot file lists geometry_msgs/PoseStamped waypoints for Nav2's "
        "FollowWaypoints (see docs/ros.md); for live dispatch run: mrta ros run"
    )
    return 0


def cmd_export_rosbag(args: argparse.Namespace) -> int:
    """``mrta export rosbag``: a rosbag2 folder with one nav_msgs/Path per robot."""
    from mrta.ros.nav2 import check_namespaces
    from mrta.ros.rosbag import bag_info, export_rosbag

    check_output_folder(args.out, "--out", force=args.force)
    problem = load_instance(args.instance)
    check_namespaces(problem)
    plan = load_plan_for(problem, args.plan)
    folder = export_rosbag(
        problem,
        plan,
        args.out,
        waypoints=_waypoints(problem, plan, args.map),
        frame_id=args.frame_id,
        storage=args.storage,
        force=args.force,
    )
    info = bag_info(folder)
    print(
        f"wrote rosbag2 bag {folder} (version {info['version']}, {info['storage']} storage, "
        f"{info['message_count']} messages): {', '.join(info['topics'])}"
    )
    print(f"replay on ROS 2 Humble with: ros2 bag play {folder}")
    return 0


def register(sub: Any) -> None:
    """Add ``mrta export`` (``nav2``, ``rosbag``) and ``mrta ros`` to the ``mrta`` subcommands."""
    register_ros(sub)
    p = sub.add_parser(
        "export", help="hand a plan to ROS 2 (Nav2 waypoints, rosbag2) or write Li & Lim routes"
    )
    kinds = p.add_subparsers(dest="export_kind", required=True, parser_class=type(p))
    from mrta.lilim_cli import register_export as register_lilim

    register_lilim(kinds)

    for name, func, help_text, out_help in (
        (
            "nav2",
            cmd_export_nav2,
            "one Nav2 waypoint YAML per robot (geometry_msgs/PoseStamped poses)",
            "folder for mission.yaml and the robot files (new, empty or written by mrta)",
        ),
        (
            "rosbag",
            cmd_export_rosbag,
            "a ROS 2 bag with a nav_msgs/Path per robot on /<robot>/plan",
            "bag folder to write (new, empty or written by mrta; others need --force)",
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
        q.add_argument(
            "--force",
            action="store_true",
            help="replace an --out folder that holds files mrta did not write",
        )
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


# --- mrta ros: the live ROS 2 nodes -------------------------------------------------------


def _point_arg(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        x, y = (float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"({x}, {y}) is not a finite point")
    return (x, y)


def _robots_arg(text: str) -> list[str]:
    return [r.strip() for r in text.split(",")]


def _quiet_ros_warnings() -> None:
    """rclpy and lark (its message generators) raise DeprecationWarnings about themselves."""
    for module in ("rclpy", "lark"):
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=module)
    warnings.filterwarnings("ignore", message="module 'sre_", category=DeprecationWarning)


def _node_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The dispatcher parameters given on the command line (they win over --ros-args)."""
    given = {
        "robots": args.robots,
        "map": args.map,
        "objective": args.objective,
        "policy": args.policy,
        "replan_budget": args.replan_budget,
        "robot_speed": args.robot_speed,
        "robot_skills": args.skills,
        "frame_id": args.frame_id,
        "nav2": args.nav2,
        "seed": args.seed,
        "db": args.db,
    }
    return {k: v for k, v in given.items() if v is not None}


def cmd_ros_run(args: argparse.Namespace) -> int:
    """``mrta ros run``: the dispatcher node, until Ctrl-C."""
    _quiet_ros_warnings()
    from mrta.ros.runtime import require_ros
    from mrta.ros.settings import settings_from_parameters

    settings = settings_from_parameters(_node_overrides(args))  # bad options: one line first
    if settings.db:  # a bad, foreign or busy store file: one line before ROS starts
        from mrta.store import Store

        Store.open(settings.db).close()
    require_ros()
    from mrta.ros.app import run_dispatcher

    return run_dispatcher(
        _node_overrides(args),
        use_sim_time=args.use_sim_time,
        ros_args=args.ros_args or (),
        duration_s=args.duration,
    )


def cmd_ros_fake_robot(args: argparse.Namespace) -> int:
    """``mrta ros fake-robot``: a stand-in robot following its /R/plan, until Ctrl-C."""
    _quiet_ros_warnings()
    from mrta.ros.runtime import require_ros
    from mrta.ros.settings import check_robot_ids

    check_robot_ids([args.robot])  # bad options: one line before ROS starts
    if args.recover_at is not None and (args.fail_at is None or args.recover_at <= args.fail_at):
        raise InputError("--recover-at needs a --fail-at before it")
    require_ros()
    from mrta.ros.app import run_fake_robot

    return run_fake_robot(
        args.robot,
        args.start,
        speed=args.speed,
        fail_at=args.fail_at,
        recover_at=args.recover_at,
        rate_hz=args.rate,
        use_sim_time=args.use_sim_time,
        ros_args=args.ros_args or (),
        duration_s=args.duration,
    )


def cmd_ros_demo(args: argparse.Namespace) -> int:
    """``mrta ros demo``: dispatcher + 3 fake robots + a stream of tasks over ROS 2."""
    _quiet_ros_warnings()
    from mrta.dispatch import Dispatcher
    from mrta.generate import paper_scenario
    from mrta.ros.demo import delivery_table, parse_fail, run_demo
    from mrta.ros.runtime import require_ros

    fail = parse_fail(args.fail) if args.fail else None
    problem = paper_scenario(args.tasks, args.seed, load_grid(args.map))
    budget = {} if args.replan_budget is None else {"replan_budget": args.replan_budget}
    # the dispatcher's own checks of the options, before any process starts
    Dispatcher(problem.robots, objective=args.objective, policy=args.policy, **budget)
    require_ros()
    options = ["--objective", args.objective, "--policy", args.policy]
    if args.replan_budget is not None:
        options += ["--replan-budget", str(args.replan_budget)]
    print(
        f"mrta ros demo: {problem.num_tasks} tasks for {problem.num_robots} fake robots, "
        f"one every {args.interval:g} s, time x{args.time_scale:g}"
        + (f", map {args.map}" if args.map else "")
    )
    result = run_demo(
        problem,
        interval_s=args.interval,
        time_scale=args.time_scale,
        map_spec=args.map,
        node_options=options,
        fail=fail,
        timeout_s=args.timeout,
        domain_id=args.domain_id,
        verbose=args.verbose,
    )
    for line in delivery_table(result):
        print(line)
    for line in result.refused:
        print(f"refused: {line}")
    missing = [t.id for t in problem.tasks if t.id not in result.delivered]
    if result.stopped:
        print(f"mrta: error: node(s) stopped early: {', '.join(result.stopped)}", file=sys.stderr)
    if result.interrupted:
        print("mrta: demo interrupted", file=sys.stderr)
        return 130
    if missing:
        why = "" if result.stopped else f" within {args.timeout:g} s"
        print(f"mrta: error: not delivered{why}: {', '.join(missing)}", file=sys.stderr)
        return 1
    return 0


def _add_ros_common(q: argparse.ArgumentParser) -> None:
    q.add_argument(
        "--use-sim-time", action="store_true", help="follow /clock instead of the system clock"
    )
    q.add_argument(
        "--duration", type=positive_float, metavar="S", help="stop after S wall-clock seconds"
    )
    q.add_argument(
        "--ros-args",
        nargs=argparse.REMAINDER,
        metavar="...",
        help="everything after it goes to ROS (e.g. --ros-args -p objective:=makespan)",
    )


def register_ros(sub: Any) -> None:
    """Add ``mrta ros`` (``run``, ``fake-robot``, ``demo``) to the ``mrta`` subcommands."""
    from mrta.ros.settings import NAV2_MODES, PARAMETERS, ROBOT_SPEED_MPS

    p = sub.add_parser("ros", help="run the dispatcher as a ROS 2 node, fake robots, a demo")
    kinds = p.add_subparsers(dest="ros_kind", required=True, parser_class=type(p))

    q = kinds.add_parser(
        "run",
        help="the dispatcher node: poses and task requests in, /R/plan paths out",
        description="The mrta dispatcher as a ROS 2 node (see docs/ros.md). Options set the "
        "node's ROS parameters of the same name and win over --ros-args -p.",
    )
    q.add_argument(
        "--robots", type=_robots_arg, metavar="R0,R1,...", help="robot ids (default r0,r1,r2)"
    )
    q.add_argument(
        "--map", metavar="MAP.yaml", help="'default' or a ROS map YAML: geodesic costs and paths"
    )
    q.add_argument("--objective", help=f"{PARAMETERS['objective'][1]} (default delivery)")
    q.add_argument("--policy", help=f"{PARAMETERS['policy'][1]} (default replan)")
    q.add_argument(
        "--replan-budget",
        type=positive_float,
        metavar="S",
        help="seconds per re-plan (default 0.2)",
    )
    q.add_argument("--robot-speed", type=positive_float, metavar="M/S", help="default 0.22")
    q.add_argument(
        "--skills", action="append", metavar="R=S1,S2", help="skills of robot R (repeatable)"
    )
    q.add_argument("--frame-id", help="TF frame of plans and poses (default map)")
    q.add_argument("--nav2", choices=NAV2_MODES, help="drive robots through Nav2 (default auto)")
    q.add_argument("--seed", type=int_at_least(0), help="solver seed (default 0)")
    q.add_argument(
        "--db",
        metavar="PATH",
        help="SQLite store: open tasks and plans survive a restart of the node (default: none)",
    )
    _add_ros_common(q)
    q.set_defaults(func=cmd_ros_run)

    q = kinds.add_parser(
        "fake-robot",
        help="a stand-in robot: follows /R/plan, publishes /R/pose and /R/status",
        description="A point robot that drives its /R/plan at a constant speed and reports "
        "reached_pickup / delivered (and failed / recovered when told to) on /R/status.",
    )
    q.add_argument("robot", help="robot id R (topics /R/...)")
    q.add_argument(
        "--start", type=_point_arg, default=(0.0, 0.0), metavar="X,Y", help="start (default 0,0)"
    )
    q.add_argument(
        "--speed",
        type=positive_float,
        default=ROBOT_SPEED_MPS,
        metavar="M/S",
        help="driving speed (default 0.22, TurtleBot3 Burger)",
    )
    q.add_argument(
        "--rate", type=positive_float, default=10.0, metavar="HZ", help="pose rate (default 10)"
    )
    q.add_argument(
        "--fail-at", type=non_negative_float, metavar="S", help="fail S seconds after start"
    )
    q.add_argument(
        "--recover-at", type=non_negative_float, metavar="S", help="recover S seconds after start"
    )
    _add_ros_common(q)
    q.set_defaults(func=cmd_ros_fake_robot)

    q = kinds.add_parser(
        "demo",
        help="dispatcher + 3 fake robots + a stream of tasks over ROS 2, until all are delivered",
        description="Starts the dispatcher node and three fake robots as separate processes on "
        "simulated time, sends the paper scenario's tasks one by one and prints delivery times.",
    )
    q.add_argument("--tasks", type=int_at_least(1), default=10, help="number of tasks (default 10)")
    q.add_argument("--seed", type=int_at_least(0), default=0, help="scenario seed (default 0)")
    q.add_argument(
        "--interval",
        type=non_negative_float,
        default=10.0,
        metavar="S",
        help="simulated seconds between task requests (default 10)",
    )
    q.add_argument(
        "--time-scale",
        type=positive_float,
        default=20.0,
        metavar="K",
        help="simulated seconds per wall-clock second (default 20)",
    )
    q.add_argument("--map", metavar="MAP.yaml", help="'default' or a ROS map YAML")
    q.add_argument("--objective", default="delivery", help="default delivery")
    q.add_argument("--policy", default="replan", help="default replan")
    q.add_argument("--replan-budget", type=positive_float, metavar="S")
    q.add_argument(
        "--fail", metavar="R@S[:S2]", help="robot R fails at S (recovers at S2) simulated s"
    )
    q.add_argument(
        "--timeout",
        type=positive_float,
        default=300.0,
        metavar="S",
        help="give up after S wall-clock seconds (default 300)",
    )
    q.add_argument(
        "--domain-id",
        type=int_at_least(0),
        metavar="N",
        help="ROS domain of every process (default: ROS_DOMAIN_ID)",
    )
    q.add_argument("--verbose", action="store_true", help="show the nodes' info logs")
    q.set_defaults(func=cmd_ros_demo)
