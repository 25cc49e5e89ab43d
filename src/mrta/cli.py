"""The ``mrta`` command line.

Every failure (bad file, bad field, bad parameter, an output that cannot be
written, memory, overflow, nesting) is printed as one line ``mrta: error: ...``
on stderr with exit code 2 and no traceback; Ctrl-C exits with 130. ``--debug``
(anywhere on the command line, or ``MRTA_DEBUG=1``) shows the traceback too.
Exit codes: 0 done, 1 ``simulate`` finished with a stuck robot or a
collision, or ``evaluate`` found the plan infeasible (a window, capacity or
shift end broken), 2 error, 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from types import FrameType
from typing import TYPE_CHECKING, Any

from mrta.argtypes import comm as comm_spec
from mrta.argtypes import non_negative_int, positive_float
from mrta.cli_options import add_map_options, add_objective_option, check_output, free_space
from mrta.errors import MrtaError, MrtaWarning
from mrta.io import (
    atomic_folder,
    check_output_folder,
    write_with,
)
from mrta.loaders import load_instance, load_plan_data
from mrta.solvers import DEFAULT_SOLVER, SOLVERS, get_solver

# The library is imported inside the commands, so that ``mrta --help`` stays fast.
if TYPE_CHECKING:
    from mrta.comm import CommSpec
    from mrta.costs import CostMatrices
    from mrta.maps import FreeSpace
    from mrta.plan import Evaluation, Plan
    from mrta.problem import Problem
    from mrta.result import Result
    from mrta.solvers.base import Budget

EXIT_USAGE = 2
#: ``mrta evaluate``: the plan breaks a window, a capacity or a shift's end.
EXIT_INFEASIBLE = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse's own errors: one line, exit 2
        self.exit(EXIT_USAGE, f"mrta: error: {message}\n")


def _parse_params(items: Sequence[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise MrtaError(f"--param expects NAME=VALUE, got {item!r}")
        if name.strip() in params:
            raise MrtaError(f"--param {name.strip()!r} is given twice")
        params[name.strip()] = value.strip()
    return params


def _format_route(tasks: Sequence[str], limit: int = 12) -> str:
    if not tasks:
        return "-"
    if len(tasks) <= limit:
        return " ".join(tasks)
    return " ".join(tasks[:limit]) + f" ... (+{len(tasks) - limit} more)"


def format_plan_table(problem: Problem, plan: Plan, evaluation: Evaluation) -> str:
    """The table ``mrta solve`` prints: robot, tasks in order, distance, driving and finish time."""
    from mrta.plan import stop_text

    stops = not problem.is_classic or plan.is_interleaved
    head = "stops (+ pickup, - drop-off)" if stops else "tasks (in order)"
    rows = [("robot", head, "distance (m)", "driving (s)", "finish (s)")]
    for robot in problem.robots:
        s = evaluation.robots[robot.id]
        seq = [stop_text(x) for x in plan.stops(robot.id)] if stops else plan.route(robot.id)
        rows.append(
            (
                robot.id,
                _format_route(seq),
                f"{s.distance:.2f}",
                f"{s.time:.1f}",
                f"{s.finish:.1f}" if s.num_tasks else "-",
            )
        )
    rows.append(
        (
            "total",
            f"{problem.num_tasks} tasks",
            f"{evaluation.total_distance:.2f}",
            f"{evaluation.total_time:.1f}",
            f"makespan {evaluation.makespan:.1f}",
        )
    )
    widths = [max(len(r[c]) for r in rows) for c in range(5)]
    lines = []
    for k, r in enumerate(rows):
        cells = [f"{r[0]:<{widths[0]}}", f"{r[1]:<{widths[1]}}"]
        cells += [f"{r[c]:>{widths[c]}}" for c in range(2, 5)]
        lines.append("  ".join(cells))
        if k == 0 or k == len(rows) - 2:
            lines.append("-" * len(lines[-1]))
    if problem.num_tasks:
        lines.append(
            f"mean delivery time {evaluation.mean_delivery_time:.1f} s "
            f"(sum {evaluation.total_delivery_time:.1f} s over {problem.num_tasks} tasks)"
        )
    return "\n".join(lines)


@contextmanager
def _stop_on_ctrl_c(budget: Budget) -> Iterator[None]:
    """First Ctrl-C asks the solver to stop cleanly; a second one aborts."""

    def handler(signum: int, frame: FrameType | None) -> None:
        if budget.stop_requested:
            raise KeyboardInterrupt
        budget.request_stop()
        print(
            "\nmrta: stopping, keeping the best plan so far (Ctrl-C again to abort)",
            file=sys.stderr,
        )

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not in the main thread: leave Ctrl-C alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def _progress_bar(
    solver: str, time_limit: float | None, unit: str = "m"
) -> Iterator[Callable[[int, float], None]]:
    """A progress bar on stderr that appears once a solve has run for a second."""
    from tqdm import tqdm

    bar = tqdm(
        desc=solver,
        delay=1.0,
        leave=False,
        file=sys.stderr,
        bar_format="{desc}: {n} iterations, {elapsed} elapsed{postfix}",
    )
    limit = "" if time_limit is None else f" (limit {time_limit:g} s)"

    def update(iteration: int, best: float) -> None:
        bar.n = iteration
        bar.set_postfix_str(f"best {best:.2f} {unit}{limit}", refresh=False)
        bar.update(0)

    try:
        yield update
    finally:
        bar.close()


def _map_costs(problem: Problem, space: FreeSpace | None) -> CostMatrices | None:
    """Geodesic matrices on ``space`` (``None``, i.e. Euclidean, without a map)."""
    if space is None:
        return None
    from mrta.geodesic import geodesic_costs
    from mrta.solvers.memory import check_setup_memory

    check_setup_memory(problem.num_robots, problem.num_tasks)

    return geodesic_costs(problem, space, progress=problem.num_tasks >= 200)


def _report(
    problem: Problem,
    result: Result,
    out: str | None,
    plot: str | None,
    space: FreeSpace | None = None,
) -> None:
    print(format_plan_table(problem, result.plan, result.evaluation))
    print(result.summary())
    if space is not None:
        print(f"distances are geodesic: shortest paths around obstacles ({space.describe()})")
    if out:
        result.write(problem, out)
        print(f"plan written to {out}")
    if plot:
        _plot(problem, result, plot, space)
        print(f"route picture written to {plot}")


def _plot(problem: Problem, result: Result, plot: str, space: FreeSpace | None) -> None:
    """Draw the routes of ``result`` into ``plot`` (written beside, then renamed)."""
    from mrta.plotting import plot_routes

    waypoints = None
    if space is not None:
        from mrta.paths import plan_waypoints

        waypoints = plan_waypoints(problem, result.plan, space)
    ev = result.evaluation
    title = (
        f"{problem.name}: {result.solver}, objective {result.objective.name}, "
        f"seed {result.seed}\n"
        f"total distance {result.cost:.2f} m, makespan {ev.makespan:.0f} s, "
        f"mean delivery {ev.mean_delivery_time:.0f} s"
    )
    if space is not None:
        title += " (geodesic)"
    finish = {rid: s.finish for rid, s in ev.robots.items()}
    write_with(
        plot,
        "--plot",
        lambda tmp: plot_routes(
            problem, result.plan, tmp, title=title, grid=space, waypoints=waypoints, finish=finish
        ),
    )


#: Most of a command's time limit that its start-up counts for, and that is
#: kept for writing its results (each).
STARTUP_SHARE = 0.1


def command_budget(
    time_limit: float | None,
    started: float | None,
    on_progress: Callable[[int, float], None] | None = None,
) -> Budget:
    """The budget of a command's ``--time-limit``, counted as the user sees it.

    With ``started`` (the process start), the limit counts the start-up so far
    (Python, imports, reading the input) and keeps as much again at its end
    for writing the results, each at most :data:`STARTUP_SHARE` of the limit,
    so that the whole command takes about ``time_limit`` seconds. Without
    it (mrta called in-process), the limit counts from now.
    """
    from mrta.solvers import Budget

    if time_limit is None or started is None:
        return Budget(time_limit, on_progress=on_progress)
    now = time.perf_counter()
    counted = min(max(0.0, now - started), STARTUP_SHARE * time_limit)
    return Budget(time_limit, on_progress=on_progress, start=now - counted, reserve=counted)


def cmd_solve(args: argparse.Namespace) -> int:
    """``mrta solve``: plan an instance file."""
    from mrta.result import solve
    from mrta.solvers import make_params
    from mrta.solvers.memory import check_solver_memory

    check_output(args.out, "--out")
    check_output(args.plot, "--plot")
    params = _parse_params(args.param)
    problem = load_instance(args.instance, matrices=True)
    unit = "m" if args.objective.is_distance else ""
    with _progress_bar(args.solver, args.time_limit, unit) as progress:
        # the clock starts before the set-up (map, matrices, compilation): the limit covers it
        budget = command_budget(args.time_limit, getattr(args, "started", None), progress)
        with _stop_on_ctrl_c(budget):
            prm = make_params(get_solver(args.solver).Params, params)
            check_solver_memory(args.solver, prm, problem.num_robots, problem.num_tasks)
            space = free_space(args)
            costs = _map_costs(problem, space)
            result = solve(
                problem,
                args.solver,
                seed=args.seed,
                params=params,
                budget=budget,
                costs=costs,
                objective=args.objective,
                comm=_comm(args, problem),
            )
    _report(problem, result, args.out, args.plot, space)
    return 0


def _comm(args: argparse.Namespace, problem: Problem) -> CommSpec | None:
    """``--comm`` with the instance's scheduled partitions, for a decentralised solver."""
    spec = getattr(args, "comm", None)
    if not getattr(SOLVERS[args.solver], "is_decentral", False):
        return spec  # None, or refused by solve() with the reason
    from mrta.comm import FULL, instance_partitions

    parts = instance_partitions(args.instance, [r.id for r in problem.robots])
    if not parts:
        return spec
    return (spec or FULL).with_partitions(parts)


def cmd_pareto(args: argparse.Namespace) -> int:
    """``mrta pareto``: the non-dominated plans for two objectives."""
    from mrta.pareto import pareto_front
    from mrta.problem import read_instance

    problem = read_instance(args.instance)
    if args.out:
        check_output_folder(args.out, "--out", force=args.force)
    space = free_space(args)
    costs = _map_costs(problem, space)
    params = _parse_params(args.param)
    budget = command_budget(args.time_limit, getattr(args, "started", None))
    with _stop_on_ctrl_c(budget):
        front = pareto_front(
            problem,
            args.objectives,
            solver=args.solver,
            costs=costs,
            seed=args.seed,
            points=args.points,
            params=params,
            budget=budget,
        )
    print(front.table())
    print(front.summary())
    if space is not None:
        print(f"distances are geodesic: shortest paths around obstacles ({space.describe()})")
    if args.out:
        with atomic_folder(args.out, "--out", force=args.force) as folder:
            front.write(problem, folder)
        print(f"{len(front.points)} plans, front.json and front.png written to {args.out}")
    return 0


def cmd_generate(args: argparse.Namespace) -> int:
    """``mrta generate``: write a random instance."""
    from mrta.generate import fleet_scenario, paper_scenario, random_scenario
    from mrta.problem import write_instance

    check_output(args.out, "--out")
    space = free_space(args)
    stream_only = (args.rate, args.duration, args.failures, args.downtime)
    if args.scenario == "stream":
        return _generate_stream(args, space)
    if any(v is not None for v in stream_only):
        raise MrtaError("--rate/--duration/--failures/--downtime apply to --scenario stream only")
    if args.scenario == "paper":
        if args.robots is not None or args.width is not None or args.height is not None:
            raise MrtaError(
                "--robots/--width/--height apply to --scenario random or fleet "
                "(--robots also to stream)"
            )
        problem = paper_scenario(10 if args.tasks is None else args.tasks, args.seed, space)
    elif args.scenario == "fleet":
        if space is not None:
            raise MrtaError("--map applies to --scenario paper only")
        problem = fleet_scenario(
            args.robots if args.robots is not None else 4,
            9 if args.tasks is None else args.tasks,
            args.seed,
            width=args.width if args.width is not None else 10.0,
            height=args.height if args.height is not None else 15.0,
        )
    else:
        if space is not None:
            raise MrtaError("--map applies to --scenario paper only")
        problem = random_scenario(
            args.robots if args.robots is not None else 3,
            10 if args.tasks is None else args.tasks,
            args.width if args.width is not None else 10.0,
            args.height if args.height is not None else 15.0,
            args.seed,
        )
    out = args.out or f"{problem.name}.json"
    check_output(out, "--out")
    write_instance(problem, out)
    print(f"{problem.name}: {problem.num_robots} robots, {problem.num_tasks} tasks -> {out}")
    return 0


def _generate_stream(args: argparse.Namespace, space: FreeSpace | None) -> int:
    """``mrta generate --scenario stream``: a dynamic instance with Poisson arrivals."""
    from mrta.dispatch.scenario import stream_scenario, write_dynamic

    if args.rate is None or args.duration is None:
        raise MrtaError("--scenario stream needs --rate (tasks per second) and --duration (s)")
    if args.width is not None or args.height is not None or args.tasks is not None:
        raise MrtaError("--tasks/--width/--height do not apply to --scenario stream")
    inst = stream_scenario(
        args.rate,
        args.duration,
        args.seed,
        num_robots=args.robots if args.robots is not None else 3,
        grid=space,
        failures=args.failures or 0,
        downtime=args.downtime if args.downtime is not None else 200.0,
    )
    out = args.out or f"{inst.name}.json"
    write_dynamic(inst, out)
    print(
        f"{inst.name}: {inst.problem.num_robots} robots, {inst.problem.num_tasks} tasks "
        f"released over {args.duration:g} s, {len(inst.events)} fleet events -> {out}"
    )
    return 0


#: The kernel sets of ``mrta warm-up`` (``mrta.solvers.warm.KINDS``, kept here so that
#: building the parser imports no numba).
WARM_UP_KINDS = ("engine", "distance", "timed")


def cmd_warm_up(args: argparse.Namespace) -> int:
    """``mrta warm-up``: fill numba's cache with the solvers' kernels."""
    from mrta.solvers import warm

    def done(kind: str, seconds: float) -> None:
        print(f"{kind:<9} ready in {seconds:6.1f} s", flush=True)

    print(f"compiling or checking {', '.join(args.kinds)} (a cold cache takes a minute or so)")
    t = warm.warm_up_all(args.kinds, on_kind=done)
    print(f"all ready in {sum(t.values()):.1f} s")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``mrta demo``: the paper's scenario with 10 tasks, solved and drawn."""
    from mrta.generate import paper_scenario
    from mrta.result import solve

    check_output(args.plot, "--plot")
    space = free_space(args)
    problem = paper_scenario(args.tasks, args.seed, space)
    where = "in 10 m x 15 m" if space is None else f"in the free space of map {args.map!r}"
    print(
        f"demo: {problem.name} ({problem.num_robots} robots at (0,0), (5,0), (0,4); "
        f"{problem.num_tasks} tasks {where})"
    )
    result = solve(
        problem,
        args.solver,
        seed=args.seed,
        costs=_map_costs(problem, space),
        objective=args.objective,
    )
    _report(problem, result, None, args.plot, space)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """``mrta evaluate``: validate and score a plan file."""
    from mrta.objectives import parse_objective
    from mrta.plan import evaluate

    problem = load_instance(args.instance, matrices=True)
    plan, data = load_plan_data(problem, args.plan)
    space = free_space(args)
    obj = args.objective
    if obj is None:  # score by the objective the plan file names, if it names a valid one
        stored = data.get("objective")
        name = stored.get("weights") if isinstance(stored, dict) else None
        try:
            obj = parse_objective(name) if isinstance(name, dict) else None
        except MrtaError:
            obj = None
        if obj is None and isinstance(stored, dict) and isinstance(stored.get("name"), str):
            try:  # a lexicographic objective is named, not weighted
                obj = parse_objective(stored["name"])
            except MrtaError:
                obj = None
    evaluation = evaluate(problem, plan, _map_costs(problem, space), obj)
    _warn_on_mismatch(problem, data, evaluation)
    print(format_plan_table(problem, plan, evaluation))
    value = _objective_text(evaluation)
    if not evaluation.is_feasible:
        for v in evaluation.violations:
            print(f"  {v.message}")
        print(
            f"plan is INFEASIBLE: {len(evaluation.violations)} violation(s) of windows, "
            f"capacities or shift ends; total distance {evaluation.total_distance:.2f} m "
            f"({evaluation.metric}), {value}"
        )
        return EXIT_INFEASIBLE
    print(
        f"plan is valid: total distance {evaluation.total_distance:.2f} m "
        f"({evaluation.metric}), makespan {evaluation.makespan:.1f} s, {value}"
    )
    if space is not None:
        straight = evaluate(problem, plan).total_distance
        extra = evaluation.total_distance - straight
        pct = f" (+{100 * extra / straight:.1f}%)" if straight > 0 else ""
        print(
            f"straight-line (Euclidean) distance {straight:.2f} m; driving around the "
            f"obstacles adds {extra:.2f} m{pct}"
        )
    return 0


def _objective_text(evaluation: Evaluation) -> str:
    """``distance 12.34`` or ``robots,distance (3, 1234.56)``."""
    obj = evaluation.objective
    if obj.is_lexicographic:
        levels = ", ".join(f"{x:.2f}".rstrip("0").rstrip(".") for x in evaluation.objective_levels)
        return f"{obj.name} ({levels})"
    return f"{obj.name} {evaluation.objective_value:.2f}"


def _warn_on_mismatch(problem: Problem, data: dict[str, Any], evaluation: Evaluation) -> None:
    """Warn when a plan file was scored on another metric, or scored differently.

    (A plan of another instance is an error, in :func:`mrta.loaders.load_plan_data`.)
    """
    metric = data.get("metric")
    if isinstance(metric, str) and metric != evaluation.metric:
        warnings.warn(
            f"the plan was scored {metric}; it is evaluated {evaluation.metric} here "
            "(use --map to score it on the map)",
            MrtaWarning,
            stacklevel=2,
        )
    if metric not in (None, evaluation.metric):
        return
    obj = data.get("objective")
    checks: list[tuple[str, Any, float]] = [
        ("total distance", data.get("total_distance"), evaluation.total_distance),
        ("makespan", data.get("makespan"), evaluation.makespan),
        ("total delivery time", data.get("total_delivery_time"), evaluation.total_delivery_time),
    ]
    if isinstance(obj, dict) and obj.get("name") == evaluation.objective.name:
        checks.append((f"{evaluation.objective.name} value", obj.get("value"),
                       evaluation.objective_value))  # fmt: skip
    schedule = data.get("schedule")
    if isinstance(schedule, dict):
        for tid, times in evaluation.schedule.items():
            entry = schedule.get(tid)
            if not isinstance(entry, dict):
                continue
            if entry.get("robot") != times.robot:
                warnings.warn(
                    f"the plan file's schedule gives task {tid!r} to {entry.get('robot')!r}, "
                    f"its route to {times.robot!r}",
                    MrtaWarning,
                    stacklevel=2,
                )
                break
            checks.append((f"pickup time of {tid!r}", entry.get("pickup_s"), times.pickup_s))
            checks.append((f"drop-off time of {tid!r}", entry.get("dropoff_s"), times.dropoff_s))
    for what, stored, recomputed in checks:
        if _differs(stored, recomputed):
            warnings.warn(
                f"the plan file says {what} {stored}, recomputed {recomputed:.6g}",
                MrtaWarning,
                stacklevel=2,
            )
            return


def _differs(stored: Any, recomputed: float) -> bool:
    """Whether a number from a plan file differs from the recomputed one (huge ints too)."""
    if isinstance(stored, bool) or not isinstance(stored, (int, float)):
        return False
    try:
        value = float(stored)
    except OverflowError:
        return True
    return not math.isclose(value, recomputed, rel_tol=1e-6, abs_tol=1e-6)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mrta`` (solvers come from the registry)."""
    parser = _Parser(prog="mrta", description="Plan fleets of pickup-and-delivery robots.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("solve", help="plan an instance file")
    p.add_argument("instance", help="instance JSON file, or a Li & Lim benchmark file (.txt)")
    p.add_argument(
        "--solver",
        default=DEFAULT_SOLVER,
        choices=list(SOLVERS),
        help=f"solver (default {DEFAULT_SOLVER})",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="S",
        help="wall-clock limit of the whole command (start-up and writing included), in seconds",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a solver parameter (repeatable)",
    )
    add_objective_option(p)
    p.add_argument(
        "--comm",
        type=comm_spec,
        default=None,
        metavar="SPEC",
        help="network of a decentralised solver (cbba, auction, cbba-aco): "
        "range=M,loss=P,delay=ROUNDS,seed=K,round=S (default: everyone hears everyone); "
        "the instance's 'partitions' apply too",
    )
    p.add_argument("--out", metavar="PLAN.json", help="write the plan as JSON")
    p.add_argument("--plot", metavar="ROUTES.png", help="write a route picture")
    add_map_options(p, "plan on geodesic distances around the obstacles of this map")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("pareto", help="the non-dominated plans for two objectives")
    p.add_argument("instance", help="instance JSON file")
    p.add_argument(
        "--objectives",
        default="distance,makespan",
        metavar="F,G",
        help="two of distance, makespan, delivery (default distance,makespan)",
    )
    p.add_argument(
        "--solver",
        default="milp",
        choices=list(SOLVERS),
        help="milp: exact epsilon-constraint sweep (default); others: weighted-sum sweep",
    )
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="seconds for the whole command and front (default 60)",
    )
    p.add_argument(
        "--points",
        type=non_negative_int,
        default=8,
        help="weightings between the two anchors in a weighted-sum sweep (default 8)",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a solver parameter (repeatable)",
    )
    p.add_argument("--out", metavar="DIR", help="write point-KK.json, front.json and front.png")
    p.add_argument(
        "--force", action="store_true", help="replace an --out folder that holds other files"
    )
    add_map_options(p, "plan on geodesic distances around the obstacles of this map")
    p.set_defaults(func=cmd_pareto)

    p = sub.add_parser("generate", help="write a random instance")
    p.add_argument(
        "--scenario",
        choices=["paper", "random", "fleet", "stream"],
        default="paper",
        help="paper: 3 robots at (0,0),(5,0),(0,4) in 10x15 m; random: uniform; "
        "fleet: robots of different speeds and skills, tasks with service times; "
        "stream: tasks arriving at --rate per second for --duration seconds",
    )
    p.add_argument("--tasks", type=non_negative_int, default=None, help="(default 10)")
    p.add_argument(
        "--robots",
        type=non_negative_int,
        default=None,
        help="random and stream (default 3) and fleet (default 4) scenarios",
    )
    p.add_argument("--rate", type=positive_float, default=None, help="stream: tasks per second")
    p.add_argument("--duration", type=positive_float, default=None, help="stream: seconds")
    p.add_argument(
        "--failures",
        type=non_negative_int,
        default=None,
        help="stream: robots that fail once (default 0)",
    )
    p.add_argument(
        "--downtime",
        type=positive_float,
        default=None,
        help="stream: seconds a failed robot is down (default 200)",
    )
    p.add_argument("--width", type=positive_float, default=None, help="metres (default 10)")
    p.add_argument("--height", type=positive_float, default=None, help="metres (default 15)")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--out", metavar="F.json", help="output file (default NAME.json)")
    add_map_options(p, "draw pickups and drop-offs only in the free space of this map")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("demo", help="solve the paper's scenario and draw it")
    p.add_argument("--tasks", type=non_negative_int, default=10)
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--solver", default=DEFAULT_SOLVER, choices=list(SOLVERS))
    p.add_argument("--plot", default="demo_routes.png", metavar="PNG")
    add_objective_option(p)
    add_map_options(p, "tasks in the map's free space, planned and drawn around obstacles")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("evaluate", help="validate and score a plan")
    p.add_argument("instance")
    p.add_argument("plan")
    add_objective_option(
        p, default=None, extra=" (default: the one the plan file names, else distance)"
    )
    add_map_options(p, "score on geodesic distances (the Euclidean score is printed beside)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser(
        "warm-up",
        help="compile the solvers' kernels into numba's disk cache (once per install)",
        description="Compile the solvers' numba kernels into the on-disk cache, so that the "
        "first `mrta solve` on this machine does not spend its time limit compiling. "
        "Kernels already cached are only checked.",
    )
    p.add_argument(
        "--kinds",
        nargs="+",
        choices=WARM_UP_KINDS,
        default=list(WARM_UP_KINDS),
        help="kernel sets: engine (full model, robots), distance (capacity-1 colony), "
        "timed (time objectives); default all",
    )
    p.set_defaults(func=cmd_warm_up)

    # Further commands live beside their features; each adds its own subparser.
    from mrta.bench.cli import register as register_bench
    from mrta.dispatch.cli import register as register_dispatch
    from mrta.ros.cli import register as register_export
    from mrta.serve.cli import register as register_serve
    from mrta.sim.cli import register as register_simulate
    from mrta.vda5050.cli import register as register_vda5050

    register_bench(sub)
    register_simulate(sub)
    register_export(sub)
    register_dispatch(sub)
    register_serve(sub)
    register_vda5050(sub)
    from mrta.lilim_cli import register_import

    register_import(sub)
    return parser


EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None, *, started: float | None = None) -> int:
    """Run ``mrta`` with ``argv``; return the exit code (see the module docstring).

    ``started`` is the ``time.perf_counter()`` value at which the ``mrta``
    process started (:func:`mrta.console.process_start`): given, a
    ``--time-limit`` covers the start-up and the writing of the results too.
    """
    args_in = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_in or os.environ.get("MRTA_DEBUG", "") not in ("", "0")
    args_in = [a for a in args_in if a != "--debug"]
    try:
        parser = build_parser()
        args = parser.parse_args(args_in)
        args.started = started
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = _show_warning
            return int(args.func(args))
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print("mrta: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if debug:
            traceback.print_exc()
        print(f"mrta: error: {describe_error(exc)}", file=sys.stderr)
        return EXIT_USAGE


def describe_error(exc: BaseException) -> str:
    """One line saying what went wrong, for any exception that reaches the CLI."""
    if isinstance(exc, (MrtaError, ValueError)):
        text = str(exc)
    elif isinstance(exc, MemoryError):
        text = (
            "out of memory; the problem or a parameter is too large for this machine "
            "(fewer tasks, a smaller map or smaller solver parameters)"
        )
    elif isinstance(exc, RecursionError):
        text = "an input is nested too deeply to be processed"
    elif isinstance(exc, OverflowError):
        text = f"a number is too large to compute with ({exc})"
    elif isinstance(exc, OSError):
        name = f" {exc.filename!r}" if exc.filename else ""
        text = f"{exc.strerror or exc}{name}"
    else:
        text = (
            f"internal error: {type(exc).__name__}: {exc} (run again with --debug for the "
            "traceback, and please report it)"
        )
    return " ".join(text.split()) or type(exc).__name__


def _show_warning(
    message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any
) -> None:
    print(f"mrta: warning: {message}", file=sys.stderr)


def _entry() -> None:
    """The ``mrta`` console script (see :mod:`mrta.console`, which imports this lazily)."""
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    _entry()
