"""Speed and quality of the baselines ``greedy`` and ``pso`` against the exact ``milp``.

On paper-scenario instances (3 robots, 10 x 15 m) of 5, 10 and 20 tasks, each
solver runs on several seeds; the table gives median runtime and the mean gap
of its cost to the proven optimum. A last block times greedy insertion alone
on large instances (no optimum: MILP would take too long).

Usage::

    python benchmarks/baselines.py                 # 5 seeds, default PSO settings
    python benchmarks/baselines.py --seeds 10
"""

from __future__ import annotations

import argparse
import statistics
import time

from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.solvers import get_solver, make_params
from mrta.solvers.base import Budget


def main() -> None:
    """Print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--sizes", default="5,10,20")
    args = ap.parse_args()
    names = ["greedy", "pso", "milp"]
    solvers = {n: get_solver(n) for n in names}
    params = {n: make_params(solvers[n].Params) for n in names}
    header = f"{'tasks':>5} " + " ".join(f"{n + ' (s)':>10} {n + ' gap':>9}" for n in names)
    print(f"paper scenario, {args.seeds} seeds: median runtime, mean gap to the MILP optimum")
    print(header)
    print("-" * len(header))
    for m in (int(s) for s in args.sizes.split(",")):
        times: dict[str, list[float]] = {n: [] for n in names}
        gaps: dict[str, list[float]] = {n: [] for n in names}
        for seed in range(args.seeds):
            costs = euclidean_costs(paper_scenario(m, seed))
            found = {}
            for n in names:
                t = time.perf_counter()
                out = solvers[n].solve(costs, params[n], seed, Budget())
                times[n].append(time.perf_counter() - t)
                found[n] = out.cost
            for n in names:
                gaps[n].append(found[n] / found["milp"] - 1.0)
        cells = " ".join(
            f"{statistics.median(times[n]):>10.4f} {100 * statistics.mean(gaps[n]):>8.1f}%"
            for n in names
        )
        print(f"{m:>5} {cells}")
    print("\ngreedy insertion alone, random instances in 100 x 100 m (median of 3)")
    print(f"{'tasks':>5} {'robots':>6} {'time (s)':>9}")
    for m, n in ((500, 20), (1000, 50)):
        costs = euclidean_costs(random_scenario(n, m, 100.0, 100.0, 0))
        ts = []
        for _ in range(3):
            t = time.perf_counter()
            solvers["greedy"].solve(costs, params["greedy"], 0, Budget())
            ts.append(time.perf_counter() - t)
        print(f"{m:>5} {n:>6} {statistics.median(ts):>9.3f}")


if __name__ == "__main__":
    main()
