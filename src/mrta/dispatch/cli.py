"""``mrta dispatch``: play a dynamic instance through the online dispatcher."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

from mrta.argtypes import comm as comm_spec
from mrta.argtypes import int_at_least, non_negative_int, positive_float
from mrta.errors import MrtaError


@contextmanager
def _ctrl_c_flag() -> Iterator[Callable[[], bool]]:
    """First Ctrl-C asks the run to stop and write what happened; a second one aborts."""
    flag = {"stop": False}

    def handler(signum: int, frame: FrameType | None) -> None:
        if flag["stop"]:
            raise KeyboardInterrupt
        flag["stop"] = True
        print("\nmrta: stopping, writing the run so far (Ctrl-C again to abort)", file=sys.stderr)

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not in the main thread
        yield lambda: False
        return
    try:
        yield lambda: flag["stop"]
    finally:
        signal.signal(signal.SIGINT, previous)


def _fmt(v: Any, unit: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}{unit}" if abs(v) < 10 else f"{v:.1f}{unit}"
    return f"{v}{unit}"


def format_metrics(metrics: dict[str, Any]) -> str:
    """The table ``mrta dispatch`` prints."""
    lat = metrics["replan_latency_s"]
    rows = [
        (
            "tasks",
            f"{metrics['num_delivered']} delivered of {metrics['num_released']} released"
            f" ({metrics['num_rejected']} rejected, {metrics['num_undelivered']} undelivered,"
            f" {metrics['lost_tasks']} lost)",
        ),
        (
            "delivery time",
            f"mean {_fmt(metrics['mean_delivery_s'], ' s')}, "
            f"p95 {_fmt(metrics['p95_delivery_s'], ' s')}",
        ),
        ("wait for pickup", f"mean {_fmt(metrics['mean_wait_s'], ' s')}"),
        ("makespan", _fmt(metrics["makespan_s"], " s")),
        ("total distance", _fmt(metrics["total_distance_m"], " m")),
        (
            "re-plans",
            f"{metrics['num_replans']}, latency p50 {_fmt(lat['p50'], ' s')}, "
            f"p95 {_fmt(lat['p95'], ' s')}, max {_fmt(lat['max'], ' s')}",
        ),
        ("reassignments", str(metrics["num_reassignments"])),
    ]
    dc = metrics.get("decentral")
    if dc is not None:
        rows.append(
            (
                "protocol",
                f"{dc['planning_events']} planning events, {dc['rounds_per_event']:.1f} rounds and "
                f"{dc['messages_per_event']:.1f} messages per event, "
                f"{dc['events_not_converged']} not converged",
            )
        )
        rows.append(("duplicate trips", f"{dc['duplicate_trips']} ({dc['wasted_m']:.1f} m wasted)"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def cmd_dispatch(args: argparse.Namespace) -> int:
    """``mrta dispatch``: releases and failures in simulated time, plans executed."""
    from tqdm import tqdm

    from mrta.cli_options import check_output, free_space
    from mrta.dispatch.dispatcher import Dispatcher
    from mrta.dispatch.kinematic import KinematicFleet
    from mrta.dispatch.run import run_dispatch
    from mrta.dispatch.scenario import read_dynamic

    instance = read_dynamic(args.instance)
    for path, what in ((args.out, "--out"), (args.csv, "--csv"), (args.gif, "--gif")):
        check_output(path, what)
    if args.gif is not None and not args.gif.lower().endswith(".gif"):
        raise MrtaError(f"--gif {args.gif!r}: the file name must end in .gif")
    space = free_space(args, instance.problem.robots)
    if args.simulate and space is None:
        raise MrtaError("--simulate needs --map (the simulator drives around its obstacles)")
    dispatcher = Dispatcher(
        instance.problem.robots,
        objective=args.objective,
        policy=args.policy,
        replan_budget=args.replan_budget,
        replan_iterations=args.replan_iterations,
        costs=space,
        seed=args.seed,
        batch_window=args.batch_window,
        comm=args.comm,
    )
    executor: Any
    if args.simulate:
        from mrta.dispatch.simulated import SimulatedFleet

        assert space is not None  # checked above
        executor = SimulatedFleet(dispatcher, space)
        name = "ir-sim"
    else:
        paths = None
        if space is not None:
            from mrta.geodesic import shortest_path

            def paths(a: tuple[float, float], b: tuple[float, float]) -> Any:
                return shortest_path(space, a, b)

        executor = KinematicFleet(dispatcher, paths=paths)
        name = "kinematic"
    total = instance.problem.num_tasks
    bar = tqdm(total=total, desc="dispatch", unit="task", delay=1.0, leave=False, file=sys.stderr)

    def progress(t: float, settled: int, num: int) -> None:
        bar.n = settled
        bar.set_postfix_str(f"t = {t:.0f} s", refresh=False)
        bar.update(0)

    snap = None
    if args.gif is not None:
        last = max(instance.releases.values(), default=0.0)
        snap = max(1.0, (last + 600.0) / 150.0)
    with _ctrl_c_flag() as stop:
        try:
            run = run_dispatch(
                instance,
                dispatcher,
                executor,
                executor_name=name,
                on_progress=progress,
                should_stop=stop,
                snapshot_every=snap,
            )
        finally:
            bar.close()
            if args.simulate:
                executor.close()
    metrics = run.metrics()
    print(
        f"{instance.name}: {instance.problem.num_robots} robots, {total} tasks, "
        f"{len(instance.events)} fleet events; policy {args.policy}, objective "
        f"{args.objective}, {name} execution{' (interrupted)' if run.interrupted else ''}"
    )
    print(format_metrics(metrics))
    print(f"simulated {run.end_time_s:.1f} s in {run.wall_s:.1f} s wall time")
    if run.executor_report:
        rep = run.executor_report
        print(f"simulator: {rep['collisions']} collisions, {len(rep['stuck'])} robots stuck")
    if args.out:
        run.write(args.out)
        print(f"run written to {args.out}")
    if args.csv:
        run.write_csv(args.csv)
        print(f"tasks written to {args.csv}")
    if args.gif:
        from mrta.dispatch.render import animate_run

        frames = animate_run(instance.problem, run, args.gif, grid=space)
        print(f"animation ({frames} frames) written to {args.gif}")
    return 130 if run.interrupted else 0


def register(sub: Any) -> None:
    """Add the ``dispatch`` subcommand."""
    from mrta.cli_options import add_map_options
    from mrta.dispatch.policies import POLICIES

    p = sub.add_parser("dispatch", help="play a dynamic instance through the online dispatcher")
    p.add_argument("instance", help="instance JSON (task 'release' times, top-level 'events')")
    p.add_argument("--policy", choices=POLICIES, default="replan", help="(default replan)")
    p.add_argument(
        "--replan-budget",
        type=positive_float,
        default=0.2,
        metavar="S",
        help="seconds of solver time per re-plan (default 0.2)",
    )
    p.add_argument(
        "--replan-iterations",
        type=int_at_least(1),
        default=None,
        metavar="N",
        help="bound each re-plan by N solver iterations instead of time (reproducible runs)",
    )
    p.add_argument(
        "--objective",
        default="delivery",
        help="delivery (default), distance, makespan or weights like distance=1,delivery=0.5",
    )
    p.add_argument(
        "--batch-window",
        type=positive_float,
        default=30.0,
        metavar="S",
        help="seconds collected per batch (policy batch; default 30)",
    )
    p.add_argument(
        "--comm",
        type=comm_spec,
        default=None,
        metavar="SPEC",
        help="network of the cbba, auction and cbba-aco policies: range=M,loss=P,delay=ROUNDS,"
        "seed=K (default: everyone hears everyone)",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--simulate",
        action="store_true",
        help="execute in the ir-sim fleet simulator on the map (default: exact kinematics)",
    )
    p.add_argument("--out", metavar="RUN.json", help="write the run as JSON")
    p.add_argument("--csv", metavar="TASKS.csv", help="write one row per task")
    p.add_argument("--gif", metavar="RUN.gif", help="write an animation of the run")
    add_map_options(p, "plan on geodesic distances and drive around its obstacles")
    p.set_defaults(func=cmd_dispatch)
