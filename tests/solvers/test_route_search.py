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
@pytest.mark.parametrize("seed", range(8))
def test_each_move_lowers_the_evaluators_key_and_keeps_skills(objective: str, seed: int) -> None:
    problem = _hetero(seed, n=4, m=14)
    ev = evaluator_for(problem, euclidean_costs(problem), objective)
    S, T, L, inv_v, ready, tt, allowed, W = rs.kernel_arrays(ev)
    rng = np.random.default_rng(seed)
    routes: list[list[int]] = [[] for _ in range(4)]
    for j in range(14):
        routes[int(rng.choice(np.flatnonzero(allowed[:, j])))].append(j)
    R, K = rs.to_arrays(routes, 4, 14)
    near = rs.near_tasks(T, 6)
    prev = ev.key(rs.from_arrays(R, K))
    applied = 0
    while True:
        order = rng.permutation(14).astype(np.int64)
        active = np.ones(14, dtype=np.bool_)
        moves, _ = rs.search(R, K, S, T, L, inv_v, ready, tt, allowed, W, near, order, 1, active)
        if moves == 0:
            break
        applied += 1
        now = rs.from_arrays(R, K)
        key = ev.key(now)
        assert ev.better(key, prev)
        assert ev.feasible(now)
        assert sorted(j for r in now for j in r) == list(range(14))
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
