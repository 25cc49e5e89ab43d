"""Traffic stress test of the simulator: many robots in a small room.

Random instances with ``--robots`` robots and ``--tasks`` tasks in a
``--size`` x ``--size`` metre room (6 robots, 20 tasks, 4 m by default: far
denser than the paper's 3 robots in 10 x 15 m) are planned and driven with a
2 s dwell at every stop. The table shows, per instance, how often robots
waited, stepped aside (yield) or drove around a standing robot (detour), the
waiting time, collisions (must be 0) and robots reported stuck.

Usage::

    python benchmarks/sim_traffic.py                 # 10 instances
    python benchmarks/sim_traffic.py --instances 20 --robots 8
"""

from __future__ import annotations

import argparse
import statistics

from mrta.generate import random_scenario
from mrta.result import solve
from mrta.sim import SimConfig, simulate
from mrta.solvers import SOLVERS


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--instances", type=int, default=10)
    parser.add_argument("--robots", type=int, default=6)
    parser.add_argument("--tasks", type=int, default=20)
    parser.add_argument("--size", type=float, default=4.0, help="room side in metres")
    parser.add_argument("--solver", default="greedy", choices=list(SOLVERS))
    parser.add_argument("--dwell", type=float, default=2.0)
    args = parser.parse_args()
    cfg = SimConfig(dwell_pickup=args.dwell, dwell_dropoff=args.dwell)
    print(
        f"{args.robots} robots, {args.tasks} tasks in {args.size:g} x {args.size:g} m, "
        f"solver {args.solver}, dwell {args.dwell:g} s"
    )
    head = (
        f"{'seed':>4} {'waits':>5} {'yields':>6} {'detours':>7} {'wait (s)':>8} "
        f"{'makespan':>8} {'planned':>7} {'coll':>4} {'stuck':>5} {'wall (s)':>8}"
    )
    print(head)
    print("-" * len(head))
    rows = []
    for seed in range(args.instances):
        problem = random_scenario(args.robots, args.tasks, args.size, args.size, seed)
        plan = solve(problem, args.solver, seed=seed).plan
        r = simulate(problem, plan, config=cfg)
        rows.append(r)
        stats = r.robots.values()
        print(
            f"{seed:>4} {sum(s.num_waits for s in stats):>5} "
            f"{sum(s.num_yields for s in stats):>6} {sum(s.num_detours for s in stats):>7} "
            f"{r.waiting_time:>8.1f} {r.makespan:>8.1f} {r.planned_makespan:>7.1f} "
            f"{r.collisions:>4} {len(r.stuck):>5} {r.wall_time_s:>8.2f}"
        )
    print(
        f"total: {sum(r.collisions for r in rows)} collisions, "
        f"{sum(len(r.stuck) for r in rows)} robots stuck in {len(rows)} runs; "
        f"median wall time {statistics.median(r.wall_time_s for r in rows):.2f} s"
    )


if __name__ == "__main__":
    main()
