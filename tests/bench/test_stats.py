"""Tests of the benchmark statistics (mean ± sample std, Wilcoxon, table)."""

from __future__ import annotations

import math
import statistics

import pytest

from mrta.bench import BenchRow, format_table, mean_std, summarize
from mrta.bench.stats import wilcoxon_p


def row(run: int, solver: str, dist: float, size: int = 5) -> BenchRow:
    """A benchmark record with the given distance (times follow at 0.22 m/s)."""
    return BenchRow(
        size, run, solver, "x", run, run, dist, dist / 0.22, dist / 0.5, 0.01, "feasible"
    )


def test_mean_std_is_the_sample_std() -> None:
    """std uses ddof = 1 and skips non-finite values; one value has no std."""
    ms = mean_std([1.0, 2.0, 4.0, math.nan])
    assert ms.n == 3
    assert ms.mean == pytest.approx(7 / 3)
    assert ms.std == pytest.approx(statistics.stdev([1.0, 2.0, 4.0]))
    assert math.isnan(mean_std([3.0]).std)
    assert mean_std([]).format() == "n/a"


def test_wilcoxon_matches_scipy_and_handles_ties() -> None:
    """Paired p-value: 1.0 for identical samples, exact small-sample value otherwise."""
    assert wilcoxon_p([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == 1.0
    # All 6 differences positive: exact two-sided p = 2 / 2**6.
    assert wilcoxon_p([2.0, 3, 4, 5, 6, 7], [1.0, 1, 1, 1, 1, 1]) == pytest.approx(2 / 64)
    assert math.isnan(wilcoxon_p([math.nan], [1.0]))


def test_summarize_marks_the_best_and_tests_the_others() -> None:
    """The solver with the lowest mean distance is best; the other gets its p-value."""
    rows = [row(k, "a", 10.0 + k) for k in range(6)] + [row(k, "b", 12.0 + 2 * k) for k in range(6)]
    summary = summarize(rows, ["b", "a"])
    assert [s.solver for s in summary] == ["b", "a"]
    b, a = summary
    assert a.is_best and a.p_value is None
    assert not b.is_best and b.p_value == pytest.approx(2 / 64)
    assert b.distance.mean == pytest.approx(statistics.mean(12.0 + 2 * k for k in range(6)))
    table = format_table(summary)
    cells = {
        ln.split("|")[2].strip(): [c.strip() for c in ln.split("|")] for ln in table.splitlines()
    }
    assert "best" in cells["a"] and "best" not in cells["b"]
    assert f"{statistics.mean(10.0 + k for k in range(6)):.2f} ± " in table
