"""Experiment harness: the paper's benchmark (``mrta bench paper``), its statistics and its
simulated completion times."""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.bench.defaults import default_solvers
    from mrta.bench.paper import (
        BenchConfig,
        BenchResult,
        BenchRow,
        EvaluateRun,
        instance_seed,
        read_results_csv,
        run_paper_bench,
        solver_seed,
        write_results_csv,
    )
    from mrta.bench.simulation import SimTotals, sim_totals, simulate_run
    from mrta.bench.stats import MeanStd, SummaryRow, format_table, mean_std, summarize

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.bench.paper": [
            "BenchConfig",
            "BenchResult",
            "BenchRow",
            "EvaluateRun",
            "instance_seed",
            "read_results_csv",
            "run_paper_bench",
            "solver_seed",
            "write_results_csv",
        ],
        "mrta.bench.defaults": ["default_solvers"],
        "mrta.bench.simulation": ["SimTotals", "sim_totals", "simulate_run"],
        "mrta.bench.stats": ["MeanStd", "SummaryRow", "format_table", "mean_std", "summarize"],
    },
)

__all__ = [
    "BenchConfig",
    "BenchResult",
    "BenchRow",
    "EvaluateRun",
    "MeanStd",
    "SimTotals",
    "SummaryRow",
    "default_solvers",
    "format_table",
    "instance_seed",
    "mean_std",
    "read_results_csv",
    "run_paper_bench",
    "sim_totals",
    "simulate_run",
    "solver_seed",
    "summarize",
    "write_results_csv",
]
