"""The ``mrta bench`` command: ``mrta bench paper`` runs the paper's experiment."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from mrta.argtypes import int_at_least, non_negative_float, positive_float
from mrta.bench.defaults import (
    DEFAULT_OUT_DIR,
    PAPER_RUNS,
    PAPER_SIZES,
    PREFERRED_SOLVERS,
    default_solvers,
)
from mrta.errors import InputError
from mrta.solvers import SOLVERS


def default_workers() -> int:
    """Worker processes used by default: ``min(2, CPU count)``."""
    return max(1, min(2, os.cpu_count() or 1))


def _int_list(text: str) -> list[int]:
    values = []
    for part in text.split(","):
        part = part.strip()
        try:
            value = int(part)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected comma-separated integers, got {text!r}"
            ) from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"sizes must be >= 1, got {value}")
        values.append(value)
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"sizes repeat in {text!r}")
    return values


def _solver_list(text: str) -> list[str]:
    names = [part.strip() for part in text.split(",")]
    for name in names:
        if name not in SOLVERS:
            raise argparse.ArgumentTypeError(
                f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}"
            )
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"solvers repeat in {text!r}")
    return names


def parse_solver_params(items: list[str]) -> dict[str, dict[str, str]]:
    """``["pso.iterations=50", ...]`` -> ``{"pso": {"iterations": "50"}}``.

    Raises
    ------
    InputError
        For an item not of the form ``SOLVER.NAME=VALUE``.
    """
    out: dict[str, dict[str, str]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        solver, dot, name = key.strip().rpartition(".")
        if not sep or not dot or not solver or not name:
            raise InputError(f"--param expects SOLVER.NAME=VALUE, got {item!r}")
        if name in out.get(solver, {}):
            raise InputError(f"--param {key.strip()!r} is given twice")
        out.setdefault(solver, {})[name] = value.strip()
    return out


def cmd_bench_paper(args: argparse.Namespace) -> int:
    """``mrta bench paper``: the paper's Table 1 and Fig. 3 on fresh instances.

    Exit code 1 (after writing everything) when a simulated run collided or a
    robot got stuck, as ``mrta simulate``.
    """
    from mrta.bench.paper import run_paper_bench

    result = run_paper_bench(
        sizes=args.sizes,
        runs=args.runs,
        solvers=args.solvers,
        seed=args.seed,
        workers=args.workers,
        out_dir=args.out,
        time_limit=args.time_limit,
        params=parse_solver_params(args.param),
        map_spec=args.map,
        robot_radius=args.robot_radius,
        safety_margin=args.safety_margin,
        simulate=args.simulate,
        dwell=0.0 if args.dwell is None else args.dwell,
        progress=True,
    )
    print(result.metric_line())
    print()
    print(result.table())
    print()
    sim = result.sim
    if sim is not None:
        print(sim.describe())
        print()
    for path in result.files:
        print(f"wrote {path}")
    if sim is not None and not sim.is_clean:
        print(
            f"mrta: warning: the simulation is not clean: {sim.collisions} collision(s), "
            f"{sim.stuck} robot(s) stuck in {len(sim.bad_runs)} run(s) (see above)",
            file=sys.stderr,
        )
        return 1
    return 0


def register(subparsers: Any) -> None:
    """Add ``mrta bench`` (with ``paper``) to the ``mrta`` parser's subparsers."""
    bench = subparsers.add_parser("bench", help="benchmark solvers against each other")
    sub = bench.add_subparsers(dest="bench_command", required=True, parser_class=type(bench))
    defaults = default_solvers()
    p = sub.add_parser(
        "paper",
        help="the paper's experiment: Table 1 (mean ± std) and Fig. 3 (box plots)",
        description=(
            "For each size and run, generate one paper-scenario instance (3 robots at "
            "(0,0), (5,0), (0,4); tasks uniform in 10 m x 15 m, or in its free space on "
            "--map) and plan it with every solver (on geodesic distances on a map). With "
            "simulation, every plan is driven in the fleet simulator for the completion time. "
            "Writes results.csv, summary.md and box plots per size. Exit code 1 if a "
            "simulated robot collided or got stuck."
        ),
    )
    p.add_argument(
        "--sizes",
        type=_int_list,
        default=list(PAPER_SIZES),
        metavar="N,N,...",
        help=f"numbers of tasks (default {','.join(map(str, PAPER_SIZES))})",
    )
    p.add_argument(
        "--runs",
        type=int_at_least(1),
        default=PAPER_RUNS,
        help=f"runs (instances) per size (default {PAPER_RUNS})",
    )
    p.add_argument(
        "--solvers",
        type=_solver_list,
        default=defaults,
        metavar="NAME,...",
        help=(
            f"registered solvers: {', '.join(SOLVERS)} (default: those of "
            f"{','.join(PREFERRED_SOLVERS)} registered, now {','.join(defaults)})"
        ),
    )
    p.add_argument("--seed", type=int_at_least(0), default=0, help="base seed, >= 0 (default 0)")
    p.add_argument(
        "--workers",
        type=int_at_least(1),
        default=default_workers(),
        metavar="N",
        help=f"parallel worker processes (default {default_workers()})",
    )
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="S",
        help="wall-clock limit per solve, in seconds",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="SOLVER.NAME=VALUE",
        help="set a solver parameter, e.g. pso.iterations=50 (repeatable)",
    )
    p.add_argument(
        "--map",
        metavar="M",
        default=None,
        help="ROS map_server map (YAML + image), or 'default' (embedded warehouse): tasks in "
        "its free space, geodesic distances, simulation around its walls",
    )
    p.add_argument(
        "--robot-radius",
        type=non_negative_float,
        default=None,
        metavar="R",
        help="robot radius in metres for inflating the map, and the simulated body "
        "(default 0.105, TurtleBot3 Burger)",
    )
    p.add_argument(
        "--safety-margin",
        type=non_negative_float,
        default=None,
        metavar="M",
        help="extra clearance from obstacles in metres (default 0)",
    )
    p.add_argument(
        "--simulate",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="drive every plan in the fleet simulator and report the completion time "
        "(default: on with --map, off without)",
    )
    p.add_argument(
        "--dwell",
        type=non_negative_float,
        default=None,
        metavar="S",
        help="seconds the simulated robots stand at every pickup and drop-off (default 0)",
    )
    p.add_argument(
        "--out",
        default=DEFAULT_OUT_DIR,
        metavar="DIR",
        help=f"output folder (default {DEFAULT_OUT_DIR}/)",
    )
    p.set_defaults(func=cmd_bench_paper)
