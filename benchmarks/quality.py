"""Solution quality of ``aco`` (and OR-Tools, PyVRP) against the MILP's optimum or bound.

One row per line of the table in issue 4 (instances as ``mrta generate``
makes them):

========  =========================================  ======  ================================
row       instances                                  budget  floor
========  =========================================  ======  ================================
paper     paper scenario, 5 / 10 / 20 tasks x seeds  0.1 s   the optimum on >= 29 of 30
100       ``random_scenario(10, 100, 100, 100, s)``  2 s     mean gap <= 0.1 %
500       ``random_scenario(20, 500, 100, 100, s)``  10 s    gap <= 0.5 %
1000      ``random_scenario(50, 1000, 100, 100, s)`` 60 s    <= 1.0 % above the MILP's bound
========  =========================================  ======  ================================

For each row and solver it prints the budget, runs, the mean and max gap
``(cost - reference) / reference`` (the reference is the proven optimum, or
the MILP's lower bound where it proved none), hits (runs that found a proven
optimum), the median wall time of a solve, the load average (before the
row's first run - after its last; "loaded" when above the core count: such
a figure does not go into the README) and whether the floor is met.

The references come from the exact ``milp`` solver, run by this script with
``--milp-time`` seconds per instance. They are expensive (minutes at 1000
tasks), so the script caches them in ``benchmarks/quality_reference.json``
(keyed by instance name; ``--refresh`` recomputes them). The peers
``ortools`` and ``pyvrp`` (``pip install ".[peers]"``) are those of
``benchmarks/peers.py``, in the same run, with the same wall-clock budget
as ``aco`` (building the cost matrices and their models included): OR-Tools'
guided local search from the better first solution of parallel cheapest
insertion and path cheapest arc, PyVRP's default ``solve``.

Timings are wall-clock seconds on whatever shares the CPU; read them as
noisy, which is why the table shows medians.

Usage::

    python benchmarks/quality.py                      # rows paper,100,500
    python benchmarks/quality.py --rows 1000          # the 60 s row (minutes)
    python benchmarks/quality.py --rows paper --solvers aco,aco-paper
    python benchmarks/quality.py --seeds 100=10 --seeds 500=5
    python benchmarks/quality.py --rows 500 --solvers aco --variant stall=1000000
    python benchmarks/quality.py --first-seed 10 --seeds paper=50   # unseen instances
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from peers import (
    Load,
    cores,
    have_ortools,
    have_pyvrp,
    load_average,
    ortools_solve,
    pyvrp_solve,
    worst,
)

from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.objectives import CostEvaluator
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import get_solver, warm

CACHE = Path(__file__).with_name("quality_reference.json")
#: Peers (``peers.py``) the table can add beside the registry's solvers.
PEERS = {"ortools": have_ortools, "pyvrp": have_pyvrp}


@dataclass(frozen=True)
class Row:
    """One line of the issue's table."""

    name: str
    budget: float
    seeds: int
    instances: Callable[[range], list[Problem]]
    floor: str
    #: ``check(gaps, hits, runs)`` -> floor met?
    check: Callable[[list[float], int, int], bool]


def _paper(seeds: range) -> list[Problem]:
    return [paper_scenario(m, s) for m in (5, 10, 20) for s in seeds]


def _random(n: int, m: int) -> Callable[[range], list[Problem]]:
    return lambda seeds: [random_scenario(n, m, 100, 100, s) for s in seeds]


ROWS = {
    "paper": Row("paper", 0.1, 10, _paper, "optimum on >= 29/30", lambda g, h, r: h >= r - r // 30),
    "100": Row(
        "100", 2.0, 10, _random(10, 100), "mean gap <= 0.1%", lambda g, h, r: np.mean(g) <= 1e-3
    ),
    "500": Row("500", 10.0, 3, _random(20, 500), "gap <= 0.5%", lambda g, h, r: max(g) <= 5e-3),
    "1000": Row(
        "1000", 60.0, 1, _random(50, 1000), "<= 1.0% above bound", lambda g, h, r: max(g) <= 1e-2
    ),
}


# -- references ----------------------------------------------------------------


def reference(problem: Problem, milp_time: float, cache: dict[str, dict[str, float | str]]) -> dict:
    """Optimum (or best plan and lower bound) of ``problem`` from ``milp``, cached."""
    entry = cache.get(problem.name)
    if entry is not None:
        return entry
    t = time.perf_counter()
    r = solve(problem, "milp", seed=0, time_limit=milp_time)
    entry = {
        "cost": r.cost,
        "lower_bound": r.lower_bound if r.lower_bound is not None else -math.inf,
        "status": r.status,
        "milp_time_limit_s": milp_time,
        "milp_wall_s": round(time.perf_counter() - t, 2),
    }
    cache[problem.name] = entry
    CACHE.write_text(json.dumps(cache, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return entry


def run_solver(
    name: str, problem: Problem, budget: float, seed: int, params: dict[str, str] | None = None
) -> tuple[float, float, Load]:
    """Cost, wall time and load of one solve of ``problem`` by ``name`` (with ``params``).

    ``ortools`` and ``pyvrp`` are the peers of ``peers.py``; their clock
    starts before the cost matrices are built, as ``mrta``'s does.
    """
    before = load_average()
    t = time.perf_counter()
    if name in PEERS:
        costs = euclidean_costs(problem)
        if name == "ortools":
            found = ortools_solve(CostEvaluator(costs, "distance"), budget, started=t)
        else:
            found = pyvrp_solve(costs, budget, seed=seed, started=t)
        return found.value, found.wall_s, Load(before, found.load.after, found.load.cores)
    r = solve(problem, name, seed=seed, time_limit=budget, params=params)
    wall = time.perf_counter() - t
    return r.cost, wall, Load(before, load_average(), cores())


# -- main --------------------------------------------------------------------


def main() -> None:
    """Print the quality table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", default="paper,100,500", help="comma-separated: paper,100,500,1000")
    ap.add_argument(
        "--solvers",
        default="aco,ortools,pyvrp",
        help="comma-separated registry names and/or the peers ortools, pyvrp",
    )
    ap.add_argument(
        "--seeds",
        action="append",
        default=[],
        metavar="ROW=N",
        help="instances (seeds) of a row; defaults paper=10, 100=10, 500=3, 1000=1",
    )
    ap.add_argument(
        "--milp-time", type=float, default=900.0, help="MILP time limit per reference (s)"
    )
    ap.add_argument(
        "--first-seed",
        type=int,
        default=0,
        help="instances use seeds from this one on (e.g. 10: instances not used for tuning)",
    )
    ap.add_argument("--refresh", action="store_true", help="recompute cached references")
    ap.add_argument("--verbose", action="store_true", help="print every run")
    ap.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME=VALUE[,NAME=VALUE]",
        help="also run aco with these parameters (repeatable; for ablations)",
    )
    args = ap.parse_args()
    rows = [ROWS[r] for r in args.rows.split(",")]
    seeds = {r.name: r.seeds for r in rows}
    for item in args.seeds:
        key, _, value = item.partition("=")
        seeds[key] = int(value)
    solvers: list[tuple[str, str, dict[str, str]]] = [(s, s, {}) for s in args.solvers.split(",")]
    for spec in args.variant:
        params = dict(item.split("=", 1) for item in spec.split(","))
        solvers.append((f"aco[{spec}]", "aco", params))
    for peer, have in PEERS.items():
        if (peer, peer, {}) in solvers and not have():
            print(f"{peer} is not installed: its lines are left out")
            solvers.remove((peer, peer, {}))
    cache: dict[str, dict[str, float | str]] = {}
    if CACHE.exists() and not args.refresh:
        cache = json.loads(CACHE.read_text(encoding="utf-8"))
    for _, name, _ in solvers:  # load compiled code before any clock starts
        if name not in PEERS:
            get_solver(name)
    warm.warm_up("distance")
    w = max(9, *(len(label) for label, _, _ in solvers))
    header = (
        f"{'row':<5} {'solver':<{w}} {'budget':>7} {'runs':>4} {'mean gap':>9} {'max gap':>8} "
        f"{'hits':>7} {'median s':>8} {'max s':>7}  {'vs':<8} {'load':<18} floor"
    )
    print(
        f"load: 1-minute load average before a line's first run - after its last; {cores()} cores"
    )
    print(header)
    print("-" * (len(header) + 26))
    for row in rows:
        first = args.first_seed
        problems = row.instances(range(first, first + seeds[row.name]))
        refs = [reference(p, args.milp_time, cache) for p in problems]
        proven = sum(r["status"] == "optimal" for r in refs)
        vs = "optimum" if proven == len(refs) else f"bound ({proven} opt)"
        for label, name, params in solvers:
            gaps, walls, loads, hits = [], [], [], 0
            for k, (problem, ref) in enumerate(zip(problems, refs, strict=True)):
                seed = first + k  # the solver's seed
                cost, wall, load = run_solver(name, problem, row.budget, seed, params)
                loads.append(load)
                base = float(ref["cost"] if ref["status"] == "optimal" else ref["lower_bound"])
                gaps.append((cost - base) / base)
                walls.append(wall)
                if args.verbose:
                    print(
                        f"  {problem.name} {label}: cost {cost:.3f} gap {100 * gaps[-1]:.4f}% "
                        f"wall {wall:.3f} s load {load}",
                        flush=True,
                    )
                if ref["status"] == "optimal" and cost <= float(ref["cost"]) * (1 + 1e-9):
                    hits += 1
            ok = row.check(gaps, hits, len(gaps))
            # A run without a plan (a peer out of time before its first solution) has an
            # infinite gap: the means are over the runs with a plan, and the line says how many.
            found = [g for g in gaps if math.isfinite(g)] or [math.inf]
            missing = len(gaps) - sum(math.isfinite(g) for g in gaps)
            print(
                f"{row.name:<5} {label:<{w}} {row.budget:>6g}s {len(gaps):>4} "
                f"{100 * statistics.mean(found):>8.3f}% {100 * max(found):>7.3f}% "
                f"{hits:>3}/{len(gaps):<3} {statistics.median(walls):>8.3f} {max(walls):>7.3f}  "
                f"{vs:<8} {worst(loads)!s:<18} "
                f"{row.floor}: {'met' if ok else 'NOT met'}"
                + (f"; {missing} run(s) without a plan" if missing else ""),
                flush=True,
            )


if __name__ == "__main__":
    main()
