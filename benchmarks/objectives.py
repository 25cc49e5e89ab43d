"""Time objectives: gaps and times of ``aco`` and OR-Tools against the ``milp`` optimum or a bound.

Small block (``--blocks small``): the paper scenario at 5 and 10 tasks and
the heterogeneous fleet (``fleet_scenario``: 4 robots of different speeds and
skills, 9 tasks with service times), ``--seeds`` instances each, objectives
``makespan`` and ``delivery``. ``milp`` runs with ``--milp-time`` (60 s) and
must prove the optimum; ``aco`` and OR-Tools (``peers.py``, in the same
run, with the same wall-clock budget including model building) get
``--small-time`` (1 s) each. The table counts proven optima and hits (value
within 1e-6 of the optimum) and gives mean and worst gaps.

Large block (``--blocks large``): ``random_scenario`` with 10 robots x 100
tasks and 20 x 500 in 100 x 100 m (0.22 m/s, no service times), objectives
``makespan`` and ``delivery``; ``aco`` and OR-Tools get ``--large-time``
(10 s), OR-Tools also ``--long-time`` (60 s) with ``--long``. Lower bounds:
for makespan the least total distance (proven by ``milp``; its lower bound
if the time runs out) over (robots x speed); for delivery
:func:`mrta.solvers.milp_fleet.simple_bound` (every task delivered no
earlier than the quickest robot can do it alone: weak).

Pareto block (``--blocks pareto``): exact fronts of distance vs makespan
and distance vs delivery on the small sets: points, time, and what the far
end of the front costs and saves against the distance-optimal end.

Each line ends with the 1-minute load average before its first solve and
after its last, marked "loaded" when above the core count (such figures do
not go into the README).

Usage::

    python benchmarks/objectives.py                        # both blocks
    python benchmarks/objectives.py --blocks small --seeds 10
    python benchmarks/objectives.py --blocks large --long
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from peers import Load, cores, have_ortools, load_average, ortools_solve

import mrta
from mrta.costs import euclidean_costs
from mrta.generate import fleet_scenario, paper_scenario, random_scenario
from mrta.objectives import evaluator_for
from mrta.problem import Problem
from mrta.solvers.milp_fleet import simple_bound

OBJECTIVES = ("makespan", "delivery")
SMALL: dict[str, Callable[[int], Problem]] = {
    "paper-5": lambda s: paper_scenario(5, s),
    "paper-10": lambda s: paper_scenario(10, s),
    "fleet-4x9": lambda s: fleet_scenario(4, 9, s),
}
LARGE: dict[str, Callable[[int], Problem]] = {
    "10x100": lambda s: random_scenario(10, 100, 100.0, 100.0, s),
    "20x500": lambda s: random_scenario(20, 500, 100.0, 100.0, s),
}
HIT = 1e-6


def _gap(value: float, best: float) -> float:
    return value / best - 1.0 if best > 0 else 0.0


def small_block(seeds: int, milp_time: float, small_time: float) -> None:
    """Print the table of the small instances."""
    print(
        f"small instances, {seeds} seeds: milp {milp_time:g} s vs aco {small_time:g} s "
        f"vs OR-Tools {small_time:g} s"
    )
    head = (
        f"{'set':<10} {'objective':<9} {'milp proven':>11} {'milp med (s)':>12} "
        f"{'milp max (s)':>12} {'aco hits':>8} {'aco mean':>8} {'aco max':>8} "
        f"{'ort hits':>8} {'ort mean':>8} {'ort max':>8}  load"
    )
    print(head)
    print("-" * len(head))
    for name, make in SMALL.items():
        for objective in OBJECTIVES:
            proven, times = 0, []
            gaps: dict[str, list[float]] = {"aco": [], "ortools": []}
            before = load_average()
            for seed in range(seeds):
                problem = make(seed)
                ev = evaluator_for(problem, euclidean_costs(problem), objective)
                t = time.perf_counter()
                opt = mrta.solve(problem, "milp", objective=objective, time_limit=milp_time)
                times.append(time.perf_counter() - t)
                proven += opt.status == "optimal"
                aco = mrta.solve(
                    problem, "aco", objective=objective, time_limit=small_time, seed=seed
                )
                gaps["aco"].append(_gap(aco.value, opt.value))
                if have_ortools():
                    gaps["ortools"].append(_gap(ortools_solve(ev, small_time).value, opt.value))
            cells = []
            for key in ("aco", "ortools"):
                g = gaps[key]
                if g:
                    hits = sum(x <= HIT for x in g)
                    cells.append(
                        f"{hits:>5}/{len(g):<2} {100 * statistics.mean(g):>7.2f}% "
                        f"{100 * max(g):>7.2f}%"
                    )
                else:
                    cells.append(f"{'-':>8} {'-':>8} {'-':>8}")
            load = Load(before, load_average(), cores())
            print(
                f"{name:<10} {objective:<9} {proven:>8}/{seeds:<2} "
                f"{statistics.median(times):>12.2f} {max(times):>12.2f} {cells[0]} {cells[1]}"
                f"  {load}",
                flush=True,
            )


def large_block(seeds: int, large_time: float, long_time: float | None, bound_time: float) -> None:
    """Print the table of the large instances."""
    cols = [f"aco {large_time:g}s", f"ort {large_time:g}s"]
    if long_time is not None:
        cols.append(f"ort {long_time:g}s")
    print(f"\nlarge instances in 100 x 100 m, {seeds} seed(s): value and ratio to the lower bound")
    head = f"{'case':<8} {'seed':>4} {'objective':<9} {'bound':>9} " + " ".join(
        f"{c:>10} {'x bound':>7}" for c in cols
    )
    head += "  load (solves)"
    print(head)
    print("-" * len(head))
    for name, make in LARGE.items():
        for seed in range(seeds):
            problem = make(seed)
            costs = euclidean_costs(problem)
            dist = mrta.solve(problem, "milp", time_limit=bound_time, costs=costs)
            least = dist.cost if dist.status == "optimal" else float(dist.lower_bound or 0.0)
            speed = float(problem.robots[0].speed)
            for objective in OBJECTIVES:
                ev = evaluator_for(problem, costs, objective)
                bound = simple_bound(ev)
                if objective == "makespan":
                    bound = max(bound, least / (problem.num_robots * speed))
                before = load_average()
                values = [
                    mrta.solve(
                        problem,
                        "aco",
                        objective=objective,
                        time_limit=large_time,
                        seed=seed,
                        costs=costs,
                    ).value
                ]
                if have_ortools():
                    values.append(ortools_solve(ev, large_time).value)
                    if long_time is not None:
                        values.append(ortools_solve(ev, long_time).value)
                load = Load(before, load_average(), cores())
                cells = " ".join(f"{v:>10.1f} {v / bound:>7.3f}" for v in values)
                print(
                    f"{name:<8} {seed:>4} {objective:<9} {bound:>9.1f} {cells}  {load}",
                    flush=True,
                )


def pareto_block(seeds: int, time_limit: float) -> None:
    """Print the size and time of exact distance-makespan fronts (``mrta pareto``)."""
    from mrta.pareto import pareto_front

    print(f"\nexact fronts (milp, epsilon constraints, {time_limit:g} s each), {seeds} seeds")
    head = (
        f"{'set':<10} {'pair':<18} {'points med':>10} {'min-max':>8} {'complete':>8} "
        f"{'time med (s)':>12} {'max (s)':>8} {'first +%':>9} {'second -%':>9}"
    )
    print(head)
    print("-" * len(head))
    for name, make in SMALL.items():
        for pair in (("distance", "makespan"), ("distance", "delivery")):
            sizes, times, complete, more, less = [], [], 0, [], []
            for seed in range(seeds):
                front = pareto_front(make(seed), pair, time_limit=time_limit)
                sizes.append(len(front.points))
                times.append(front.runtime_s)
                complete += front.complete
                first, last = front.points[0].values, front.points[-1].values
                more.append(last[0] / first[0] - 1.0)
                less.append(1.0 - last[1] / first[1])
            print(
                f"{name:<10} {','.join(pair):<18} {statistics.median(sizes):>10g} "
                f"{min(sizes):>3}-{max(sizes):<4} {complete:>5}/{seeds:<2} "
                f"{statistics.median(times):>12.1f} {max(times):>8.1f} "
                f"{100 * statistics.mean(more):>8.1f}% {100 * statistics.mean(less):>8.1f}%"
            )


def main() -> None:
    """Print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", default="small,large", help="comma-separated: small,large,pareto")
    ap.add_argument("--pareto-seeds", type=int, default=5, help="instances per set, pareto")
    ap.add_argument("--seeds", type=int, default=10, help="small instances per set (default 10)")
    ap.add_argument("--large-seeds", type=int, default=1, help="large instances per size")
    ap.add_argument("--milp-time", type=float, default=60.0)
    ap.add_argument("--small-time", type=float, default=1.0, help="aco and OR-Tools, small")
    ap.add_argument("--large-time", type=float, default=10.0, help="aco and OR-Tools, large")
    ap.add_argument("--long", action="store_true", help="also OR-Tools with --long-time")
    ap.add_argument("--long-time", type=float, default=60.0)
    ap.add_argument("--bound-time", type=float, default=120.0, help="milp for least distance")
    args = ap.parse_args()
    blocks = set(args.blocks.split(","))
    if not have_ortools():
        print("OR-Tools is not installed (pip install ortools): its columns stay empty")
    mrta.solve(paper_scenario(5, 0), "aco", objective="makespan", time_limit=0.2)  # compile
    if "small" in blocks:
        small_block(args.seeds, args.milp_time, args.small_time)
    if "pareto" in blocks:
        pareto_block(args.pareto_seeds, args.milp_time)
    if "large" in blocks:
        large_block(
            args.large_seeds,
            args.large_time,
            args.long_time if args.long else None,
            args.bound_time,
        )


if __name__ == "__main__":
    main()
