"""A robot's own pricing: insertion bids, route search, colony, pair sub-problems."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mrta.agents.routing import RobotModel, pair_evaluator, split_pair
from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import paper_scenario
from mrta.objectives import CostEvaluator


def _model(objective: str = "distance", m: int = 8) -> RobotModel:
    problem = paper_scenario(m, seed=4)
    ev = CostEvaluator(euclidean_costs(problem), objective, speed=[0.5, 1.0, 2.0])
    return RobotModel.of(ev, 1)


@pytest.mark.parametrize("objective", ["distance", "makespan", "delivery"])
def test_best_insertion_matches_trying_every_place(objective: str) -> None:
    """The O(1)-per-place bid equals re-scoring the route at each place."""
    model = _model(objective)
    route = [3, 0, 5]
    wd, wm, wl = model.weights()
    base_d, _, base_s = model.stats(route)
    for task in (1, 2, 4):
        bid, pos, added = model.best_insertion(route, task)
        options = []
        for q in range(len(route) + 1):
            new = [*route[:q], task, *route[q:]]
            d, f, s = model.stats(new)
            options.append(wd * (d - base_d) + wl * (s - base_s) + wm * f)
        assert bid == pytest.approx(min(options))
        assert options[pos] == pytest.approx(bid)
        assert added >= 0


def test_skills_and_unreachable_tasks_get_no_bid() -> None:
    """A robot without the skills, or with no way to the pickup, does not bid."""
    c = CostMatrices([[1.0, math.inf]], [[0.0, 1.0], [1.0, 0.0]], [1.0, 1.0])
    ev = CostEvaluator(c, allowed=np.array([[False, True]]))
    model = RobotModel.of(ev, 0)
    assert model.best_insertion([], 0)[0] == math.inf
    assert model.best_insertion([], 1)[0] == math.inf


def test_route_search_and_colony_never_worsen_and_reach_the_best_order() -> None:
    """Both re-orderings keep the tasks; on 6 tasks the colony finds the best order."""
    model = _model(m=6)
    route = [5, 4, 3, 2, 1, 0]
    better = model.improve(route)
    assert sorted(better) == sorted(route) and model.score(better) <= model.score(route)
    best = min(model.score(list(p)) for p in itertools.permutations(route))
    found = model.colony(route, seed=1)
    assert sorted(found) == sorted(route)
    assert model.score(found) == pytest.approx(best)


def test_pair_sub_problem_and_split() -> None:
    """A two-robot evaluator from one's rows and a neighbour's message; the split covers all."""
    problem = paper_scenario(6, seed=2)
    ev = CostEvaluator(euclidean_costs(problem))
    a, b = RobotModel.of(ev, 0), RobotModel.of(ev, 2)
    tasks = [0, 2, 3, 5]
    pair = pair_evaluator(a, b.S, b.speed, b.ready, b.allowed, tasks)
    assert pair.costs.S[1, 1] == ev.costs.S[2, 2]
    out = split_pair(pair, [[0, 1], [2, 3]], seed=0, iterations=30)
    assert sorted(j for r in out for j in r) == [0, 1, 2, 3]
    assert pair.value(out) <= pair.value([[0, 1], [2, 3]]) + 1e-9
