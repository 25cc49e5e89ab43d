"""Options and checks that several ``mrta`` subcommands share.

The top-level command (:mod:`mrta.cli`) and the subcommands that live beside
their features (``mrta dispatch`` in :mod:`mrta.dispatch.cli`, ...) all take
a map with the same three options and check their output files the same way
before any work. Both import them from here, so a subcommand never imports
the command that registers it.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import TYPE_CHECKING

from mrta.argtypes import non_negative_float, objective
from mrta.io import check_output_file, check_picture_file
from mrta.loaders import load_free_space

if TYPE_CHECKING:
    from mrta.maps import FreeSpace
    from mrta.problem import Robot


def check_output(path: str | None, what: str) -> None:
    """Fail before any work if the output file ``path`` (of option ``what``) cannot be written.

    ``--plot`` must also name a picture format matplotlib writes.

    Raises
    ------
    mrta.errors.OutputError
        If the file cannot be written.
    mrta.errors.InputError
        If ``--plot`` names no picture format.
    """
    if what == "--plot":
        check_picture_file(path, what)
    else:
        check_output_file(path, what)


def add_map_options(p: argparse.ArgumentParser, what: str) -> None:
    """Add ``--map``, ``--robot-radius``, ``--safety-margin``; ``what``: what the map is for."""
    p.add_argument(
        "--map",
        metavar="MAP.yaml",
        help=f"ROS map_server map (YAML + image), or 'default' (embedded warehouse): {what}",
    )
    p.add_argument(
        "--robot-radius",
        type=non_negative_float,
        default=None,
        metavar="M",
        help="inflate obstacles by this robot radius in metres (default 0.105, TurtleBot3)",
    )
    p.add_argument(
        "--safety-margin",
        type=non_negative_float,
        default=None,
        metavar="M",
        help="extra clearance around obstacles in metres (default 0)",
    )


def free_space(args: argparse.Namespace, robots: Sequence[Robot] = ()) -> FreeSpace | None:
    """The inflated map named by the options of :func:`add_map_options` (``None`` without one).

    Parameters
    ----------
    args
        The parsed options.
    robots
        Robots whose start must be a free point of the map.

    Raises
    ------
    mrta.errors.InputError
        If the map cannot be read, a radius or margin is given without a map,
        or a robot starts where it cannot stand.
    """
    space = load_free_space(args.map, args.robot_radius, args.safety_margin)
    if space is not None:
        for robot in robots:
            space.check_point(robot.start, f"robot {robot.id!r}: start")
    return space


def add_objective_option(
    p: argparse.ArgumentParser, default: str | None = "distance", extra: str = ""
) -> None:
    """Add ``--objective`` (a name or weights); ``extra`` replaces the "(default ...)" note."""
    p.add_argument(
        "--objective",
        type=objective,
        default=default,  # argparse converts a string default when it is used
        metavar="NAME|WEIGHTS",
        help="what to minimise: distance (total metres), makespan (last drop-off done), "
        "delivery (sum of drop-off times), robots (robots used), weights such as "
        "distance=1,makespan=0.5, or names in order such as robots,distance (fewest robots, "
        "then least distance)" + (extra or f" (default {default})"),
    )
