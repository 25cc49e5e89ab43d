"""Today's model (capacity 1, open routes) on the stop engine and on the classic colony.

Why ``aco`` keeps its own paths for capacity-1 problems: on the same
instances and time limit, the tables compare the classic colony (moves
priced on ``S``, ``T``, ``L``: the giant-tour search for distance, the timed
search of :mod:`mrta.solvers.route_search` for makespan and delivery) with
the route-search engine over stops (the same problem as pairs of stops,
``D`` built with ``stops=True``).

- ``distance``: both as a gap to the MILP optimum (paper scenario, 20 tasks;
  10 robots x 100 tasks);
- ``makespan``, ``delivery`` (``--objectives``): the cases of
  ``benchmarks/objectives.py``; small (paper 5 and 10 tasks, fleet 4 x 9,
  ``--small-time`` each) as hits of the ``milp`` optimum, large (10 x 100,
  20 x 500, ``--large-time`` each) as the engine's value over the timed
  path's (above 1: the engine is worse).

Run::

    PYTHONPATH=src python benchmarks/engine_classic.py [--seeds 3] [--time-limit 2]
    PYTHONPATH=src python benchmarks/engine_classic.py --objectives makespan delivery \\
        --seeds 10 --large-seeds 1
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from objectives import HIT, LARGE, SMALL

from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.objectives import evaluator_for
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import engine
from mrta.solvers.base import Budget


def _paper(seed: int) -> Problem:
    return paper_scenario(20, seed=seed)


def _random(seed: int) -> Problem:
    return random_scenario(10, 100, 100, 100, seed=seed)


def _load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def engine_value(problem: Problem, objective: str, seconds: float, seed: int) -> float:
    """The engine's plan of the capacity-1 ``problem`` for ``objective``: its value."""
    ev = evaluator_for(problem, euclidean_costs(problem, stops=True), objective)
    out = engine.solve_full(
        "aco", ev, seed, Budget(seconds), params=engine.EngineParams(colony=True)
    )
    return float(out.cost)  # the evaluator's value of the stops (a capacity-1 plan: no stops)


def distance_block(seeds: int, seconds: float) -> None:
    """Gap to the MILP optimum of the distance objective."""
    cases: list[tuple[str, Callable[[int], Problem]]] = [
        ("paper_scenario(20, s)", _paper),
        ("random_scenario(10,100,100,100,s)", _random),
    ]
    print(f"distance, {seconds:g} s per solve, {_load()}")
    print("| instance | seed | optimum | classic aco gap | engine gap | engine iterations |")
    print("|---|---|---|---|---|---|")
    for name, make in cases:
        for seed in range(seeds):
            prob = make(seed)
            opt = solve(prob, "milp", time_limit=60).evaluation.total_distance
            aco = solve(prob, "aco", seed=seed, time_limit=seconds)
            costs = euclidean_costs(prob, stops=True)
            data = engine.stop_data(evaluator_for(prob, costs))
            t0 = time.perf_counter()
            res = engine.search(data, seconds, seed, minimise_robots=False)
            assert time.perf_counter() - t0 < seconds + 1.0
            gap_aco = 100 * (aco.evaluation.total_distance / opt - 1)
            gap_eng = 100 * (res.distance / opt - 1)
            print(
                f"| {name} | {seed} | {opt:.2f} | {gap_aco:.3f} % | {gap_eng:.3f} % "
                f"| {res.num_iterations} |"
            )


def small_block(objectives: list[str], seeds: int, seconds: float, milp_time: float) -> None:
    """Hits of the milp optimum: the timed path and the engine, ``seconds`` each."""
    print(f"\nsmall, {seeds} seeds, {seconds:g} s each, milp {milp_time:g} s, {_load()}")
    print("| set | objective | proven | timed hits | timed mean gap | engine hits | "
          "engine mean gap | load |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name, make in SMALL.items():
        for objective in objectives:
            proven = 0
            gaps: dict[str, list[float]] = {"timed": [], "engine": []}
            for seed in range(seeds):
                prob = make(seed)
                opt = solve(prob, "milp", objective=objective, time_limit=milp_time)
                proven += opt.status == "optimal"
                timed = solve(prob, "aco", objective=objective, time_limit=seconds, seed=seed)
                eng = engine_value(prob, objective, seconds, seed)
                gaps["timed"].append(timed.value / opt.value - 1)
                gaps["engine"].append(eng / opt.value - 1)
            cells = [
                f"{sum(g <= HIT for g in gaps[k])}/{seeds} | {100 * sum(gaps[k]) / seeds:.2f} %"
                for k in ("timed", "engine")
            ]
            print(f"| {name} | {objective} | {proven}/{seeds} | {cells[0]} | {cells[1]} "
                  f"| {_load()} |", flush=True)  # fmt: skip


def large_block(objectives: list[str], seeds: int, seconds: float) -> None:
    """The engine's value over the timed path's, ``seconds`` each."""
    print(f"\nlarge, {seeds} seed(s), {seconds:g} s each")
    print("| case | seed | objective | timed | engine | engine / timed | load |")
    print("|---|---|---|---|---|---|---|")
    for name, make in LARGE.items():
        for seed in range(seeds):
            prob = make(seed)
            costs = euclidean_costs(prob)
            for objective in objectives:
                timed = solve(
                    prob, "aco", objective=objective, time_limit=seconds, seed=seed, costs=costs
                ).value
                eng = engine_value(prob, objective, seconds, seed)
                print(f"| {name} | {seed} | {objective} | {timed:.1f} | {eng:.1f} "
                      f"| {eng / timed:.4f} | {_load()} |", flush=True)  # fmt: skip


def main() -> None:
    """Print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=2.0, help="distance, per solve")
    ap.add_argument("--objectives", nargs="+", default=["distance"],
                    choices=["distance", "makespan", "delivery"])  # fmt: skip
    ap.add_argument("--blocks", default="small,large", help="time objectives: small,large")
    ap.add_argument("--large-seeds", type=int, default=1)
    ap.add_argument("--small-time", type=float, default=1.0)
    ap.add_argument("--large-time", type=float, default=10.0)
    ap.add_argument("--milp-time", type=float, default=60.0)
    args = ap.parse_args()
    engine.warm_up()
    solve(paper_scenario(5, 0), "aco", objective="makespan", time_limit=0.2)  # load the kernels
    if "distance" in args.objectives:
        distance_block(args.seeds, args.time_limit)
    timed = [o for o in args.objectives if o != "distance"]
    blocks = set(args.blocks.split(","))
    if timed and "small" in blocks:
        small_block(timed, args.seeds, args.small_time, args.milp_time)
    if timed and "large" in blocks:
        large_block(timed, args.large_seeds, args.large_time)


if __name__ == "__main__":
    main()
