"""Shared helpers for the solver tests: small instances and an exact brute force."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from mrta.costs import CostMatrices


def brute_force_cost(costs: CostMatrices) -> float:
    """Exact optimum by dynamic programming over task subsets (m <= ~10).

    For every robot, the cheapest open path from its start through exactly
    the tasks of a subset; then the cheapest split of all tasks among robots.
    """
    n, m = costs.num_robots, costs.num_tasks
    S, T, L = np.asarray(costs.S), np.asarray(costs.T), np.asarray(costs.L)
    full = (1 << m) - 1
    per_robot = []
    for i in range(n):
        g = np.full((1 << m, m), np.inf)  # g[subset, last task]
        for j in range(m):
            g[1 << j, j] = S[i, j]
        for sub in range(1, 1 << m):
            for last in range(m):
                c = g[sub, last]
                if not np.isfinite(c):
                    continue
                for k in range(m):
                    if not sub >> k & 1:
                        nxt = sub | 1 << k
                        if c + T[last, k] < g[nxt, k]:
                            g[nxt, k] = c + T[last, k]
        f = g.min(axis=1) if m else np.zeros(1)
        f[0] = 0.0
        per_robot.append(f)
    best = per_robot[0].copy()
    for f in per_robot[1:]:
        new = np.full(1 << m, np.inf)
        for sub in range(1 << m):
            t = sub
            while True:  # every subset t of sub goes to the new robot
                v = best[sub ^ t] + f[t]
                if v < new[sub]:
                    new[sub] = v
                if t == 0:
                    break
                t = (t - 1) & sub
        best = new
    return float(best[full] + L.sum())


@pytest.fixture
def brute_force() -> Callable[[CostMatrices], float]:
    """The exact brute-force optimum of a small instance."""
    return brute_force_cost


def random_costs(n: int, m: int, seed: int, inf_fraction: float = 0.0) -> CostMatrices:
    """Asymmetric random cost matrices, optionally with some impossible (inf) moves."""
    rng = np.random.default_rng(seed)
    S = rng.random((n, m)) * 10
    T = rng.random((m, m)) * 10
    L = rng.random(m) * 5
    if inf_fraction:
        T[rng.random((m, m)) < inf_fraction] = np.inf
        S[rng.random((n, m)) < inf_fraction] = np.inf
    return CostMatrices(S, T, L)


@pytest.fixture
def make_costs() -> Callable[..., CostMatrices]:
    """Factory of random asymmetric cost matrices: ``make_costs(n, m, seed, inf_fraction)``."""
    return random_costs
