"""The paper's ACO equals a line-by-line transcription of Algorithm 1."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import NoSolutionError
from mrta.generate import paper_scenario, random_scenario
from mrta.result import solve
from mrta.solvers.aco_paper import PaperACO, PaperACOParams
from mrta.solvers.base import Budget


def _draw(weights: list[float], u: float) -> int:
    total = sum(weights)
    if total <= 0:
        return min(int(u * len(weights)), len(weights) - 1)
    acc = 0.0
    for c, w in enumerate(weights):
        acc += w
        if acc >= u * total:
            return c
    return len(weights) - 1


def reference_colony(
    costs: CostMatrices, p: PaperACOParams, seed: int
) -> tuple[float, list[float]]:
    """Algorithm 1 in plain Python, eating the same random numbers as the solver."""
    S, T, L = costs.S, costs.T, costs.L
    n, m = S.shape
    rng = np.random.default_rng(seed)
    tau_a = np.full((m, n), p.tau0)
    tau_s = np.full((m, m), p.tau0)
    eta_a = (1.0 / (S.T + p.epsilon)) ** p.beta
    eta_s = (1.0 / (T + p.epsilon)) ** p.beta
    best, history = np.inf, []
    for _ in range(p.iterations):
        w_a = tau_a**p.alpha * eta_a
        w_s = tau_s**p.alpha * eta_s
        u_a, u_s = rng.random((p.ants, m)), rng.random((p.ants, m))
        ants = []
        for a in range(p.ants):
            owner = [_draw(list(w_a[j]), u_a[a, j]) for j in range(m)]  # eq. 10
            routes, draw = [], 0
            for i in range(n):
                pool = [j for j in range(m) if owner[j] == i]
                if not pool:
                    routes.append([])
                    continue
                first = min(range(len(pool)), key=lambda c, pool=pool, i=i: S[i, pool[c]])  # eq. 11
                cur = pool[first]
                pool[first] = pool[-1]
                pool.pop()
                route = [cur]
                while pool:  # eq. 12
                    c = _draw([w_s[cur, k] for k in pool], u_s[a, draw])
                    draw += 1
                    cur = pool[c]
                    pool[c] = pool[-1]
                    pool.pop()
                    route.append(cur)
                routes.append(route)
            cost = L.sum() + sum(
                S[i, r[0]] + sum(T[r[k], r[k + 1]] for k in range(len(r) - 1))
                for i, r in enumerate(routes)
                if r
            )
            ants.append((owner, routes, cost))
            best = min(best, cost)
        history.append(best)
        tau_a *= 1 - p.rho  # eqs. 13-14
        tau_s *= 1 - p.rho
        for owner, routes, cost in ants:
            for j, i in enumerate(owner):
                tau_a[j, i] += p.q / cost
            for r in routes:
                for k in range(len(r) - 1):
                    tau_s[r[k], r[k + 1]] += p.q / cost
    return best, history


@pytest.mark.parametrize(("n", "m", "seed"), [(3, 6, 1), (2, 9, 4), (4, 12, 9)])
def test_matches_reference_transcription(n: int, m: int, seed: int) -> None:
    """Compiled colony and plain transcription give the same best-cost history."""
    costs = euclidean_costs(random_scenario(n, m, 10.0, 15.0, seed))
    params = PaperACOParams(ants=6, iterations=12, alpha=1.3, beta=2.0, rho=0.2, q=5.0)
    out = PaperACO().solve(costs, params, seed, Budget())
    ref_best, ref_history = reference_colony(costs, params, seed)
    assert out.cost == pytest.approx(ref_best, rel=1e-12)
    assert out.history == pytest.approx(ref_history, rel=1e-12)
    assert out.num_iterations == 12


def test_history_is_non_increasing() -> None:
    """Best-so-far never gets worse."""
    r = solve(paper_scenario(20, 2), "aco-paper", seed=2)
    assert r.num_iterations == 100
    assert all(a >= b for a, b in zip(r.history, r.history[1:], strict=False))
    assert r.history[-1] == pytest.approx(r.cost)


def test_time_limit_stops_early() -> None:
    """A short time limit ends the colony before its iterations."""
    problem = random_scenario(20, 400, 100.0, 100.0, 1)
    r = solve(problem, "aco-paper", seed=1, time_limit=0.2, params={"iterations": 100_000})
    assert r.status == "time_limit"
    assert 1 <= r.num_iterations < 100_000


def test_requested_stop_returns_best_so_far() -> None:
    """A stop request (Ctrl-C in the CLI) ends the run with a valid plan."""
    budget = Budget()
    budget.request_stop()
    r = solve(paper_scenario(8, 0), "aco-paper", seed=0, budget=budget)
    assert r.status == "interrupted"
    assert r.num_iterations == 1
    assert sum(len(v) for v in r.plan.routes.values()) == 8


def test_infinite_costs_respected() -> None:
    """A robot never gets a task it cannot reach (zero heuristic)."""
    costs = euclidean_costs(random_scenario(3, 8, 10.0, 10.0, 5))
    S = costs.S.copy()
    S[0, :] = np.inf  # robot 0 can reach nothing
    blocked = CostMatrices(S, costs.T, costs.L)
    out = PaperACO().solve(blocked, PaperACOParams(iterations=20), 0, Budget())
    assert out.routes[0] == []
    assert np.isfinite(out.cost)


def test_infinite_costs_respected_with_beta_zero() -> None:
    """Without a heuristic (beta = 0) impossible moves still get no probability."""
    costs = euclidean_costs(random_scenario(3, 8, 10.0, 10.0, 5))
    S = costs.S.copy()
    S[0, :] = np.inf
    blocked = CostMatrices(S, costs.T, costs.L)
    out = PaperACO().solve(blocked, PaperACOParams(iterations=20, beta=0.0), 0, Budget())
    assert out.routes[0] == []
    assert np.isfinite(out.cost)


def test_no_finite_plan_is_a_clear_error() -> None:
    """When every ant's plan is infinite the solver says so instead of crashing."""
    costs = euclidean_costs(random_scenario(1, 3, 10.0, 10.0, 5))
    T = np.full((3, 3), np.inf)  # no task can follow another, one robot: no plan
    with pytest.raises(NoSolutionError, match="no plan of finite cost"):
        PaperACO().solve(
            CostMatrices(costs.S, T, costs.L), PaperACOParams(iterations=3), 0, Budget()
        )
