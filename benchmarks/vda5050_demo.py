"""VDA 5050 over a real Mosquitto: the demo's runs, their messages and the order round trip.

Each row is one ``mrta vda5050 demo`` run (a Mosquitto of its own, one fake AGV
process per robot, the master in this process) until every task is delivered:
the paper's 3 robots, or random starts for other fleet sizes, tasks released
``--interval`` seconds apart, every vehicle at ``--speed``.

Usage::

    python benchmarks/vda5050_demo.py                         # 2x4 and 3x10, both policies
    python benchmarks/vda5050_demo.py --sizes 3x10 5x20 --policies replan

Prints, per run: tasks delivered, the run's length (dispatcher seconds),
its wall time (start-up of the vehicles included), mean delivery time,
messages sent and received by the master, orders / updates / cancels /
resends, and the order round trip (order sent -> the state that echoes it,
p50 and p95). The load average is printed beside the table: the round trip
is mostly the fake AGVs' and the broker's scheduling on a busy machine.
"""

from __future__ import annotations

import argparse
import os
import time

from mrta.vda5050.demo import demo_instance, run_demo


def _size(text: str) -> tuple[int, int]:
    robots, _, tasks = text.partition("x")
    return int(robots), int(tasks)


def main() -> None:
    """Run the demos and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", nargs="+", type=_size, default=[(2, 4), (3, 10)], metavar="RxT")
    ap.add_argument("--policies", nargs="+", default=["insertion", "replan"])
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--interval", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    head = (
        f"{'fleet':>6} {'policy':>9} {'done':>6} {'run s':>6} {'wall s':>7} {'deliv s':>8} "
        f"{'sent':>5} {'recv':>5} {'ord':>4} {'upd':>4} {'canc':>5} {'resend':>6} "
        f"{'rtt p50':>8} {'rtt p95':>8}"
    )
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print(head)
    for robots, tasks in args.sizes:
        for policy in args.policies:
            inst = demo_instance(robots, tasks, args.seed, args.speed, args.interval)
            t0 = time.perf_counter()
            run = run_demo(inst, speed_mps=args.speed, policy=policy, timeout_s=600)
            wall = time.perf_counter() - t0
            m, rep = run.metrics(), run.executor_report
            rtt = rep["order_accept_s"]
            mean = "-" if m["mean_delivery_s"] is None else f"{m['mean_delivery_s']:.1f}"
            sent, recv = sum(rep["messages_sent"].values()), sum(rep["messages_received"].values())
            p50, p95 = (1000 * (rtt[k] or 0.0) for k in ("p50", "p95"))
            print(
                f"{robots}x{tasks:<4} {policy:>9} {m['num_delivered']:>3}/{m['num_tasks']:<2} "
                f"{run.end_time_s:6.1f} {wall:7.1f} {mean:>8} {sent:5d} {recv:5d} "
                f"{rep['orders']:4d} {rep['order_updates']:4d} {rep['cancels']:5d} "
                f"{rep['resends']:6d} {p50:6.1f}ms {p95:6.1f}ms"
            )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
