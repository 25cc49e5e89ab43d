"""Speed of the compiled paper ACO against a straightforward numpy transcription.

Both run Algorithm 1 with the same ants x iterations on the same instances;
the reference vectorises what numpy vectorises naturally (the assignment
layer of one ant, the weights of one sequencing step) and loops over ants,
robots and steps in Python, as a direct reading of the paper would.

Usage::

    python benchmarks/aco_paper_speed.py            # 20, 100, 1000 tasks
    python benchmarks/aco_paper_speed.py --repeats 5 --sizes 20,100

Prints median wall times of several runs and their ratio, measured in one run.
The first compiled call (numba JIT, cached on disk afterwards) is timed apart.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.solvers.aco_paper import PaperACO, PaperACOParams
from mrta.solvers.base import Budget


def numpy_transcription(costs: CostMatrices, p: PaperACOParams, seed: int) -> float:
    """Algorithm 1 written directly with numpy; returns the best cost."""
    rng = np.random.default_rng(seed)
    S, T = costs.S, costs.T
    n, m = S.shape
    tau_a = np.full((m, n), p.tau0)
    tau_s = np.full((m, m), p.tau0)
    eta_a = 1.0 / (S.T + p.epsilon)
    eta_s = 1.0 / (T + p.epsilon)
    best = np.inf
    for _ in range(p.iterations):
        solutions = []
        for _ in range(p.ants):
            w = tau_a**p.alpha * eta_a**p.beta
            prob = w / w.sum(axis=1, keepdims=True)
            owner = (prob.cumsum(axis=1) < rng.random((m, 1))).sum(axis=1).clip(0, n - 1)
            routes = []
            for i in range(n):
                todo = list(np.flatnonzero(owner == i))
                if not todo:
                    routes.append([])
                    continue
                cur = todo.pop(int(np.argmin(S[i, todo])))
                route = [cur]
                while todo:
                    ws = tau_s[cur, todo] ** p.alpha * eta_s[cur, todo] ** p.beta
                    cur = todo.pop(int(rng.choice(len(todo), p=ws / ws.sum())))
                    route.append(cur)
                routes.append(route)
            cost = costs.total_cost(routes)
            best = min(best, cost)
            solutions.append((owner, routes, cost))
        tau_a *= 1 - p.rho
        tau_s *= 1 - p.rho
        for owner, routes, cost in solutions:
            tau_a[np.arange(m), owner] += p.q / cost
            for r in routes:
                if len(r) > 1:
                    np.add.at(tau_s, (r[:-1], r[1:]), p.q / cost)
    return float(best)


def instance(size: int) -> CostMatrices:
    """The benchmark instance of each size (as in the issue)."""
    if size <= 20:
        return euclidean_costs(paper_scenario(size, seed=1))
    robots = 10 if size <= 100 else 50
    return euclidean_costs(random_scenario(robots, size, 100.0, 100.0, seed=1))


def main() -> None:
    """Print the speed table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,100,1000")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ants", type=int, default=30)
    ap.add_argument("--iterations", type=int, default=100)
    args = ap.parse_args()
    params = PaperACOParams(ants=args.ants, iterations=args.iterations)
    solver = PaperACO()

    t0 = time.perf_counter()
    solver.solve(instance(5), PaperACOParams(ants=2, iterations=1), 0, Budget())
    print(f"first call (JIT compile or load from cache): {time.perf_counter() - t0:.2f} s")
    print(f"{params.ants} ants x {params.iterations} iterations, median of {args.repeats} runs\n")
    header = f"{'tasks':>6} {'robots':>6} {'numpy (s)':>10} {'mrta (s)':>9} {'speed-up':>9}"
    print(header)
    print("-" * len(header))
    for size in (int(s) for s in args.sizes.split(",")):
        costs = instance(size)
        ref, ours = [], []
        for rep in range(args.repeats):
            t = time.perf_counter()
            numpy_transcription(costs, params, rep)
            ref.append(time.perf_counter() - t)
            t = time.perf_counter()
            solver.solve(costs, params, rep, Budget())
            ours.append(time.perf_counter() - t)
        r, o = statistics.median(ref), statistics.median(ours)
        print(f"{size:>6} {costs.num_robots:>6} {r:>10.3f} {o:>9.4f} {r / o:>8.1f}x")


if __name__ == "__main__":
    main()
