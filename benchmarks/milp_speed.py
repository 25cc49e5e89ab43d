"""Time for the exact MILP to prove optimality, by instance size.

Instances (as in issue 3): the paper's scenario with 20 tasks (3 robots,
10 x 15 m); 100 tasks / 10 robots and, with ``--large``, 500 tasks /
20 robots, uniform in 100 x 100 m (``random_scenario``). Each size runs on
several seeds; the table gives the median wall time of a full solve (model
building included), its range, the median number of cut rounds, how many
runs were proven optimal, and how far the greedy warm start is from the
optimum.

Usage::

    python benchmarks/milp_speed.py                  # 20 and 100 tasks, 5 seeds
    python benchmarks/milp_speed.py --large          # also 500 tasks (about a minute)
    python benchmarks/milp_speed.py --compare-presolve   # also time HiGHS presolve on
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.solvers.base import Budget
from mrta.solvers.greedy import cheapest_insertion
from mrta.solvers.milp import MILP, MILPParams

SIZES: dict[str, tuple[int, int, Callable[[int], CostMatrices]]] = {
    "paper-20": (20, 3, lambda s: euclidean_costs(paper_scenario(20, s))),
    "random-100": (100, 10, lambda s: euclidean_costs(random_scenario(10, 100, 100, 100, s))),
    "random-500": (500, 20, lambda s: euclidean_costs(random_scenario(20, 500, 100, 100, s))),
}


def timed(costs: CostMatrices, params: MILPParams) -> tuple[float, int, bool, float]:
    """Wall time, cut rounds, proven optimal?, cost of one solve."""
    t = time.perf_counter()
    out = MILP().solve(costs, params, 0, Budget())
    return time.perf_counter() - t, out.num_iterations, out.status == "optimal", out.cost


def main() -> None:
    """Print the speed table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="instances per size (default 5)")
    ap.add_argument("--large", action="store_true", help="also 500 tasks / 20 robots")
    ap.add_argument("--large-seeds", type=int, default=3, help="instances at 500 tasks")
    ap.add_argument("--compare-presolve", action="store_true", help="also time presolve=on")
    args = ap.parse_args()
    names = ["paper-20", "random-100"] + (["random-500"] if args.large else [])
    MILP().solve(euclidean_costs(paper_scenario(5, 0)), MILPParams(), 0, Budget())  # warm up
    header = (
        f"{'instance':<11} {'tasks':>5} {'robots':>6} {'seeds':>5} {'median (s)':>10} "
        f"{'min-max (s)':>13} {'rounds':>6} {'optimal':>7} {'greedy gap':>10}"
    )
    if args.compare_presolve:
        header += f" {'presolve on (s)':>15} {'ratio':>6}"
    print(header)
    print("-" * len(header))
    for name in names:
        m, n, make = SIZES[name]
        seeds = args.large_seeds if name == "random-500" else args.seeds
        times, rounds, proven, gaps, slow = [], [], 0, [], []
        for seed in range(seeds):
            costs = make(seed)
            dt, r, ok, cost = timed(costs, MILPParams())
            times.append(dt)
            rounds.append(r)
            proven += ok
            start = cheapest_insertion(costs)
            if start is not None:
                gaps.append(costs.total_cost(start) / cost - 1.0)
            if args.compare_presolve:
                slow.append(timed(costs, MILPParams(presolve=True))[0])
        med = statistics.median(times)
        gap = f"{100 * statistics.mean(gaps):.1f}%" if gaps else "-"
        line = (
            f"{name:<11} {m:>5} {n:>6} {seeds:>5} {med:>10.3f} "
            f"{min(times):>6.3f}-{max(times):<6.3f} {statistics.median(rounds):>6g} "
            f"{proven:>3}/{seeds:<3} {gap:>10}"
        )
        if args.compare_presolve:
            s = statistics.median(slow)
            line += f" {s:>15.3f} {s / med:>5.1f}x"
        print(line)


if __name__ == "__main__":
    main()
