"""Compile cost and speed of the ``aco`` kernels (numba) against plain Python.

Each figure comes from a fresh Python process:

- *compile*: ``aco.warm_up()`` with an empty numba cache (``NUMBA_CACHE_DIR``
  pointed at a new temporary folder): what a fresh machine or CI pays once;
- *cache load*: the same again with that cache now filled: what every later
  process pays once, before its first solve's clock starts;
- *local search*: one local search from a random plan, compiled versus the
  same code run as plain Python (``NUMBA_DISABLE_JIT=1``); numpy cannot
  vectorise it, since every move changes what the next one sees;
- *time limits*: the solver's own wall time (``Result.runtime_s``) for short
  limits on small to large instances (the issue asks for the limit held
  within 10 % or 0.05 s);
- *stop request*: how long a solve of 500 tasks runs on after
  ``Budget.request_stop()`` (what Ctrl-C calls), asked 0.3 s into the solve.

Timings are wall-clock seconds on whatever shares the CPU; the script prints
medians of ``--repeat`` processes.

Usage::

    python benchmarks/aco_speed.py
    python benchmarks/aco_speed.py --tasks 200 --repeat 5
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")

WARM = """
import time
t = time.perf_counter()
from mrta.solvers import aco
t_import = time.perf_counter() - t
print(t_import, aco.warm_up())
"""

SEARCH = """
import sys, time
import numpy as np
from mrta.costs import euclidean_costs
from mrta.generate import random_scenario
from mrta.solvers import local_search as ls
n, m = int(sys.argv[1]), int(sys.argv[2])
costs = euclidean_costs(random_scenario(n, m, 100, 100, 0))
C, _ = ls.giant_costs(costs)
cand_out, cand_in = ls.candidate_lists(C, m, 10)
def run():
    st = ls.TourState(C, m)
    rng = np.random.default_rng(0)
    counts = np.full(n, m // n, dtype=np.int64)
    counts[0] += m - counts.sum()
    st.set_order(rng.permutation(m).astype(np.int64), counts)
    st.push(np.arange(m + n))
    t = time.perf_counter()
    _, moves, _ = ls.local_search(C, m, cand_out, cand_in, 8, st.tour, st.pos, st.route,
                                  st.F, st.R, st.A, st.queue, st.inq, st.qs, 10**12)
    return time.perf_counter() - t, moves, st.cost()
run()  # compile or load outside the timing
print(*run())
"""


def _python(code: str, env: dict[str, str], *args: str) -> list[float]:
    out = subprocess.run(
        [sys.executable, "-c", code, *args],
        env={**os.environ, "PYTHONPATH": SRC, **env},
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return [float(x) for x in out.split()]


LIMITS = """
import sys
from mrta.costs import euclidean_costs
from mrta.generate import random_scenario
from mrta.result import solve
from mrta.solvers.aco import warm_up
warm_up()
for size in sys.argv[1].split(","):
    n, m = (int(x) for x in size.split("x"))
    problem = random_scenario(n, m, 100, 100, 0)
    costs = euclidean_costs(problem)
    for limit in (0.05, 0.1, 1.0):
        r = solve(problem, "aco", seed=0, time_limit=limit, costs=costs, params={"patience": 0})
        print(n, m, limit, r.runtime_s)
"""

STOP = """
import threading
from mrta.costs import euclidean_costs
from mrta.generate import random_scenario
from mrta.solvers import Budget
from mrta.solvers.aco import ACO, ACOParams
solver = ACO()
costs = euclidean_costs(random_scenario(20, 500, 100, 100, 1))
budget = Budget(None)
timer = threading.Timer(0.3, budget.request_stop)
timer.start()
out = solver.solve(costs, ACOParams(iterations=100000, patience=0), 0, budget)
timer.join()
assert out.status == "interrupted", out.status
print(budget.elapsed() - 0.3)
"""


def main() -> None:
    """Print compile, cache-load and local-search timings."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=100, help="tasks of the local-search instance")
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3, help="processes per figure")
    ap.add_argument(
        "--sizes", default="3x20,10x100,50x1000,100x2000", help="ROBOTSxTASKS for the limits"
    )
    args = ap.parse_args()
    compile_s, load_s, import_s = [], [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as cache:
            env = {"NUMBA_CACHE_DIR": cache}
            t_import, t_compile = _python(WARM, env)
            compile_s.append(t_compile)
            import_s.append(t_import)
            load_s.append(_python(WARM, env)[1])
    print(f"{'figure':<52} {'median (s)':>10} {'min-max (s)':>14}")
    print("-" * 78)
    for name, xs in (
        ("import mrta.solvers.aco", import_s),
        ("warm_up, empty cache (compile)", compile_s),
        ("warm_up, filled cache (load)", load_s),
    ):
        print(f"{name:<52} {statistics.median(xs):>10.3f} {min(xs):>6.3f}-{max(xs):<7.3f}")
    jit, py = [], []
    moves = cost = 0.0
    for _ in range(args.repeat):
        t, moves, cost = _python(SEARCH, {}, str(args.robots), str(args.tasks))
        jit.append(t)
        t_py, moves_py, cost_py = _python(
            SEARCH, {"NUMBA_DISABLE_JIT": "1"}, str(args.robots), str(args.tasks)
        )
        py.append(t_py)
        assert (moves_py, round(cost_py, 6)) == (moves, round(cost, 6)), "same search expected"
    label = f"local search, {args.tasks} tasks ({int(moves)} moves)"
    print(f"{label + ', compiled':<52} {statistics.median(jit):>10.4f}")
    print(f"{label + ', plain Python':<52} {statistics.median(py):>10.4f}")
    print(f"{'speed-up':<52} {statistics.median(py) / statistics.median(jit):>9.0f}x")
    print()
    print(f"{'robots':>6} {'tasks':>6} {'limit (s)':>9} {'runtime (s)':>11} {'over (s)':>9}")
    out = _python(LIMITS, {}, args.sizes)
    for k in range(0, len(out), 4):
        n, m, limit, runtime = out[k : k + 4]
        print(f"{n:>6.0f} {m:>6.0f} {limit:>9g} {runtime:>11.3f} {runtime - limit:>9.3f}")
    print()
    late = [_python(STOP, {})[0] for _ in range(args.repeat)]
    print(
        f"stop request 0.3 s into a 20 x 500 solve: it ends {statistics.median(late):.3f} s "
        f"later (median of {args.repeat}; max {max(late):.3f} s)"
    )


if __name__ == "__main__":
    main()
