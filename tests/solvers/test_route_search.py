"""The exactly priced route search: every applied move improves the true objective."""

from __future__ import annotations

import numpy as np
import pytest
from test_objectives import _hetero

from mrta.costs import euclidean_costs
from mrta.objectives import evaluator_for
from mrta.solvers import route_search as rs

OBJECTIVES = ["distance", "makespan", "delivery", "distance=1,makespan=2,delivery=0.3"]


@pytest.mark.parametrize("objective", OBJECTIVES)
@pytest.mark.parametrize(
    ("seed", "n", "m"),
    [*((seed, 4, 14) for seed in range(8)), (0, 3, 120), (1, 3, 120)],
)  # 3 x 120: routes longer than FULL_INTRA_MAX, where intra-route moves are granular
def test_each_move_lowers_the_evaluators_key_and_keeps_skills(
    objective: str, seed: int, n: int, m: int
) -> None:
    problem = _hetero(seed, n=n, m=m)
    ev = evaluator_for(problem, euclidean_costs(problem), objective)
    S, T, L, inv_v, ready, tt, allowed, W = rs.kernel_arrays(ev)
    rng = np.random.default_rng(seed)
    routes: list[list[int]] = [[] for _ in range(n)]
    for j in range(m):
        routes[int(rng.choice(np.flatnonzero(allowed[:, j])))].append(j)
    assert m < 20 or max(map(len, routes)) > rs.FULL_INTRA_MAX
    R, K = rs.to_arrays(routes, n, m)
    near = rs.near_tasks(T, 6)
    prev = ev.key(rs.from_arrays(R, K))
    applied = 0
    while True:
        order = rng.permutation(m).astype(np.int64)
        active = np.ones(m, dtype=np.bool_)
        moves, _ = rs.search(R, K, S, T, L, inv_v, ready, tt, allowed, W, near, order, 1, active)
        if moves == 0:
            break
        applied += 1
        now = rs.from_arrays(R, K)
        key = ev.key(now)
        assert ev.better(key, prev)
        assert ev.feasible(now)
        assert sorted(j for r in now for j in r) == list(range(m))
        prev = key
    assert applied > 0
    value, dist = rs.plan_value(R, K, S, T, L, inv_v, ready, tt, W)
    assert (value, dist) == pytest.approx(prev)


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_insertion_places_every_task_on_an_allowed_robot(objective: str) -> None:
    problem = _hetero(5, n=3, m=12)
    ev = evaluator_for(problem, euclidean_costs(problem), objective)
    arrays = rs.kernel_arrays(ev)
    R, K = rs.to_arrays([[], [], []], 3, 12)
    tasks = np.arange(12, dtype=np.int64)
    assert rs.insert_tasks(R, K, tasks, True, 12, *arrays) == 12
    routes = rs.from_arrays(R, K)
    assert ev.feasible(routes)
    assert sorted(j for r in routes for j in r) == list(range(12))


def test_kernel_arrays_and_near_tasks_match_their_dense_definitions() -> None:
    """Infinite entries become one big value (10 x a bound on any finite plan), the diagonal
    of T too; near lists are the k smallest of min(T, T.T), lower index first on ties."""
    from mrta.costs import CostMatrices
    from mrta.objectives import CostEvaluator
    from mrta.solvers.local_search import smallest_k

    rng = np.random.default_rng(4)
    S = rng.integers(1, 9, (3, 12)).astype(float)
    T = rng.integers(1, 9, (12, 12)).astype(float)  # small integers: many ties
    L = rng.random(12)
    S[0, 2] = T[4, 5] = T[7, 1] = np.inf
    ev = CostEvaluator(CostMatrices(S=S, T=T, L=L))
    S2, T2 = rs.kernel_arrays(ev)[:2]
    finite_s, finite_t = S[np.isfinite(S)], T[np.isfinite(T)]
    big = 10 * (finite_s.max() * 3 + finite_t.max() * 12 + L.sum() + 1)
    want_t = np.where(np.isfinite(T), T, big)
    np.fill_diagonal(want_t, big)
    assert np.array_equal(S2, np.where(np.isfinite(S), S, big))
    assert np.array_equal(T2, want_t)
    assert np.array_equal(rs.near_tasks(T2, 4), smallest_k(np.minimum(T2, T2.T), 4))
