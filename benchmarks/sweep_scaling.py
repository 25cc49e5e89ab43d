"""Throughput of a benchmark sweep by executor, and the overhead of the Dask path.

Two sweeps, each run on every executor: in this process (``--workers 1``),
a local pool of 2 processes (``--workers 2``) and a Dask ``LocalCluster`` of 2
worker processes (``--dask local --workers 2``):

- *timed*: ``--solves`` solves (default 200) of ``--solve-time`` seconds each
  (default 0.5): ``aco`` stopped by its time limit only, on paper instances
  of 10 tasks;
- *empty*: the same number of ``greedy`` solves of 3-task instances (well
  under a millisecond each), so that the wall time is nearly all overhead.

Each wall time covers the whole sweep: starting the workers, warming up the
JIT, every solve and collecting the rows (no files written). The table gives
solves per minute, the wall time relative to the 2-process pool, and the
overhead per solve against the pool: ``(wall - wall of the pool) / solves``.
The floor of issue 14: the Dask path takes at most 10 % more wall time than
``--workers 2`` on the timed sweep. ``--repeat`` runs everything that many
times, interleaved, and the table gives medians.

Usage::

    python benchmarks/sweep_scaling.py                       # 200 x 0.5 s (about 5 minutes)
    python benchmarks/sweep_scaling.py --solves 40             # a quick look
    python benchmarks/sweep_scaling.py --floor-only --repeat 3   # the floor, medians of 3
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from typing import Any

from mrta.bench import BenchConfig, run_sweep

EXECUTORS: dict[str, dict[str, Any]] = {
    "--workers 1": {"workers": 1},
    "--workers 2": {"workers": 2},
    "--dask local --workers 2": {"workers": 2, "dask": "local"},
}


def sweep(kind: str, solves: int, solve_time: float) -> dict[str, Any]:
    """The settings of one sweep of ``solves`` solves (as BenchConfig keywords)."""
    seeds = max(1, math.ceil(solves / 40))
    runs = math.ceil(solves / seeds)
    if kind == "timed":
        return {
            "sources": [f"paper:10x{runs}"],
            "seeds": list(range(seeds)),
            "solvers": ["aco"],
            "time_limit": solve_time,
            "params": {"aco": {"iterations": 10**9, "patience": 0}},
        }
    return {"sources": [f"paper:3x{runs}"], "seeds": list(range(seeds)), "solvers": ["greedy"]}


def timed_run(settings: dict[str, Any], executor: dict[str, Any]) -> tuple[float, int]:
    """Wall time of the whole sweep and its number of solves."""
    t = time.perf_counter()
    res = run_sweep(BenchConfig(**settings, **executor))
    wall = time.perf_counter() - t
    bad = [r for r in res.rows if r.status == "error"]
    if bad:
        raise SystemExit(f"{len(bad)} solves failed, e.g. {bad[0].error}")
    return wall, len(res.rows)


def main() -> None:
    """Print the throughput table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solves", type=int, default=200, help="solves per sweep (default 200)")
    ap.add_argument("--solve-time", type=float, default=0.5, help="seconds per timed solve")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each case (median shown)")
    ap.add_argument(
        "--floor-only", action="store_true", help="only the timed sweep on --workers 2 and Dask"
    )
    args = ap.parse_args()
    executors = {k: v for k, v in EXECUTORS.items() if not args.floor_only or k != "--workers 1"}
    kinds = ("timed",) if args.floor_only else ("timed", "empty")
    print(f"CPUs: {os.cpu_count()}; load average {os.getloadavg()[0]:.1f} at the start")
    walls: dict[tuple[str, str], list[float]] = {}
    counts: dict[str, int] = {}
    for _ in range(args.repeat):
        for kind in kinds:
            settings = sweep(kind, args.solves, args.solve_time)
            for name, executor in executors.items():
                wall, n = timed_run(settings, executor)
                walls.setdefault((kind, name), []).append(wall)
                counts[kind] = n
    print(
        f"\n{'sweep':<6} {'executor':<25} {'solves':>6} {'wall (s)':>9} {'solves/min':>10} "
        f"{'vs --workers 2':>14} {'overhead/solve (ms)':>19}"
    )
    for kind in kinds:
        pool = statistics.median(walls[(kind, "--workers 2")])
        for name in executors:
            wall = statistics.median(walls[(kind, name)])
            n = counts[kind]
            over = f"{1000 * (wall - pool) / n:.1f}" if name.startswith("--dask") else ""
            print(
                f"{kind:<6} {name:<25} {n:>6} {wall:>9.1f} {60 * n / wall:>10.0f} "
                f"{wall / pool:>13.2f}x {over:>19}"
            )
    ratio = statistics.median(walls[("timed", "--dask local --workers 2")]) / statistics.median(
        walls[("timed", "--workers 2")]
    )
    verdict = "meets" if ratio <= 1.10 else "MISSES"
    print(
        f"\nDask vs --workers 2 on {counts['timed']} solves of {args.solve_time:g} s: "
        f"{100 * (ratio - 1):+.1f} % wall time ({verdict} the floor of +10 %)"
    )


if __name__ == "__main__":
    main()
