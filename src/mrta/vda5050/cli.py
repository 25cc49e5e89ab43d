"""``mrta vda5050 run | fake-agv | demo``: the VDA 5050 master control, a fake AGV, a demo."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

from mrta.argtypes import int_at_least, non_negative_float, non_negative_int, positive_float
from mrta.errors import InputError

#: Default speed of a fake AGV and of the demo's fleet (m/s).
DEMO_SPEED_MPS = 2.0


@contextmanager
def _stop_on_signals() -> Iterator[Callable[[], bool]]:
    """SIGINT / SIGTERM ask the run to stop and report; a second SIGINT aborts."""
    flag = {"stop": False}

    def handler(signum: int, frame: FrameType | None) -> None:
        if flag["stop"] and signum == signal.SIGINT:
            raise KeyboardInterrupt
        flag["stop"] = True
        print("\nmrta: stopping, writing the run so far (Ctrl-C again to abort)", file=sys.stderr)

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # not in the main thread
        yield lambda: False
        return
    try:
        yield lambda: flag["stop"]
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _point_arg(text: str) -> tuple[float, float]:
    from mrta.ros.cli import _point_arg as parse

    return parse(text)


def _id_arg(what: str) -> Callable[[str], str]:
    def parse(text: str) -> str:
        from mrta.vda5050.messages import check_id

        try:
            return check_id(text, what)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parse


def _report(run: Any, out: str | None) -> None:
    from mrta.dispatch.cli import format_metrics

    rep = run.executor_report
    print(format_metrics(run.metrics()))
    print(
        f"messages: sent {sum(rep['messages_sent'].values())} "
        f"({', '.join(f'{k} {v}' for k, v in sorted(rep['messages_sent'].items()))}), "
        f"received {sum(rep['messages_received'].values())}, refused {rep['messages_refused']}; "
        f"orders {rep['orders']}, updates {rep['order_updates']}, cancels {rep['cancels']}, "
        f"resends {rep['resends']}"
    )
    print(f"ran {run.end_time_s:.1f} s")
    if out:
        run.write(out)
        print(f"run written to {out}")


def cmd_run(args: argparse.Namespace) -> int:
    """``mrta vda5050 run``: the master control until Ctrl-C (or ``--until-done``)."""
    from mrta.cli_options import check_output, free_space
    from mrta.dispatch.scenario import read_dynamic
    from mrta.vda5050.master import Master

    check_output(args.out, "--out")
    instance = read_dynamic(args.instance)
    space = free_space(args, instance.problem.robots)
    master = Master(
        instance,
        args.broker,
        manufacturer=args.manufacturer,
        interface=args.interface,
        objective=args.objective,
        policy=args.policy,
        replan_budget=args.replan_budget,
        seed=args.seed,
        space=space,
        map_id=args.map_id,
        wait_s=args.wait,
        db=args.db,
    )
    from tqdm import tqdm

    bar = tqdm(desc="vda5050", unit="task", delay=1.0, leave=False, file=sys.stderr)

    def progress(t: float, settled: int, known: int) -> None:
        if (settled, known) != (bar.n, bar.total):
            bar.total, bar.n = known, settled
            bar.refresh()

    master.log = lambda text: bar.write(f"{time.strftime('%H:%M:%S')} {text}", file=sys.stderr)
    with _stop_on_signals() as stop:
        try:
            run = master.run(
                until_done=args.until_done,
                duration_s=args.duration,
                should_stop=stop,
                on_progress=progress,
            )
        finally:
            bar.close()
    _report(run, args.out)
    if run.interrupted:
        return 130
    missing = run.metrics()["num_released"] - run.metrics()["num_delivered"]
    return 1 if args.until_done and (missing or run.num_unreleased) else 0


def cmd_fake_agv(args: argparse.Namespace) -> int:
    """``mrta vda5050 fake-agv``: one simulated vehicle until Ctrl-C / SIGTERM."""
    from mrta.vda5050.fake_agv import run_fake_agv

    run_fake_agv(
        args.broker,
        args.manufacturer,
        args.serial,
        args.start,
        speed_mps=args.speed,
        action_s=args.action_time,
        interface=args.interface,
        map_id=args.map_id,
        state_period_s=args.state_period,
        duration_s=args.duration,
    )
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``mrta vda5050 demo``: broker, master and fake AGVs, until every task is delivered."""
    from mrta.vda5050.demo import demo_instance, run_demo

    instance = demo_instance(args.robots, args.tasks, args.seed, args.speed, args.interval)
    with _stop_on_signals() as stop:
        run = run_demo(
            instance,
            broker_url=args.broker,
            manufacturer=args.manufacturer,
            speed_mps=args.speed,
            action_s=args.action_time,
            objective=args.objective,
            policy=args.policy,
            timeout_s=args.timeout,
            should_stop=stop,
        )
    _report(run, args.out)
    if run.interrupted:
        return 130
    m = run.metrics()
    if m["num_delivered"] < m["num_tasks"]:
        print(
            f"mrta: error: {m['num_tasks'] - m['num_delivered']} task(s) not delivered "
            f"within {args.timeout:g} s",
            file=sys.stderr,
        )
        return 1
    return 0


def _common(q: argparse.ArgumentParser, broker_required: bool = True) -> None:
    from mrta.vda5050.fake_agv import DEFAULT_MAP_ID
    from mrta.vda5050.messages import DEFAULT_INTERFACE

    q.add_argument(
        "--broker",
        required=broker_required,
        metavar="mqtt://HOST:PORT",
        help="the MQTT broker" + ("" if broker_required else " (default: start a Mosquitto)"),
    )
    q.add_argument(
        "--interface",
        type=_id_arg("interface"),
        default=DEFAULT_INTERFACE,
        help=f"first topic level (default {DEFAULT_INTERFACE})",
    )
    q.add_argument(
        "--map-id",
        type=_id_arg("map id"),
        default=DEFAULT_MAP_ID,
        help=f"mapId of node and vehicle positions (default {DEFAULT_MAP_ID})",
    )


def register(sub: Any) -> None:
    """Add ``mrta vda5050`` (``run``, ``fake-agv``, ``demo``) to the ``mrta`` subcommands."""
    from mrta.cli_options import add_map_options
    from mrta.dispatch.policies import POLICIES

    p = sub.add_parser("vda5050", help="VDA 5050 master control over MQTT, fake AGVs, a demo")
    kinds = p.add_subparsers(dest="vda5050_kind", required=True, parser_class=type(p))

    q = kinds.add_parser(
        "run",
        help="the dispatcher as a VDA 5050 2.1.0 master control: state in, orders out",
        description="The master control (see docs/vda5050.md): the instance's robots are the "
        "vehicles (serial number = robot id), its tasks are released at their 'release' "
        "times, and more arrive as JSON on mrta/v1/task_requests.",
    )
    q.add_argument("instance", help="instance JSON (robots = vehicles; task 'release' times)")
    q.add_argument(
        "--manufacturer", required=True, type=_id_arg("manufacturer"), help="topic level 2"
    )
    _common(q)
    q.add_argument("--policy", choices=POLICIES, default="replan", help="(default replan)")
    q.add_argument(
        "--objective",
        default="delivery",
        help="delivery (default), distance, makespan or weights like distance=1,delivery=0.5",
    )
    q.add_argument(
        "--replan-budget",
        type=positive_float,
        default=0.2,
        metavar="S",
        help="seconds per re-plan (default 0.2)",
    )
    q.add_argument("--seed", type=non_negative_int, default=0, help="solver seed (default 0)")
    q.add_argument(
        "--until-done", action="store_true", help="stop once every task is delivered or rejected"
    )
    q.add_argument("--duration", type=positive_float, metavar="S", help="stop after S seconds")
    q.add_argument(
        "--wait",
        type=non_negative_float,
        default=5.0,
        metavar="S",
        help="seconds to wait at start for every vehicle to be ONLINE (default 5)",
    )
    q.add_argument(
        "--db",
        metavar="PATH",
        help="SQLite store: open tasks, orders and plans survive a restart of the master "
        "(default: none; :memory: is none too)",
    )
    q.add_argument("--out", metavar="RUN.json", help="write the run as JSON (as mrta dispatch)")
    add_map_options(q, "geodesic costs, and order nodes that lead around its obstacles")
    q.set_defaults(func=cmd_run)

    q = kinds.add_parser(
        "fake-agv",
        help="a simulated VDA 5050 vehicle: takes orders, drives, picks and drops",
        description="A point vehicle that follows VDA 5050 2.1.0: connection ONLINE (last will "
        "CONNECTIONBROKEN, OFFLINE on Ctrl-C), the order acceptance rules, actions WAITING -> "
        "RUNNING -> FINISHED, a state on every event and at least every second.",
    )
    q.add_argument(
        "--manufacturer", required=True, type=_id_arg("manufacturer"), help="topic level 2"
    )
    q.add_argument("--serial", required=True, type=_id_arg("serial number"), help="serial number")
    q.add_argument(
        "--start", type=_point_arg, default=(0.0, 0.0), metavar="X,Y", help="start (default 0,0)"
    )
    q.add_argument(
        "--speed",
        type=positive_float,
        default=DEMO_SPEED_MPS,
        metavar="M/S",
        help=f"driving speed (default {DEMO_SPEED_MPS:g})",
    )
    q.add_argument(
        "--action-time",
        type=non_negative_float,
        default=1.0,
        metavar="S",
        help="seconds of a pick or drop without a duration parameter (default 1)",
    )
    q.add_argument(
        "--state-period",
        type=positive_float,
        default=1.0,
        metavar="S",
        help="longest time between two state messages (default 1)",
    )
    q.add_argument("--duration", type=positive_float, metavar="S", help="stop after S seconds")
    _common(q)
    q.set_defaults(func=cmd_fake_agv)

    q = kinds.add_parser(
        "demo",
        help="broker, master and fake AGVs in one command, until every task is delivered",
        description="Starts Mosquitto (unless --broker), one fake AGV process per robot, and the "
        "master; releases the tasks one every --interval seconds and prints the run.",
    )
    q.add_argument("--robots", type=int_at_least(1), default=3, help="fleet size (default 3)")
    q.add_argument("--tasks", type=int_at_least(1), default=10, help="tasks (default 10)")
    q.add_argument("--seed", type=non_negative_int, default=0, help="scenario seed (default 0)")
    q.add_argument(
        "--speed",
        type=positive_float,
        default=DEMO_SPEED_MPS,
        metavar="M/S",
        help=f"speed of every vehicle (default {DEMO_SPEED_MPS:g})",
    )
    q.add_argument(
        "--interval",
        type=non_negative_float,
        default=1.0,
        metavar="S",
        help="seconds between two task releases (default 1)",
    )
    q.add_argument(
        "--action-time",
        type=non_negative_float,
        default=0.5,
        metavar="S",
        help="seconds of each pick and drop (default 0.5)",
    )
    q.add_argument(
        "--manufacturer", type=_id_arg("manufacturer"), default="mrta", help="(default mrta)"
    )
    q.add_argument("--broker", metavar="mqtt://HOST:PORT", help="default: start a Mosquitto")
    q.add_argument("--policy", choices=POLICIES, default="replan", help="(default replan)")
    q.add_argument("--objective", default="delivery", help="(default delivery)")
    q.add_argument(
        "--timeout",
        type=positive_float,
        default=300.0,
        metavar="S",
        help="give up after S seconds (default 300)",
    )
    q.add_argument("--out", metavar="RUN.json", help="write the run as JSON")
    q.set_defaults(func=cmd_demo)
