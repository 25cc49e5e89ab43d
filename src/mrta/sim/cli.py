"""``mrta simulate``: drive a plan file in the simulator and print what it took."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from mrta.argtypes import int_at_least, non_negative_float, positive_float
from mrta.errors import InputError
from mrta.io import check_output_file, check_picture_file, write_with
from mrta.loaders import load_grid, load_instance, load_plan_for

__all__ = ["cmd_simulate", "load_grid", "load_plan_for", "register"]


def _check_outputs(args: argparse.Namespace) -> None:
    """Fail before the run if an output cannot be written or has the wrong kind of name."""
    check_output_file(args.out, "--out")
    if args.out is not None and Path(args.out).suffix.lower() != ".json":
        raise InputError(f"--out {args.out!r}: the file name must end with .json")
    check_picture_file(args.png, "--png")
    check_output_file(args.gif, "--gif")
    if args.gif is not None and Path(args.gif).suffix.lower() != ".gif":
        raise InputError(f"--gif {args.gif!r}: the file name must end with .gif")


def cmd_simulate(args: argparse.Namespace) -> int:
    """``mrta simulate``: drive a plan and print measured against planned figures."""
    from mrta.sim import SimConfig, format_sim_table, simulate
    from mrta.sim.render import animate, plot_final

    _check_outputs(args)
    problem = load_instance(args.instance)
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
    with _progress_bar() as progress:
        result = simulate(
            problem, plan, grid=grid, config=config, map_name=args.map, progress=progress
        )
    print(format_sim_table(result))
    if grid is not None:
        print(f"map {args.map!r}: robots drive around its walls; planned = length of that route")
    print(result.summary())
    if args.out:
        result.write(args.out)
        print(f"simulation written to {args.out}")
    if args.png:
        write_with(args.png, "--png", lambda tmp: plot_final(problem, result, tmp))
        print(f"final picture written to {args.png}")
    if args.gif:
        frames = write_with(
            args.gif, "--gif", lambda tmp: animate(problem, result, tmp, max_frames=args.gif_frames)
        )
        print(f"animation ({frames} frames) written to {args.gif}")
    return 0 if result.all_done and result.collisions == 0 else 1


@contextmanager
def _progress_bar() -> Iterator[Callable[[float, float], None]]:
    """A bar on stderr, shown once a run has taken a second: simulated time of its bound."""
    from tqdm import tqdm

    bar = tqdm(
        desc="simulate",
        delay=1.0,
        mininterval=2.0,
        leave=False,
        file=sys.stderr,
        bar_format="{desc}: {n:.0f}/{total:.0f} simulated s (at most) {elapsed}",
    )

    def update(t: float, bound: float) -> None:
        bar.total = bound
        bar.n = t
        bar.update(0)

    try:
        yield update
    finally:
        bar.close()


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
        type=int_at_least(2),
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
        "--max-sim-time",
        "--max-time",
        dest="max_time",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop the run after this many simulated seconds (default: 4 x the slowest "
        "robot's planned time + 120 s); runs needing more than MRTA_MAX_SIM_STEPS "
        "(3 000 000) steps are refused before they start",
    )
    p.set_defaults(func=cmd_simulate)
