"""The ``mrta bench`` command: ``bench run`` sweeps any instances; ``bench paper`` is its preset
for the paper's experiment."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from mrta.argtypes import int_at_least, non_negative_float, positive_float
from mrta.bench.defaults import (
    DEFAULT_OUT_DIR,
    DEFAULT_SWEEP_DIR,
    PAPER_RUNS,
    PAPER_SIZES,
    PREFERRED_SOLVERS,
    default_solvers,
)
from mrta.errors import InputError
from mrta.io import check_writable_folder
from mrta.solvers import SOLVERS

#: Most solves one ``mrta bench paper`` may ask for (sizes x runs x solvers).
MAX_BENCH_SOLVES = 1_000_000

if TYPE_CHECKING:  # numpy and the rest only when a sweep runs
    from mrta.bench.config import BenchConfig
    from mrta.bench.report import BenchResult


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


def _name_list(what: str, known: Callable[[], list[str]]) -> Callable[[str], list[str]]:
    def parse(text: str) -> list[str]:
        names = [part.strip() for part in text.split(",")]
        for name in names:
            if name not in known():
                raise argparse.ArgumentTypeError(
                    f"unknown {what} {name!r}; choose from {', '.join(known())}"
                )
        if len(set(names)) != len(names):
            raise argparse.ArgumentTypeError(f"{what}s repeat in {text!r}")
        return names

    return parse


def _seeds(text: str) -> list[int]:
    from mrta.bench.config import parse_seeds

    try:
        return list(parse_seeds(text))
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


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


#: Options that change how a sweep is run, not what it produces: left out of its command.
_NOT_IN_COMMAND = {"resume", "overwrite"}


def explicit_command(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """The command line of ``args`` with every option spelt out, read off ``parser``'s options."""
    words = ["mrta", *parser.prog.split()[1:]]
    for action in parser._actions:  # argparse has no public list of a parser's options
        value = getattr(args, action.dest, None)
        if isinstance(action, argparse._HelpAction) or action.dest in _NOT_IN_COMMAND:
            continue
        if not action.option_strings:
            words += [str(v) for v in value] if isinstance(value, list) else [str(value)]
            continue
        flag = action.option_strings[0]
        if value is None or value is False or value == []:
            if isinstance(action, argparse.BooleanOptionalAction) and value is False:
                words.append("--no-" + flag[2:])
            continue
        if action.nargs == 0:
            words.append(flag)
        elif isinstance(action, argparse._AppendAction):
            for v in value:
                words += [flag, _word(v)]
        else:
            words += [flag, _word(value)]
    return shlex.join(words)


def _word(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ",".join(_word(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _config(args: argparse.Namespace, sources: tuple[Any, ...], seeds: list[int]) -> BenchConfig:
    from mrta.bench.config import BenchConfig

    if args.dask not in (None, "local") and args.workers is not None:
        raise InputError("--workers sizes local workers; a --dask cluster has its own workers")
    if args.simulate is None:
        args.simulate = args.map is not None
    if args.simulate and args.dwell is None:
        args.dwell = 0.0
    if args.workers is None and args.dask in (None, "local"):
        args.workers = default_workers()
    return BenchConfig(
        sources=sources,
        solvers=tuple(args.solvers),
        objectives=tuple(args.objectives),
        seeds=tuple(seeds),
        workers=args.workers or 1,
        dask=args.dask,
        time_limit=args.time_limit,
        params=parse_solver_params(args.param),
        map_spec=args.map,
        robot_radius=args.robot_radius,
        safety_margin=args.safety_margin,
        simulate=args.simulate,
        dwell=0.0 if args.dwell is None else args.dwell,
    )


def _run(args: argparse.Namespace, config: BenchConfig) -> int:
    """Run the sweep and print its tables; exit code 1 when a simulation was not clean."""
    from mrta.bench.runner import run_sweep

    check_writable_folder(args.out, "--out")  # before the solves, not after them
    try:
        result = run_sweep(
            config,
            args.out,
            resume=args.resume,
            overwrite=args.overwrite,
            command=explicit_command(args.parser, args),
            progress=True,
        )
    except KeyboardInterrupt:
        print(
            f"mrta: aborted; the finished solves are in {args.out}/results.csv "
            "(run the same command with --resume for the rest)",
            file=sys.stderr,
        )
        return 130
    return _report(result)


def _report(result: BenchResult) -> int:
    print(result.metric_line())
    print()
    print(result.tables())
    print()
    sim = result.sim
    if sim is not None:
        print(sim.describe())
        print()
    if result.num_resumed:
        print(f"resumed: {result.num_resumed} solves were already in results.csv")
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


def cmd_bench_run(args: argparse.Namespace) -> int:
    """``mrta bench run``: every solver x objective x seed on every instance."""
    from mrta.bench.config import parse_source

    sources = tuple(parse_source(text) for text in args.instances)
    return _run(args, _config(args, sources, args.seeds))


def cmd_bench_paper(args: argparse.Namespace) -> int:
    """``mrta bench paper``: the paper's Table 1 and Fig. 3 on fresh instances.

    Exit code 1 (after writing everything) when a simulated run collided or a
    robot got stuck, as ``mrta simulate``.
    """
    from mrta.bench.config import PaperSource

    num_solves = len(args.sizes) * args.runs * len(args.solvers)
    if num_solves > MAX_BENCH_SOLVES:
        raise InputError(
            f"--sizes x --runs x --solvers asks for {num_solves} solves, more than "
            f"{MAX_BENCH_SOLVES}; use fewer runs"
        )
    return _run(args, _config(args, (PaperSource(tuple(args.sizes), args.runs),), [args.seed]))


def _add_sweep_options(p: argparse.ArgumentParser, out_dir: str) -> None:
    """The options ``bench run`` and ``bench paper`` share."""
    defaults = default_solvers()
    p.add_argument(
        "--solvers",
        type=_name_list("solver", lambda: list(SOLVERS)),
        default=defaults,
        metavar="NAME,...",
        help=(
            f"registered solvers: {', '.join(SOLVERS)} (default: those of "
            f"{','.join(PREFERRED_SOLVERS)} registered, now {','.join(defaults)})"
        ),
    )
    p.add_argument(
        "--objectives",
        type=lambda text: [part.strip() for part in text.split(",")],
        default=["distance"],
        metavar="NAME,...",
        help="objectives every solver minimises: distance, makespan, delivery (default distance)",
    )
    p.add_argument(
        "--workers",
        type=int_at_least(1),
        default=None,
        metavar="N",
        help=f"local worker processes, or the size of --dask local (default {default_workers()})",
    )
    p.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run the solves on the Dask cluster whose scheduler is at ADDRESS "
        "(e.g. tcp://10.0.0.5:8786), or 'local' for a LocalCluster (needs mrta[dask])",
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
        "--out", default=out_dir, metavar="DIR", help=f"output folder (default {out_dir}/)"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the solves already in DIR/results.csv and run only the others",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="start a new DIR/results.csv even if it holds solves of an earlier sweep",
    )


def register(subparsers: Any) -> None:
    """Add ``mrta bench`` (with ``run`` and ``paper``) to the ``mrta`` parser's subparsers."""
    bench = subparsers.add_parser("bench", help="benchmark solvers against each other")
    sub = bench.add_subparsers(dest="bench_command", required=True, parser_class=type(bench))
    p = sub.add_parser(
        "run",
        help="a sweep: every solver x objective x seed on every instance, locally or on Dask",
        description=(
            "Solve every instance with every solver, objective and seed. Instances: JSON "
            "files, folders of them, or paper:SIZES[xRUNS] (the paper's scenario, e.g. "
            "paper:5,10,20x10). Every finished solve is appended to DIR/results.csv at once; "
            "--resume runs only the solves not there yet. Writes results.csv, summary.md and "
            "box plots. Exit code 1 if a simulated robot collided or got stuck."
        ),
    )
    p.add_argument(
        "instances",
        nargs="+",
        metavar="INSTANCES",
        help="instance JSON files, folders of them, or paper:SIZES[xRUNS]",
    )
    p.add_argument(
        "--seeds",
        type=_seeds,
        default=[0],
        metavar="0-4",
        help="seeds, e.g. 0-4 or 1,3,7: solver seeds for instance files, base seeds of the "
        "protocol for paper: instances (default 0)",
    )
    _add_sweep_options(p, DEFAULT_SWEEP_DIR)
    p.set_defaults(func=cmd_bench_run, parser=p)

    p = sub.add_parser(
        "paper",
        help="the paper's experiment: Table 1 (mean ± std) and Fig. 3 (box plots)",
        description=(
            "For each size and run, generate one paper-scenario instance (3 robots at "
            "(0,0), (5,0), (0,4); tasks uniform in 10 m x 15 m, or in its free space on "
            "--map) and plan it with every solver (on geodesic distances on a map). With "
            "simulation, every plan is driven in the fleet simulator for the completion time. "
            "The same as 'mrta bench run paper:SIZESxRUNS --seeds SEED'. "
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
    p.add_argument("--seed", type=int_at_least(0), default=0, help="base seed, >= 0 (default 0)")
    _add_sweep_options(p, DEFAULT_OUT_DIR)
    p.set_defaults(func=cmd_bench_paper, parser=p)

    from mrta.lilim_cli import register_bench as register_lilim

    register_lilim(sub)
