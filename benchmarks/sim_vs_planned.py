"""Simulated completion time against planned distance / top speed, over the paper's sizes.

For each size (paper scenario: 3 robots at (0,0), (5,0), (0,4), tasks uniform
in 10 x 15 m) and seed, the instance is planned, then driven in the simulator
(TurtleBot3 Burger limits, Nav2-like follower, traffic rules) and compared
with the plan's own figures:

- ``makespan``: last robot done, simulated vs. planned (slowest robot's path
  length / 0.22 m/s);
- ``sum``: sum of the robots' completion times, simulated vs. planned (the
  paper's "Time (s)" sums the robots; its ACO rows give 6.6, 7.0 and 7.2 s per
  metre of total distance at 5, 10 and 20 tasks);
- ``s/m``: simulated sum of completion times per metre of planned distance;
- waiting time, collisions, robots stuck, and the simulator's wall time.

With ``--map default`` the tasks lie in the free space of the embedded
warehouse map (with a 5 cm safety margin), the plan is made on geodesic
distances, and the robots drive around the racks; "planned" is then the
length of the route the simulator drives (it keeps a margin from the walls).

Usage::

    python benchmarks/sim_vs_planned.py                  # 5, 10, 20 tasks, 5 seeds
    python benchmarks/sim_vs_planned.py --seeds 10 --dwell 2
    python benchmarks/sim_vs_planned.py --map default

Figures are means over the seeds; wall time is the median per simulation.
"""

from __future__ import annotations

import argparse
import statistics

from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import as_free_space, load_map
from mrta.result import solve
from mrta.sim import SimConfig, simulate
from mrta.solvers import DEFAULT_SOLVER, SOLVERS


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="5,10,20", help="task counts (default 5,10,20)")
    parser.add_argument("--seeds", type=int, default=5, help="instances per size (default 5)")
    parser.add_argument("--solver", default=DEFAULT_SOLVER, choices=list(SOLVERS))
    parser.add_argument("--dwell", type=float, default=0.0, help="dwell at each stop, s")
    parser.add_argument("--map", default=None, help="ROS map YAML or 'default' (warehouse)")
    args = parser.parse_args()
    grid = load_map(args.map) if args.map else None
    space = as_free_space(grid, None, None) if grid is not None else None
    sizes = [int(s) for s in args.sizes.split(",")]
    cfg = SimConfig(dwell_pickup=args.dwell, dwell_dropoff=args.dwell)
    print(
        f"solver {args.solver}, {args.seeds} seeds per size, dwell {args.dwell:g} s, "
        f"dt {cfg.dt:g} s, TurtleBot3 Burger (0.22 m/s, 2.84 rad/s), "
        f"map {args.map or 'none'}"
    )
    head = (
        f"{'tasks':>5} {'dist (m)':>9} {'plan mk':>8} {'sim mk':>8} {'ratio':>6} "
        f"{'plan sum':>9} {'sim sum':>8} {'ratio':>6} {'s/m':>5} {'wait (s)':>8} "
        f"{'coll':>4} {'stuck':>5} {'wall (s)':>8}"
    )
    print(head)
    print("-" * len(head))
    for m in sizes:
        rows = []
        for seed in range(args.seeds):
            if grid is None:
                problem = paper_scenario(m, seed)
                plan = solve(problem, args.solver, seed=seed).plan
            else:
                problem = paper_scenario(m, seed, grid, safety_margin=0.05)
                costs = geodesic_costs(problem, space)
                plan = solve(problem, args.solver, seed=seed, costs=costs).plan
            r = simulate(problem, plan, grid=grid, config=cfg)
            rows.append(r)
        mean = statistics.fmean
        dist = mean(r.planned_distance for r in rows)
        pmk = mean(r.planned_makespan for r in rows)
        smk = mean(r.makespan for r in rows)
        psum = mean(r.planned_sum_times for r in rows)
        ssum = mean(r.sum_completion_times for r in rows)
        print(
            f"{m:>5} {dist:>9.1f} {pmk:>8.1f} {smk:>8.1f} "
            f"{mean(r.makespan / r.planned_makespan for r in rows):>6.3f} "
            f"{psum:>9.1f} {ssum:>8.1f} "
            f"{mean(r.sum_completion_times / r.planned_sum_times for r in rows):>6.3f} "
            f"{mean(r.sum_completion_times / r.planned_distance for r in rows):>5.2f} "
            f"{mean(r.waiting_time for r in rows):>8.1f} "
            f"{sum(r.collisions for r in rows):>4} {sum(len(r.stuck) for r in rows):>5} "
            f"{statistics.median(r.wall_time_s for r in rows):>8.2f}"
        )
    print("ratio: simulated / planned (planned = path length / 0.22 m/s, no dwell, no turns)")


if __name__ == "__main__":
    main()
