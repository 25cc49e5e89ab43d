"""Today's model (capacity 1, open routes) on the stop engine and on the classic colony.

Why ``aco`` keeps its giant-tour path for capacity-1 problems: on the same
instances and time limit, the table compares the classic colony (moves
priced on ``S``, ``T``, ``L``) with the route-search engine over stops (the
same problem as pairs of stops, ``D`` built with ``stops=True``), both as a
gap to the MILP optimum. Run::

    PYTHONPATH=src python benchmarks/engine_classic.py [--seeds 3] [--time-limit 2]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.objectives import evaluator_for
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import engine


def _paper(seed: int) -> Problem:
    return paper_scenario(20, seed=seed)


def _random(seed: int) -> Problem:
    return random_scenario(10, 100, 100, 100, seed=seed)


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=2.0)
    args = ap.parse_args()
    engine.warm_up()
    cases: list[tuple[str, Callable[[int], Problem]]] = [
        ("paper_scenario(20, s)", _paper),
        ("random_scenario(10,100,100,100,s)", _random),
    ]
    print(f"load average {os.getloadavg()[0]:.2f}, {args.time_limit:g} s per solve")
    print("| instance | seed | optimum | classic aco gap | engine gap | engine iterations |")
    print("|---|---|---|---|---|---|")
    for name, make in cases:
        for seed in range(args.seeds):
            prob = make(seed)
            opt = solve(prob, "milp", time_limit=60).evaluation.total_distance
            aco = solve(prob, "aco", seed=seed, time_limit=args.time_limit)
            costs = euclidean_costs(prob, stops=True)
            data = engine.stop_data(evaluator_for(prob, costs))
            t0 = time.perf_counter()
            res = engine.search(data, args.time_limit, seed, minimise_robots=False)
            assert time.perf_counter() - t0 < args.time_limit + 1.0
            gap_aco = 100 * (aco.evaluation.total_distance / opt - 1)
            gap_eng = 100 * (res.distance / opt - 1)
            print(
                f"| {name} | {seed} | {opt:.2f} | {gap_aco:.3f} % | {gap_eng:.3f} % "
                f"| {res.num_iterations} |"
            )


if __name__ == "__main__":
    main()
