"""Tests of mrta.bench.simulation: the benchmark's adapters of the simulator."""

from __future__ import annotations

import pytest

from mrta.bench.simulation import sim_columns, simulated_times
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.sim import SimConfig, simulate


@pytest.fixture
def crossing() -> tuple[Problem, Plan]:
    """r0 drives east along y = 0 while r1 drives north along x = 2: they meet at (2, 0)."""
    problem = Problem(
        (Robot("r0", (0, 0)), Robot("r1", (2, -2))),
        (Task("a", (1, 0), (4, 0)), Task("b", (2, -1), (2, 2))),
        "crossing",
    )
    return problem, Plan({"r0": ["a"], "r1": ["b"]})


def test_simulated_times_match_full_result(crossing) -> None:
    """The benchmark helper reports the same fleet figures as the full result."""
    problem, plan = crossing
    full = simulate(problem, plan)
    short = simulated_times(problem, plan)
    assert short.makespan == full.makespan
    assert short.sum_completion_times == full.sum_completion_times
    assert short.all_done and short.collisions == 0


def test_bench_columns_plug_into_the_harness(crossing) -> None:
    """The evaluate_run hook gives numeric sim columns, and works through bench.paper."""
    import functools

    from mrta.bench.paper import run_paper_bench

    problem, plan = crossing
    cols = sim_columns(problem, plan)
    full = simulate(problem, plan)
    assert cols["sim_time_s"] == full.sum_completion_times
    assert cols["sim_makespan_s"] == full.makespan
    assert cols["sim_collisions"] == 0 and cols["sim_stuck"] == 0
    hook = functools.partial(sim_columns, config=SimConfig(dt=0.2))
    rows = run_paper_bench(sizes=(3,), runs=1, solvers=("greedy",), evaluate_run=hook).rows
    assert rows and rows[0].extra["sim_time_s"] >= rows[0].travel_time_s
