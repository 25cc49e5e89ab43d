"""``mrta simulate``: drive a plan file in the simulator and print what it took."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mrta.argtypes import non_negative_float, positive_float
from mrta.errors import InputError

if TYPE_CHECKING:
    from mrta.plan import Plan
    from mrta.problem import Problem


def load_plan_for(problem: Problem, path: str | Path) -> Plan:
    """Read plan JSON and check that it belongs to ``problem``.

    Raises
    ------
    InputError
        If the file names another instance, or the plan does not fit the
        problem (unknown robot or task, a task missed or done twice).
    """
    from mrta.plan import check_plan, plan_from_dict
    from mrta.problem import read_json

    data: Any = read_json(path, "plan")
    plan = plan_from_dict(data)
    made_for = data.get("instance") if isinstance(data, dict) else None
    if isinstance(made_for, str) and made_for != problem.name:
        raise InputError(
            f"plan {str(path)!r} was made for instance {made_for!r}, not {problem.name!r}"
        )
    check_plan(problem, plan)
    return plan


def load_grid(spec: str | None) -> Any:
    """The map named by ``--map`` (a ROS map YAML, or ``default``), or ``None``."""
    if spec is None:
        return None
    from mrta.maps import load_map

    return load_map(spec)


def cmd_simulate(args: argparse.Namespace) -> int:
    """``mrta simulate``: drive a plan and print measured against planned figures."""
    from mrta.problem import read_instance
    from mrta.sim import SimConfig, format_sim_table, simulate
    from mrta.sim.render import animate, plot_final

    problem = read_instance(args.instance)
    plan = load_plan_for(problem, args.plan)
    settings: dict[str, Any] = {"dt": args.dt, "max_time": args.max_time}
    if args.dwell is not None:
        settings["dwell_pickup"] = settings["dwell_dropoff"] = args.dwell
    if args.dwell_pickup is not None:
        settings["dwell_pickup"] = args.dwell_pickup
    if args.dwell_dropoff is not None:
        settings["dwell_dropoff"] = args.dwell_dropoff
    config = SimConfig(**settings)
    grid = load_grid(args.map)
    result = simulate(problem, plan, grid=grid, config=config, map_name=args.map)
    print(format_sim_table(result))
    if grid is not None:
        print(f"map {args.map!r}: robots drive around its walls; planned = length of that route")
    print(result.summary())
    if args.out:
        result.write(args.out)
        print(f"simulation written to {args.out}")
    if args.png:
        plot_final(problem, result, args.png)
        print(f"final picture written to {args.png}")
    if args.gif:
        frames = animate(problem, result, args.gif, max_frames=args.gif_frames)
        print(f"animation ({frames} frames) written to {args.gif}")
    return 0 if result.all_done and result.collisions == 0 else 1


def register(sub: Any) -> None:
    """Add ``mrta simulate`` to the ``mrta`` subcommands."""
    p = sub.add_parser(
        "simulate",
        help="drive a plan in the fleet simulator (ir-sim)",
        description=(
            "Drive every robot through its planned waypoints in ir-sim (TurtleBot3 Burger "
            "limits, Nav2-like follower, robots wait for each other) and print the measured "
            "distance, completion time and waiting time beside the planned values. "
            "Exit code 1 if a robot got stuck or anything collided."
        ),
    )
    p.add_argument("instance", help="instance JSON file")
    p.add_argument("plan", help="plan JSON file (from mrta solve --out)")
    p.add_argument(
        "--map",
        metavar="M",
        help="ROS map_server map (YAML + image), or 'default' (embedded warehouse): "
        "walls to drive around",
    )
    p.add_argument("--out", metavar="SIM.json", help="write the measured figures as JSON")
    p.add_argument("--png", metavar="FINAL.png", help="write a picture of the finished run")
    p.add_argument("--gif", metavar="RUN.gif", help="write an animation of the run")
    p.add_argument(
        "--gif-frames",
        type=int,
        default=120,
        metavar="N",
        help="frames of the animation (default 120)",
    )
    p.add_argument(
        "--dwell",
        type=non_negative_float,
        default=None,
        metavar="S",
        help="seconds to stand at every pickup and drop-off (default 0)",
    )
    p.add_argument("--dwell-pickup", type=non_negative_float, default=None, metavar="S")
    p.add_argument("--dwell-dropoff", type=non_negative_float, default=None, metavar="S")
    p.add_argument(
        "--dt", type=positive_float, default=0.1, metavar="S", help="time step (default 0.1 s)"
    )
    p.add_argument(
        "--max-time",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop the run after this many simulated seconds (default: from the plan)",
    )
    p.set_defaults(func=cmd_simulate)
