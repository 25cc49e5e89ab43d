"""Long routes on the full model: does ``--time-limit`` hold, and what does the plan cost?

Instances as ``random_scenario(n, m, W, W, seed)`` (``W = 300`` m, tasks
spread over the square) with every robot's ``capacity`` 3 and every task's
``demand`` 1, no windows: about ``2m / n`` stops per route, so every pass of
the engine's local search and every regret insertion scans long routes (at
20 robots x 2000 tasks one regret-2 insertion of all tasks took 41 s before
the construction went in batches). Each case runs
``mrta solve INSTANCE --time-limit T`` in a fresh process (set-up and
loading the cached kernels inside the limit) and prints its wall time, peak
RSS, distance and ALNS iterations; with ``--src A --src B`` it runs the
same cases for each source tree in turn (an A/B in one run, same load).

Run::

    PYTHONPATH=src python benchmarks/long_routes.py [--cases 5x500,20x2000] [--time-limit 20]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mrta.generate import random_scenario
from mrta.problem import Problem, Robot, Task, write_instance

CHILD = """
import json, resource, sys
from mrta.cli import main
code = main(sys.argv[1:])
print("RSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def instance(n: int, m: int, seed: int) -> Problem:
    """``random_scenario(n, m, 300, 300, seed)`` with capacity 3 and demand 1."""
    base = random_scenario(n, m, 300.0, 300.0, seed)
    robots = [Robot(r.id, r.start, speed=r.speed, capacity=3.0) for r in base.robots]
    tasks = [Task(t.id, t.pickup, t.dropoff, demand=1.0) for t in base.tasks]
    return Problem(tuple(robots), tuple(tasks), name=f"long-{n}x{m}-s{seed}")


def run(src: str | None, path: Path, seconds: float) -> tuple[float, float, float, int]:
    """``(wall s, peak RSS MB, distance, iterations)`` of one ``mrta solve``."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(Path(src) / "src")
    out = path.with_suffix(".plan.json")
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, "solve", str(path), "--time-limit", f"{seconds:g}",
         "--out", str(out)],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    rss = next(int(x.split()[1]) for x in proc.stdout.splitlines() if x.startswith("RSS_KB"))
    plan = json.loads(out.read_text())
    return wall, rss / 1024, float(plan["total_distance"]), int(plan["num_iterations"])


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="5x500,20x2000", help="robots x tasks, comma-separated")
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--src", action="append", help="source tree to run (repeat for an A/B)")
    args = ap.parse_args()
    srcs = args.src or [None]
    print(f"long routes, --time-limit {args.time_limit:g}, load {os.getloadavg()[0]:.2f}")
    print("| case | source | wall s | peak RSS MB | distance | iterations | load |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases.split(","):
            n, m = (int(x) for x in case.split("x"))
            path = Path(tmp) / f"{case}.json"
            write_instance(instance(n, m, args.seed), path)
            for src in srcs:
                wall, rss, dist, its = run(src, path, args.time_limit)
                print(f"| {case} | {src or 'this'} | {wall:.2f} | {rss:.0f} | {dist:.1f} | {its} "
                      f"| {os.getloadavg()[0]:.2f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
