"""Defaults of the benchmark sweeps, importable without numpy (``mrta bench --help``)."""

from __future__ import annotations

from mrta.solvers import SOLVERS

#: Task counts of the paper's Table 1.
PAPER_SIZES = (5, 10, 20)
#: Runs per size in the paper.
PAPER_RUNS = 10
#: Solvers benchmarked by default, where registered: the paper's three, the improved ACO,
#: and greedy as the cheap reference.
PREFERRED_SOLVERS = ("aco", "aco-paper", "pso", "greedy", "milp")
#: The solver whose proven bounds define the gap columns.
OPTIMUM_SOLVER = "milp"
#: Default output folder of ``mrta bench paper``.
DEFAULT_OUT_DIR = "bench-paper"
#: Default output folder of ``mrta bench run``.
DEFAULT_SWEEP_DIR = "bench-run"


def default_solvers() -> list[str]:
    """Those of :data:`PREFERRED_SOLVERS` that are registered, in that order."""
    return [s for s in PREFERRED_SOLVERS if s in SOLVERS]
