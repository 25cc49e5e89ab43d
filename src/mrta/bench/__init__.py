"""Experiment harness: benchmark sweeps (``mrta bench run``) on local processes or Dask,
the paper's benchmark as a preset of them (``mrta bench paper``), their statistics and
their simulated completion times.

Modules: :mod:`~mrta.bench.config` (settings), :mod:`~mrta.bench.records` (rows and
``results.csv``), :mod:`~mrta.bench.executors` (where solves run),
:mod:`~mrta.bench.runner` (the sweep), :mod:`~mrta.bench.report` (summary and plots),
:mod:`~mrta.bench.paper` (the paper's preset).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.bench.config import BenchConfig, PaperSource, instance_seed, solver_seed
    from mrta.bench.defaults import default_solvers
    from mrta.bench.executors import EvaluateRun
    from mrta.bench.paper import run_paper_bench
    from mrta.bench.records import BenchRow, ResultsLog, read_results_csv, write_results_csv
    from mrta.bench.report import BenchResult, with_gaps
    from mrta.bench.runner import run_sweep
    from mrta.bench.simulation import SimTotals, sim_totals, simulate_run
    from mrta.bench.stats import MeanStd, SummaryRow, format_table, mean_std, summarize

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.bench.config": ["BenchConfig", "PaperSource", "instance_seed", "solver_seed"],
        "mrta.bench.defaults": ["default_solvers"],
        "mrta.bench.executors": ["EvaluateRun"],
        "mrta.bench.paper": ["run_paper_bench"],
        "mrta.bench.records": ["BenchRow", "ResultsLog", "read_results_csv", "write_results_csv"],
        "mrta.bench.report": ["BenchResult", "with_gaps"],
        "mrta.bench.runner": ["run_sweep"],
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
    "PaperSource",
    "ResultsLog",
    "SimTotals",
    "SummaryRow",
    "default_solvers",
    "format_table",
    "instance_seed",
    "mean_std",
    "read_results_csv",
    "run_paper_bench",
    "run_sweep",
    "sim_totals",
    "simulate_run",
    "solver_seed",
    "summarize",
    "with_gaps",
    "write_results_csv",
]
