"""Aggregation of benchmark runs: mean +- sample std per size and solver.

The statistics follow the paper's Table 1: the mean and the *sample*
standard deviation (``ddof=1``) over the runs of one size, per solver. Runs
on the same instances are paired, so the significance of a difference to the
best solver of a size is a Wilcoxon signed-rank test on the per-run distances.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


class RunRecord(Protocol):
    """What :func:`summarize` needs of one run (``BenchRow`` has it)."""

    @property
    def size(self) -> int: ...  # pragma: no cover - protocol
    @property
    def run(self) -> int: ...  # pragma: no cover - protocol
    @property
    def solver(self) -> str: ...  # pragma: no cover - protocol
    @property
    def total_distance_m(self) -> float: ...  # pragma: no cover - protocol
    @property
    def travel_time_s(self) -> float: ...  # pragma: no cover - protocol
    @property
    def makespan_s(self) -> float: ...  # pragma: no cover - protocol
    @property
    def runtime_s(self) -> float: ...  # pragma: no cover - protocol
    @property
    def status(self) -> str: ...  # pragma: no cover - protocol
    @property
    def gap_to_opt_pct(self) -> float | None: ...  # pragma: no cover - protocol
    @property
    def extra(self) -> Mapping[str, float]: ...  # pragma: no cover - protocol


@dataclass(frozen=True)
class MeanStd:
    """Mean and sample standard deviation (``ddof=1``) of ``n`` values.

    ``std`` is ``nan`` for fewer than two values, ``mean`` for none.
    """

    mean: float
    std: float
    n: int

    def format(self, digits: int = 2) -> str:
        """``"mean ± std"`` with ``digits`` decimals (``n/a`` where undefined).

        Examples
        --------
        >>> mean_std([1.0, 2.0, 3.0]).format()
        '2.00 ± 1.00'
        >>> mean_std([4.0]).format(1)
        '4.0 ± n/a'
        """
        if self.n == 0:
            return "n/a"
        std = "n/a" if math.isnan(self.std) else f"{self.std:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {std}"


def mean_std(values: Iterable[float]) -> MeanStd:
    """Mean and sample std (``ddof=1``) of the finite ``values``; others are skipped."""
    arr = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return MeanStd(math.nan, math.nan, 0)
    std = float(np.std(arr, ddof=1)) if arr.size > 1 else math.nan
    return MeanStd(float(np.mean(arr)), std, int(arr.size))


def wilcoxon_p(values: Sequence[float], reference: Sequence[float]) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired ``values`` vs ``reference``.

    Pairs where either value is not finite are dropped. Identical samples give
    1.0 (no evidence of a difference); no pairs give ``nan``.

    Examples
    --------
    >>> wilcoxon_p([1.0, 2.0], [1.0, 2.0])
    1.0
    >>> round(wilcoxon_p([2.0, 3.0, 4.0, 5.0, 6.0], [1.0, 1.0, 1.0, 1.0, 1.0]), 4)
    0.0625
    """
    pairs = [
        (a, b)
        for a, b in zip(values, reference, strict=True)
        if math.isfinite(a) and math.isfinite(b)
    ]
    if not pairs:
        return math.nan
    diff = np.array([a - b for a, b in pairs])
    if np.all(diff == 0):
        return 1.0
    with warnings.catch_warnings():
        # scipy warns about small samples (normal approximation); the exact
        # distribution it then uses is what we want.
        warnings.simplefilter("ignore")
        from scipy import stats as sps  # type: ignore[import-untyped]

        res = sps.wilcoxon(diff)
    return float(res.pvalue)


@dataclass(frozen=True)
class SummaryRow:
    """Aggregates of one solver at one size.

    Attributes
    ----------
    size, solver
        Number of tasks and solver name.
    num_runs
        Runs with a plan; ``num_failed`` runs ended with a solver error.
    distance, travel_time, makespan, runtime
        Mean +- sample std of total distance (m), summed travel time at robot
        speed (s), makespan (s) and solver runtime (s).
    gap_pct
        Mean +- std of the gap to the proven optimum in percent, over the runs
        where one is known (``n == 0`` when none is).
    num_optimal
        Runs whose solver proved its plan optimal.
    is_best
        Lowest mean distance at this size.
    p_value
        Wilcoxon signed-rank p-value of the distances vs the best solver of this
        size (paired by run); ``None`` for the best itself.
    extra
        Mean +- std of every extra column (e.g. a simulated completion time).
    """

    size: int
    solver: str
    num_runs: int
    num_failed: int
    distance: MeanStd
    travel_time: MeanStd
    makespan: MeanStd
    runtime: MeanStd
    gap_pct: MeanStd
    num_optimal: int
    is_best: bool = False
    p_value: float | None = None
    extra: dict[str, MeanStd] = field(default_factory=dict)


def extra_columns(rows: Iterable[RunRecord]) -> list[str]:
    """Names of the extra columns of ``rows``, in order of first appearance."""
    names: dict[str, None] = {}
    for row in rows:
        for key in row.extra:
            names.setdefault(key, None)
    return list(names)


def summarize(rows: Sequence[RunRecord], solvers: Sequence[str] | None = None) -> list[SummaryRow]:
    """Aggregate ``rows`` per size (ascending) and solver (in ``solvers`` order).

    Parameters
    ----------
    rows
        One record per (size, run, solver); a failed run has a ``nan`` distance.
    solvers
        Order of the solvers in the output; order of appearance if not given.
    """
    if solvers is None:
        solvers = list(dict.fromkeys(r.solver for r in rows))
    extras = extra_columns(rows)
    out: list[SummaryRow] = []
    for size in sorted({r.size for r in rows}):
        at_size = [r for r in rows if r.size == size]
        runs = sorted({r.run for r in at_size})
        by_solver = {s: {r.run: r for r in at_size if r.solver == s} for s in solvers}
        present = [s for s in solvers if by_solver[s]]
        dist = {
            s: [by_solver[s][k].total_distance_m if k in by_solver[s] else math.nan for k in runs]
            for s in present
        }
        means = {s: mean_std(dist[s]).mean for s in present}
        finite = [s for s in present if math.isfinite(means[s])]
        best = min(finite, key=lambda s: means[s]) if finite else None
        for s in present:
            recs = list(by_solver[s].values())
            ok = [r for r in recs if math.isfinite(r.total_distance_m)]
            out.append(
                SummaryRow(
                    size=size,
                    solver=s,
                    num_runs=len(ok),
                    num_failed=len(recs) - len(ok),
                    distance=mean_std(r.total_distance_m for r in ok),
                    travel_time=mean_std(r.travel_time_s for r in ok),
                    makespan=mean_std(r.makespan_s for r in ok),
                    runtime=mean_std(r.runtime_s for r in recs),
                    gap_pct=mean_std(r.gap_to_opt_pct for r in ok if r.gap_to_opt_pct is not None),
                    num_optimal=sum(r.status == "optimal" for r in ok),
                    is_best=s == best,
                    p_value=None if best is None or s == best else wilcoxon_p(dist[s], dist[best]),
                    extra={
                        name: mean_std(r.extra[name] for r in ok if name in r.extra)
                        for name in extras
                    },
                )
            )
    return out


def _table_cells(
    summary: Sequence[SummaryRow], columns: Mapping[str, str] | None
) -> tuple[list[str], list[list[str]]]:
    if columns is None:
        columns = {name: name for row in summary for name in row.extra}
    extras = list(columns)
    header = [
        "Tasks",
        "Solver",
        "Distance (m)",
        "Travel time (s)",
        "Makespan (s)",
        *(columns[name] for name in extras),
        "Gap to opt. (%)",
        "Runtime (s)",
        "p vs best",
        "Runs",
    ]
    body = []
    for row in summary:
        gap = f"{row.gap_pct.mean:.2f}" if row.gap_pct.n else ""
        if row.is_best:
            p = "best"
        elif row.p_value is None or math.isnan(row.p_value):
            p = ""
        else:
            p = f"{row.p_value:.3g}"
        runs = str(row.num_runs) + (f" ({row.num_failed} failed)" if row.num_failed else "")
        body.append(
            [
                str(row.size),
                row.solver,
                row.distance.format(2),
                row.travel_time.format(2),
                row.makespan.format(2),
                *[row.extra[name].format(2) if name in row.extra else "" for name in extras],
                gap,
                f"{row.runtime.mean:.4f}",
                p,
                runs,
            ]
        )
    return header, body


def format_table(summary: Sequence[SummaryRow], columns: Mapping[str, str] | None = None) -> str:
    """The summary as an aligned Markdown table (readable as plain text too).

    Parameters
    ----------
    summary
        Rows from :func:`summarize`.
    columns
        Extra columns to show, ``{name: header}``, in order (after the
        makespan); every extra column under its own name when ``None``.
    """
    header, body = _table_cells(summary, columns)
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    numeric = [c >= 2 for c in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        parts = [
            cell.rjust(w) if num else cell.ljust(w)
            for cell, w, num in zip(cells, widths, numeric, strict=True)
        ]
        return "| " + " | ".join(parts) + " |"

    rule = "|" + "|".join(
        "-" * (w + 1) + ":" if num else ":" + "-" * (w + 1)
        for w, num in zip(widths, numeric, strict=True)
    )
    return "\n".join([line(header), rule + "|", *(line(r) for r in body)])
