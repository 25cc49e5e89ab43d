"""Solution quality of ``aco`` (and OR-Tools) against the MILP's optimum or bound.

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
optimum), the median wall time of a solve, and whether the floor is met.

The references come from the exact ``milp`` solver, run by this script with
``--milp-time`` seconds per instance. They are expensive (minutes at 1000
tasks), so the script caches them in ``benchmarks/quality_reference.json``
(keyed by instance name; ``--refresh`` recomputes them). With OR-Tools
installed (``pip install ortools``) it adds OR-Tools' routing solver with
guided local search at the same budget: one vehicle per robot starting at its
start, open routes ending at a dummy depot with cost 0, arc cost into a task
``T`` (or ``S``) plus its loaded leg ``L``, scaled to integer millimetres.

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
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import get_solver

CACHE = Path(__file__).with_name("quality_reference.json")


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


# -- OR-Tools ------------------------------------------------------------------


def have_ortools() -> bool:
    """True if OR-Tools can be imported."""
    try:
        import ortools.constraint_solver.pywrapcp  # noqa: F401
    except ImportError:
        return False
    return True


def ortools_routes(costs: CostMatrices, time_limit: float) -> list[list[int]] | None:
    """OR-Tools routing with guided local search for ``time_limit`` s; None if absent."""
    if not have_ortools():
        return None
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n, m = costs.num_robots, costs.num_tasks
    S, T, L = np.asarray(costs.S), np.asarray(costs.T), np.asarray(costs.L)
    # nodes 0..m-1 tasks, m..m+n-1 robot starts, m+n the free end of every route
    N = m + n + 1
    M = np.zeros((N, N))
    M[:m, :m] = T + L[None, :]
    M[m : m + n, :m] = S + L[None, :]
    M[:, m + n] = 0.0
    big = 10**12
    Mi = np.where(np.isfinite(M), np.round(M * 1000.0), big).astype(np.int64)
    manager = pywrapcp.RoutingIndexManager(N, n, [m + i for i in range(n)], [m + n] * n)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(Mi.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    prm = pywrapcp.DefaultRoutingSearchParameters()
    prm.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    prm.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    prm.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    sol = routing.SolveWithParameters(prm)
    if sol is None:
        return None
    routes = []
    for v in range(n):
        idx = sol.Value(routing.NextVar(routing.Start(v)))
        route = []
        while not routing.IsEnd(idx):
            route.append(manager.IndexToNode(idx))
            idx = sol.Value(routing.NextVar(idx))
        routes.append(route)
    return routes


def run_solver(
    name: str, problem: Problem, budget: float, seed: int, params: dict[str, str] | None = None
) -> tuple[float, float]:
    """Cost and wall time of one solve of ``problem`` by ``name`` (with ``params``)."""
    if name == "ortools":
        costs = euclidean_costs(problem)
        t = time.perf_counter()
        routes = ortools_routes(costs, budget)
        wall = time.perf_counter() - t
        return (costs.total_cost(routes) if routes is not None else math.inf), wall
    t = time.perf_counter()
    r = solve(problem, name, seed=seed, time_limit=budget, params=params)
    return r.cost, time.perf_counter() - t


# -- main --------------------------------------------------------------------


def main() -> None:
    """Print the quality table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", default="paper,100,500", help="comma-separated: paper,100,500,1000")
    ap.add_argument(
        "--solvers", default="aco,ortools", help="comma-separated registry names and/or ortools"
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
    if ("ortools", "ortools", {}) in solvers and not have_ortools():
        print("OR-Tools is not installed: its lines are left out")
        solvers.remove(("ortools", "ortools", {}))
    cache: dict[str, dict[str, float | str]] = {}
    if CACHE.exists() and not args.refresh:
        cache = json.loads(CACHE.read_text(encoding="utf-8"))
    for _, name, _ in solvers:  # load compiled code before any clock starts
        if name != "ortools":
            get_solver(name)
    w = max(9, *(len(label) for label, _, _ in solvers))
    header = (
        f"{'row':<5} {'solver':<{w}} {'budget':>7} {'runs':>4} {'mean gap':>9} {'max gap':>8} "
        f"{'hits':>7} {'median s':>8} {'max s':>7}  {'vs':<8} floor"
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
            gaps, walls, hits = [], [], 0
            for k, (problem, ref) in enumerate(zip(problems, refs, strict=True)):
                seed = first + k  # the solver's seed
                cost, wall = run_solver(name, problem, row.budget, seed, params)
                base = float(ref["cost"] if ref["status"] == "optimal" else ref["lower_bound"])
                gaps.append((cost - base) / base)
                walls.append(wall)
                if args.verbose:
                    print(
                        f"  {problem.name} {label}: cost {cost:.3f} gap {100 * gaps[-1]:.4f}% "
                        f"wall {wall:.3f} s",
                        flush=True,
                    )
                if ref["status"] == "optimal" and cost <= float(ref["cost"]) * (1 + 1e-9):
                    hits += 1
            ok = row.check(gaps, hits, len(gaps))
            print(
                f"{row.name:<5} {label:<{w}} {row.budget:>6g}s {len(gaps):>4} "
                f"{100 * statistics.mean(gaps):>8.3f}% {100 * max(gaps):>7.3f}% "
                f"{hits:>3}/{len(gaps):<3} {statistics.median(walls):>8.3f} {max(walls):>7.3f}  "
                f"{vs:<8} "
                f"{row.floor}: {'met' if ok else 'NOT met'}",
                flush=True,
            )


if __name__ == "__main__":
    main()
