"""Large instances: ``mrta solve`` against PyVRP at the same wall-clock budget.

For each size (robots = tasks / 100, uniform points in 1000 x 1000 m, as
``mrta generate --scenario random`` makes them), in one run and on the same
instance:

- *build*: seconds to build the cost matrices and the colony's candidate
  lists (measured in this process, after a warm-up);
- *aco*: the whole command ``python -m mrta solve INSTANCE --time-limit B``
  in a fresh process: wall time (start-up, reading, set-up, search,
  evaluation, writing the plan), peak RSS (``/usr/bin/time``), iterations and the
  total distance;
- *f32*: how far the plan's distance on float32 matrices (used above
  ``FLOAT32_ABOVE_TASKS`` tasks) is from the same plan measured in float64
  from the coordinates (relative);
- *pyvrp*: ``python benchmarks/peers.py pyvrp INSTANCE --time-limit B`` in a
  fresh process: PyVRP's default ``solve`` with the same wall-clock budget
  as ``mrta solve``, counted the same way (start-up up to 10 % of ``B``,
  then building the matrices and its dense integer model and the search;
  :func:`peers.pyvrp_solve` has the model), its whole wall time and peak
  RSS. Its plan is scored on our matrices (PyVRP only up to
  ``--pyvrp-max-tasks``: its dense matrices need about 13 GB at 20 000
  tasks);
- *ratio*: aco's distance / PyVRP's;
- *bound*: a lower bound on any plan's distance (the loaded legs plus each
  task's cheapest way in) and aco's distance over it.

Timings are wall-clock seconds on whatever shares the CPU; *load* is the
1-minute load average before the row's first run and after its last,
marked "loaded" above the core count (such a row does not go into the README).

Usage::

    python benchmarks/scale.py                          # 1000 ... 20 000 tasks
    python benchmarks/scale.py --sizes 1000,2000        # a quick run
    python benchmarks/scale.py --sizes 10000 --time-limit 20 --no-pyvrp
    python benchmarks/scale.py --sizes 20000 --pyvrp-max-tasks 20000  # needs > 13 GB
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SRC = str(Path(__file__).resolve().parents[1] / "src")
TIME = "/usr/bin/time"

PEERS = str(Path(__file__).resolve().with_name("peers.py"))


def run_measured(cmd: list[str], env: dict[str, str]) -> tuple[str, float, float]:
    """Run ``cmd``; its stdout, wall seconds and peak RSS in MB.

    The peak comes from ``/usr/bin/time`` where it exists: a child forked
    straight from this (large) process would count this process's memory
    too, since Linux keeps the peak across ``exec``. Elsewhere ``os.wait4``
    gives that upper bound.
    """
    with tempfile.TemporaryFile() as out, tempfile.NamedTemporaryFile("r") as peak:
        timer = ["/usr/bin/time", "-f", "%M", "-o", peak.name] if os.path.exists(TIME) else []
        t = time.perf_counter()
        proc = subprocess.Popen(timer + cmd, stdout=out, stderr=subprocess.DEVNULL, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode()
        rss_kb = float(peak.read().split()[-1]) if timer else float(usage.ru_maxrss)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[:4]} failed with exit code {proc.returncode}")
    return text, wall, rss_kb / 1024.0


def exact_distance(problem: object, routes: list[list[int]]) -> float:
    """Total distance of index ``routes`` in float64 from the coordinates."""
    s, p, d = problem.starts(), problem.pickups(), problem.dropoffs()  # type: ignore[attr-defined]
    total = float(np.linalg.norm(p - d, axis=1).sum())
    for i, r in enumerate(routes):
        if r:
            idx = np.asarray(r)
            total += float(np.linalg.norm(s[i] - p[idx[0]]))
            total += float(np.linalg.norm(d[idx[:-1]] - p[idx[1:]], axis=1).sum())
    return total


def build(problem: object) -> tuple[float, float]:
    """Seconds to build the cost matrices and the colony's candidate lists, and a bound.

    The bound: every task is entered once, from a start or a drop-off, so the
    loaded legs plus each task's cheapest way in bound every plan's distance
    from below.
    """
    from mrta.costs import euclidean_costs
    from mrta.solvers import local_search as ls

    t = time.perf_counter()
    costs = euclidean_costs(problem)  # type: ignore[arg-type]
    m = costs.num_tasks
    C, _ = ls.giant_costs(costs)
    _, cand_in = ls.candidate_lists(C, m, 10)
    seconds = time.perf_counter() - t
    cheapest_in = sum(ls.arc(C, int(cand_in[v, 0]), v) for v in range(m)) if m > 1 else 0.0
    return seconds, float(np.sum(costs.L) + cheapest_in)


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,2000,5000,10000,20000", help="tasks, comma-separated")
    ap.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="seconds for both solvers (default: 20, and 60 from 20 000 tasks on)",
    )
    ap.add_argument("--seed", type=int, default=1, help="instance and solver seed")
    ap.add_argument("--no-pyvrp", action="store_true", help="leave PyVRP out")
    ap.add_argument(
        "--pyvrp-max-tasks",
        type=int,
        default=10000,
        help="run PyVRP only up to this size (its two dense int64 matrices need about "
        "6.5 GB at 20 000 tasks, before its own copies)",
    )
    args = ap.parse_args()
    sys.path.insert(0, SRC)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from peers import Load, cores, load_average

    from mrta.generate import random_scenario
    from mrta.plan import read_plan
    from mrta.problem import write_instance
    from mrta.solvers import aco

    aco.warm_up()
    env = dict(os.environ, PYTHONPATH=SRC)
    header = (
        f"{'tasks':>6} {'robots':>6} {'limit':>5} {'build s':>7} | {'aco wall':>8} {'RSS MB':>7} "
        f"{'iters':>6} {'distance':>12} {'f32':>8} | {'pyvrp wall':>10} {'RSS MB':>7} "
        f"{'distance':>12} | {'ratio':>6} | {'bound':>12} {'aco/bd':>6} | load"
    )
    print(
        f"load: 1-minute load average before the row's first run - after its last; {cores()} cores"
    )
    print(header)
    print("-" * len(header), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for m in (int(s) for s in args.sizes.split(",")):
            n = max(1, m // 100)
            limit = args.time_limit or (60.0 if m >= 20000 else 20.0)
            problem = random_scenario(n, m, 1000.0, 1000.0, args.seed)
            inst = Path(tmp) / f"{m}.json"
            plan_path = Path(tmp) / f"{m}.plan.json"
            write_instance(problem, inst)
            before = load_average()
            build_s, bound = build(problem)
            cmd = [sys.executable, "-m", "mrta", "solve", str(inst), "--seed", str(args.seed)]
            cmd += ["--time-limit", str(limit), "--out", str(plan_path)]
            _, wall, rss = run_measured(cmd, env)
            data = json.loads(plan_path.read_text(encoding="utf-8"))
            routes = read_plan(plan_path).to_indices(problem)
            dist = float(data["total_distance"])
            f32 = dist / exact_distance(problem, routes) - 1.0
            cells = (
                f"{m:>6} {n:>6} {limit:>5g} {build_s:>7.2f} | {wall:>8.1f} {rss:>7.0f} "
                f"{data['num_iterations']:>6} {dist:>12.0f} {f32:>8.1e} | "
            )
            tail = f" | {bound:>12.0f} {dist / bound:>6.3f}"
            if args.no_pyvrp or m > args.pyvrp_max_tasks:
                load = Load(before, load_average(), cores())
                print(cells + f"{'-':>10} {'-':>7} {'-':>12} | {'-':>6}" + tail + f" | {load}")
                continue
            py = [sys.executable, PEERS, "pyvrp", str(inst), "--time-limit", str(limit)]
            text, pwall, prss = run_measured([*py, "--seed", str(args.seed)], env)
            load = Load(before, load_average(), cores())
            peer = json.loads(text)
            proutes = peer["routes"]
            pdist = exact_distance(problem, proutes) if proutes is not None else math.inf
            ratio = dist / pdist if 0 < pdist < math.inf else math.nan
            pcells = f"{pwall:>10.1f} {prss:>7.0f} {pdist:>12.0f} | {ratio:>6.3f}"
            note = "" if proutes is not None else f" | PyVRP: no plan ({peer['detail']})"
            print(cells + pcells + tail + f" | {load}" + note, flush=True)


if __name__ == "__main__":
    main()
