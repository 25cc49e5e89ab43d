"""Large plans on the warehouse map: do 3 robots finish 100, 200, 400 tasks in the simulator?

Each row: a paper-style instance with its pickups and drop-offs in the free
space of the embedded warehouse map (``mrta generate --map default``),
planned on geodesic distances (greedy by default: it takes seconds, and
its long routes through the aisles meet head-on often), then driven in the
simulator around the map's walls. It prints how many tasks were done, how
many robots got stuck (and why), contacts, yields, and the wall time.

Before the back-off rule of :mod:`mrta.sim.traffic`, the greedy plan of 3
robots x 200 tasks (seed 0) ended with all three robots stuck head-on in an
aisle and 172/200 tasks done.

Usage::

    python benchmarks/sim_warehouse_scale.py                       # 100 200 400, seed 0
    python benchmarks/sim_warehouse_scale.py --tasks 200 --seeds 0 1 2 --solver aco \\
        --time-limit 30
"""

from __future__ import annotations

import argparse
import time

from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import as_free_space, default_map
from mrta.result import solve
from mrta.sim import simulate


def main() -> None:
    """Print one row per (tasks, seed)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, nargs="+", default=[100, 200, 400])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--solver", default="greedy")
    ap.add_argument("--time-limit", type=float, default=None, help="solver limit (s)")
    args = ap.parse_args()
    grid = default_map()
    space = as_free_space(grid)
    print(
        "| tasks | seed | solver | done | stuck | contacts | yields | sim makespan (s) "
        "| planned (s) | sim wall (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for m in args.tasks:
        for seed in args.seeds:
            problem = paper_scenario(m, seed, space)
            costs = geodesic_costs(problem, space)
            plan = solve(
                problem, args.solver, seed=seed, costs=costs, time_limit=args.time_limit
            ).plan
            t0 = time.perf_counter()
            r = simulate(problem, plan, grid=grid)
            wall = time.perf_counter() - t0
            done = sum(s.tasks_done for s in r.robots.values())
            stuck = ", ".join(f"{rid}: {r.robots[rid].stuck_reason}" for rid in r.stuck) or "0"
            yields = sum(s.num_yields for s in r.robots.values())
            planned = max(s.planned_time for s in r.robots.values())
            print(
                f"| {m} | {seed} | {args.solver} | {done}/{m} | {stuck} | {r.collisions} "
                f"| {yields} | {r.makespan:.0f} | {planned:.0f} | {wall:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
