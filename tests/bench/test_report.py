"""Tests of the sweep report: gaps to the proven bounds and the tables per objective."""

from __future__ import annotations

import pytest
from helpers import table_cells

from mrta.bench import BenchConfig, BenchRow
from mrta.bench.report import make_result, with_gaps


def row(solver: str, value: float, status: str = "feasible", **kw: object) -> BenchRow:
    """A solve of instance ``h`` with the given distance."""
    return BenchRow(5, 0, solver, "x", None, 0, value, value / 0.22, 1.0, 0.1, status,
                    instance_hash="h", **kw)  # type: ignore[arg-type]  # fmt: skip


def test_gap_to_bound_uses_the_best_bound_milp_proved() -> None:
    """milp stopped by time: the gap is to its lower bound; no optimum, no gap to opt."""
    rows = with_gaps([row("milp", 42.0, "time_limit", lower_bound=40.0), row("aco", 44.0)])
    assert [r.gap_to_bound_pct for r in rows] == [pytest.approx(5.0), pytest.approx(10.0)]
    assert [r.gap_to_opt_pct for r in rows] == [None, None]


def test_gaps_are_per_objective() -> None:
    """A bound for distance says nothing about makespan rows of the same instance."""
    rows = with_gaps(
        [
            row("milp", 40.0, "optimal", lower_bound=40.0),
            row("aco", 41.0, objective="makespan", objective_value=100.0),
        ]
    )
    assert rows[0].gap_to_bound_pct == 0.0 and rows[0].gap_to_opt_pct == 0.0
    assert rows[1].gap_to_bound_pct is None


def test_one_table_per_objective() -> None:
    """Several objectives: one headed table each; the best solver is picked on the objective."""
    rows = [
        row("a", 40.0, objective="makespan", objective_value=90.0),
        row("b", 45.0, objective="makespan", objective_value=80.0),
        row("a", 40.0),
        row("b", 45.0),
    ]
    res = make_result(BenchConfig(solvers=["greedy"]), rows, "mrta bench run x")
    text = res.tables()
    assert text.index("## Objective: makespan") < text.index("## Objective: distance")
    assert table_cells(res.table("makespan"))[("5", "b")]["p vs best"] == "best"
    assert table_cells(res.table("distance"))[("5", "a")]["p vs best"] == "best"


def test_a_weighted_objective_shows_its_value() -> None:
    """A weighted sum is none of the measured columns: its table gets an objective value."""
    name = "distance=1,makespan=0.5"
    rows = [row("a", 40.0, objective=name, objective_value=85.0)]
    res = make_result(BenchConfig(solvers=["greedy"]), rows, "mrta bench run x")
    assert table_cells(res.table(name))[("5", "a")]["Objective value"] == "85.00 ± n/a"
    assert "Objective value" not in res.table("distance")
