"""Tests of mrta.result.solve: the time limit covers the set-up."""

from __future__ import annotations

import time

import pytest

from mrta.generate import paper_scenario
from mrta.plan import check_plan
from mrta.result import solve
from mrta.solvers import SOLVERS, Budget


@pytest.mark.parametrize("solver", sorted(SOLVERS))
def test_limit_spent_in_set_up_still_gives_a_valid_plan(solver: str) -> None:
    """A budget used up before the solver starts gives a valid construction, and says so."""
    problem = paper_scenario(20, 0)
    budget = Budget(0.01)
    time.sleep(0.02)  # the set-up (maps, matrices) took longer than the limit
    result = solve(problem, solver, budget=budget)
    check_plan(problem, result.plan)
    assert result.status == "time_limit"
    assert result.note is not None and "during the set-up" in result.note
    assert "during the set-up" in result.summary()


def test_set_up_time_is_counted() -> None:
    """The clock starts when solve is called: set-up time is reported and inside the limit."""
    result = solve(paper_scenario(10, 0), "greedy", time_limit=60)
    assert 0 <= result.setup_s < 60 and result.note is None
