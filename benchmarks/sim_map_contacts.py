"""Wall contacts of simulated runs on the warehouse map, by task margin and follower setting.

For the paper's sizes (5, 10, 20 tasks) and ``--seeds`` seeds, tasks are drawn
in the free space of the embedded warehouse map (inflated by the robot radius
plus ``--task-margin``), planned greedily on geodesic distances and driven in
the simulator along the planner's paths. Prints how many runs had a stop
closer to a wall than the robot radius (the simulator warns), how many touched
a wall, the contacts, the robots stuck, and the closest any robot's centre
came to a wall's face over all runs (a robot of radius 0.105 m touches below that).

Usage::

    python benchmarks/sim_map_contacts.py                           # default tasks, 0.3 rad
    python benchmarks/sim_map_contacts.py --task-margin 0.05        # tasks 5 cm farther off walls
    python benchmarks/sim_map_contacts.py --rotate-threshold 0.785  # Nav2's RPP default
"""

from __future__ import annotations

import argparse
import warnings

from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import as_free_space, default_map
from mrta.result import solve
from mrta.sim import SimConfig, simulate


def main() -> None:
    """Print one summary line."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--task-margin", type=float, default=0.0, help="metres (default 0)")
    parser.add_argument("--rotate-threshold", type=float, default=SimConfig().rotate_threshold)
    args = parser.parse_args()
    grid = default_map()
    space = as_free_space(grid, None, None)
    cfg = SimConfig(rotate_threshold=args.rotate_threshold)
    runs = warned = touched = contacts = stuck = 0
    closest = float("inf")
    for size in (5, 10, 20):
        for seed in range(args.seeds):
            margin = args.task_margin if args.task_margin > 0 else None
            problem = paper_scenario(size, seed, grid, safety_margin=margin)
            plan = solve(problem, "greedy", seed=seed, costs=geodesic_costs(problem, space)).plan
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                r = simulate(problem, plan, grid=grid, config=cfg)
            runs += 1
            warned += bool(caught)
            touched += bool(r.collisions)
            contacts += r.collisions
            stuck += len(r.stuck)
            centres = r.trajectory[:, :, :2].reshape(-1, 2)
            closest = min(closest, float(grid.clearance(centres, 1.0).min()))
    print(
        f"task margin {args.task_margin:g} m, rotate threshold {args.rotate_threshold:g} rad: "
        f"{runs} runs, {warned} with a stop near a wall, {touched} with contacts, "
        f"{contacts} contacts, {stuck} robots stuck; closest centre to a wall {closest:.3f} m"
    )


if __name__ == "__main__":
    main()
