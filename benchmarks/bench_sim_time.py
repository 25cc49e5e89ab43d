"""Simulated completion time against distance, from a ``mrta bench paper --simulate`` run.

Reads the ``results.csv`` of a benchmark run with simulation and prints, per
size and solver: seconds of simulated time per metre of planned distance,
simulated time over planned travel time (distance / 0.22 m/s), and the paired
comparison of the simulated times with a reference solver (two-sided
Wilcoxon signed-rank p, and on how many instances the solver's plan finished
sooner).

Usage::

    python benchmarks/bench_sim_time.py /tmp/bench-map/results.csv [--reference milp]
"""

from __future__ import annotations

import argparse
import statistics

from mrta.bench import read_results_csv
from mrta.bench.stats import wilcoxon_p


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", help="results.csv of mrta bench paper with simulation")
    parser.add_argument("--reference", default="milp", help="solver to compare with (milp)")
    args = parser.parse_args()
    rows = [r for r in read_results_csv(args.results) if "sim_time_s" in r.extra]
    if not rows:
        raise SystemExit(f"{args.results}: no simulated runs (run mrta bench paper --simulate)")
    solvers = list(dict.fromkeys(r.solver for r in rows))
    print(f"{args.results}: metric {rows[0].metric}, reference {args.reference}")
    head = ("tasks", "solver", "s/m", "sim/travel", "p vs ref", "sooner")
    print("{:>5} {:<10} {:>5} {:>10} {:>8} {:>7}".format(*head))
    for size in sorted({r.size for r in rows}):
        ref = {
            r.run: r.extra["sim_time_s"]
            for r in rows
            if r.size == size and r.solver == args.reference
        }
        for s in solvers:
            mine = [r for r in rows if r.size == size and r.solver == s]
            sim = statistics.mean(r.extra["sim_time_s"] for r in mine)
            dist = statistics.mean(r.total_distance_m for r in mine)
            travel = statistics.mean(r.travel_time_s for r in mine)
            pair = [(r.extra["sim_time_s"], ref[r.run]) for r in mine if r.run in ref]
            if s == args.reference or not pair:
                p, sooner = "", ""
            else:
                p = f"{wilcoxon_p([a for a, _ in pair], [b for _, b in pair]):.3g}"
                sooner = f"{sum(a < b - 1e-9 for a, b in pair)}/{len(pair)}"
            print(f"{size:>5} {s:<10} {sim / dist:>5.2f} {sim / travel:>10.3f} {p:>8} {sooner:>7}")


if __name__ == "__main__":
    main()
