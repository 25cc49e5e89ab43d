"""The aco colony on time objectives: reproducible, skill-true, stoppable, warm-startable."""

from __future__ import annotations

import pytest
from test_objectives import _hetero

import mrta
from mrta.costs import euclidean_costs
from mrta.objectives import evaluator_for
from mrta.solvers.aco import ACOParams
from mrta.solvers.aco_timed import TimedColony
from mrta.solvers.base import Budget


@pytest.mark.parametrize("objective", ["makespan", "delivery", "distance=1,makespan=1"])
def test_same_seed_same_plan_when_bounded_by_iterations(objective: str) -> None:
    problem = _hetero(4, n=3, m=12)
    runs = [
        mrta.solve(problem, "aco", objective=objective, seed=7, params={"iterations": 8})
        for _ in range(2)
    ]
    assert runs[0].plan == runs[1].plan
    assert runs[0].history == runs[1].history


def test_every_task_stays_on_a_robot_with_its_skills() -> None:
    for seed in range(4):
        problem = _hetero(seed, n=3, m=15)
        params = {"iterations": 5}
        result = mrta.solve(problem, "aco", objective="delivery", seed=seed, params=params)
        allowed = problem.allowed()
        for i, route in enumerate(result.plan.to_indices(problem)):
            assert all(allowed[i, j] for j in route)


def test_distance_with_skills_runs_the_timed_colony_and_never_worsens_greedy() -> None:
    problem = _hetero(2, n=3, m=12)
    greedy = mrta.solve(problem, "greedy")
    aco = mrta.solve(problem, "aco", params={"iterations": 10})
    assert aco.cost <= greedy.cost + 1e-9


def test_stop_request_returns_the_best_plan_with_status_interrupted() -> None:
    problem = mrta.random_scenario(4, 60, 50.0, 50.0, 0)
    costs = euclidean_costs(problem)
    ev = evaluator_for(problem, costs, "makespan")
    budget = Budget(None)
    calls = []

    def stop_after_two(iteration: int, best: float) -> None:
        calls.append(best)
        if len(calls) == 2:
            budget.request_stop()

    budget.on_progress = stop_after_two
    out = TimedColony(costs, ACOParams(), 0, budget, ev, None).run()
    assert out.status == "interrupted"
    assert out.cost == pytest.approx(ev.value(out.routes))
    assert calls[-1] >= out.cost - 1e-9


def test_warm_start_is_never_lost() -> None:
    problem = _hetero(3, n=3, m=14)
    first = mrta.solve(problem, "aco", objective="makespan", params={"iterations": 20})
    again = mrta.solve(
        problem, "aco", objective="makespan", params={"iterations": 1}, initial=first.plan
    )
    assert again.value <= first.value + 1e-9
