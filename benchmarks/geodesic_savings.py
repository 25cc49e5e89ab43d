"""How much obstacle-aware planning saves on the default warehouse map.

For each seed: the paper's scenario (3 robots at (0, 0), (5, 0), (0, 4)) with
20 tasks drawn in the free space of the embedded warehouse map (inflated by
0.105 m). Two plans are made with the exact ``milp`` solver:

- the *Euclidean-optimal* plan, optimal for straight-line distances (what the
  paper's cost function plans on);
- the *geodesic-optimal* plan, optimal for the shortest collision-free
  distances on the map.

Both are then scored by what a robot really drives: the geodesic length (and,
as a cross-check, the length of the smoothed waypoint paths of
``mrta.paths.plan_waypoints``). The Euclidean plan's straight-line length is
what its planner believed it would cost. "saving" is relative to the whole
driven distance; "empty legs" relative to the part a plan can change (the
driven distance less the loaded legs pickup -> drop-off, which are the same in
every plan).

Usage::

    python benchmarks/geodesic_savings.py              # 20 tasks, seeds 0..9
    python benchmarks/geodesic_savings.py --tasks 20 --seeds 10 --solver milp
"""

from __future__ import annotations

import argparse
import statistics

from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import default_map
from mrta.paths import path_length, plan_waypoints
from mrta.plan import evaluate
from mrta.result import solve


def main() -> None:
    """Print one row per seed and the mean +- std."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--solver", default="milp", help="solver of both plans (default milp)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="per solve, in seconds")
    args = parser.parse_args()
    grid = default_map()
    space = grid.inflate()
    print(
        f"default warehouse map, paper scenario with {args.tasks} tasks, "
        f"solver {args.solver}; distances in metres"
    )
    header = (
        f"{'seed':>4} {'E-plan believed':>15} {'E-plan driven':>13} {'G-plan driven':>13} "
        f"{'saving':>7} {'empty legs':>10} {'E path':>8} {'G path':>8} {'status E/G':>17}"
    )
    print(header)
    rows = []
    for seed in range(args.seeds):
        p = paper_scenario(args.tasks, seed, grid=space)
        eu, geo = euclidean_costs(p), geodesic_costs(p, space)
        plan_e = solve(p, args.solver, seed=seed, costs=eu, time_limit=args.time_limit)
        plan_g = solve(p, args.solver, seed=seed, costs=geo, time_limit=args.time_limit)
        believed = plan_e.cost
        driven_e = evaluate(p, plan_e.plan, geo).total_distance
        driven_g = plan_g.cost
        path_e = sum(map(path_length, plan_waypoints(p, plan_e.plan, space).values()))
        path_g = sum(map(path_length, plan_waypoints(p, plan_g.plan, space).values()))
        saving = 100 * (driven_e - driven_g) / driven_e
        loaded = float(geo.L.sum())  # the same in every plan
        empty_saving = 100 * (driven_e - driven_g) / (driven_e - loaded)
        rows.append((believed, driven_e, driven_g, saving, empty_saving, path_e, path_g))
        status = f"{plan_e.status}/{plan_g.status}"
        print(
            f"{seed:>4} {believed:>15.2f} {driven_e:>13.2f} {driven_g:>13.2f} {saving:>6.1f}% "
            f"{empty_saving:>9.1f}% {path_e:>8.2f} {path_g:>8.2f} {status:>17}"
        )
    cols = list(zip(*rows, strict=True))
    mean = [statistics.mean(c) for c in cols]
    std = [statistics.stdev(c) if len(c) > 1 else 0.0 for c in cols]
    for name, v in (("mean", mean), ("std", std)):
        print(
            f"{name:>4} {v[0]:>15.2f} {v[1]:>13.2f} {v[2]:>13.2f} {v[3]:>6.1f}% "
            f"{v[4]:>9.1f}% {v[5]:>8.2f} {v[6]:>8.2f}"
        )
    under = 100 * (mean[1] - mean[0]) / mean[1]
    print(
        f"\nThe Euclidean plan's own estimate is {under:.1f}% below what it really drives; "
        f"planning on geodesic distances drives {mean[3]:.1f}% less (mean over seeds)."
    )


if __name__ == "__main__":
    main()
