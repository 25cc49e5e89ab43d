"""Experiment harness: the paper's benchmark (``mrta bench paper``) and its statistics."""

from mrta.bench.paper import (
    BenchConfig,
    BenchResult,
    BenchRow,
    EvaluateRun,
    default_solvers,
    instance_seed,
    read_results_csv,
    run_paper_bench,
    solver_seed,
    write_results_csv,
)
from mrta.bench.stats import MeanStd, SummaryRow, format_table, mean_std, summarize

__all__ = [
    "BenchConfig",
    "BenchResult",
    "BenchRow",
    "EvaluateRun",
    "MeanStd",
    "SummaryRow",
    "default_solvers",
    "format_table",
    "instance_seed",
    "mean_std",
    "read_results_csv",
    "run_paper_bench",
    "solver_seed",
    "summarize",
    "write_results_csv",
]
