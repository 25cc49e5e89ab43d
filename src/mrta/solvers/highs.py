"""HiGHS for both MILP models: the solver's parameters and a quiet ``Highs`` instance.

:mod:`mrta.solvers.milp` (the distance model with subtour cuts) and
:mod:`mrta.solvers.milp_fleet` (the time objectives and skills) both read
:class:`MILPParams` and build their models on :func:`new_highs`; keeping them
here lets each import them without importing the other.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import highspy

from mrta.errors import InputError
from mrta.solvers.base import check_positive


@dataclass(frozen=True)
class MILPParams:
    """Parameters of the exact MILP.

    Parameters
    ----------
    mip_rel_gap
        Relative gap at which HiGHS stops each round and calls it optimal.
    threads
        Threads HiGHS may use (0: HiGHS decides).
    max_rounds
        Most cut rounds; when they run out the best repaired plan is returned
        with status ``"feasible"`` and the lower bound.
    presolve
        Run HiGHS' presolve each round. Off by default: on this model it
        removes nothing and costs time (``benchmarks/milp_speed.py
        --compare-presolve``: 1.2x slower at 20 tasks, 3.3x at 100, 3.9x at 500).
    warm_start
        Start HiGHS from the cheapest-insertion plan (``greedy``), so that a
        time limit always has a plan to return.
    verbose
        Print HiGHS' log.
    enumerate_max_tasks
        For objectives other than plain distance (or fleets with skills): up
        to this many tasks, enumerate every robot's best route through every
        subset of tasks and solve a set-partitioning model (a far tighter
        bound); above it, solve the arc-flow model.
    """

    mip_rel_gap: float = 1e-6
    threads: int = 0
    max_rounds: int = 10_000
    presolve: bool = False
    warm_start: bool = True
    verbose: bool = False
    enumerate_max_tasks: int = 12

    def __post_init__(self) -> None:
        check_positive("mip_rel_gap", self.mip_rel_gap, allow_zero=True)
        if not isinstance(self.enumerate_max_tasks, int) or not 0 <= self.enumerate_max_tasks <= 16:
            raise InputError(
                "parameter 'enumerate_max_tasks' must be an integer in [0, 16], "
                f"got {self.enumerate_max_tasks}"
            )
        if not isinstance(self.threads, int) or self.threads < 0:
            raise InputError(f"parameter 'threads' must be an integer >= 0, got {self.threads}")
        check_positive("max_rounds", self.max_rounds)


_BANNER_SHOWN = False


def new_highs() -> highspy.Highs:
    """A ``Highs`` instance, without the banner HiGHS prints on stdout the first time.

    The banner would corrupt machine-readable output (e.g. JSON on stdout).
    """
    global _BANNER_SHOWN
    if _BANNER_SHOWN:
        return highspy.Highs()  # type: ignore[no-untyped-call]
    _BANNER_SHOWN = True
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return highspy.Highs()  # type: ignore[no-untyped-call]  # stdout is not a real file: nothing to protect
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            return highspy.Highs()  # type: ignore[no-untyped-call]
    finally:
        os.dup2(saved, fd)
        os.close(saved)
