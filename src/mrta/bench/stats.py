"""Aggregation of benchmark runs: mean +- sample std per objective, size and solver.

The statistics follow the paper's Table 1: the mean and the *sample*
standard deviation (``ddof=1``) over the runs of one size, per solver. Runs
on the same instances are paired, so the significance of a difference to the
best solver of a size is a Wilcoxon signed-rank test on the per-run objective
values (the distance, for the paper's objective).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mrta.objectives import COMPONENTS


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
    def gap_to_bound_pct(self) -> float | None: ...  # pragma: no cover - protocol
    @property
    def objective(self) -> str: ...  # pragma: no cover - protocol
    @property
    def objective_value(self) -> float: ...  # pragma: no cover - protocol
    @property
    def mean_delivery_time_s(self) -> float: ...  # pragma: no cover - protocol
    @property
    def seed(self) -> int: ...  # pragma: no cover - protocol
    @property
    def instance_hash(self) -> str: ...  # pragma: no cover - protocol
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
    """Aggregates of one solver at one size for one objective.

    Attributes
    ----------
    size, solver
        Number of tasks and solver name.
    objective
        The objective the solver minimised.
    num_runs
        Runs with a plan; ``num_failed`` runs ended with a solver error.
    distance, travel_time, makespan, delivery, value, runtime
        Mean +- sample std of total distance (m), summed travel time at robot
        speed (s), makespan (s), mean delivery time (s), objective value and
        solver runtime (s).
    gap_pct
        Mean +- std of the gap to the best proven bound in percent, over the
        runs where one is known (``n == 0`` when none is).
    num_optimal
        Runs whose solver proved its plan optimal.
    is_best
        Lowest mean objective value at this size.
    p_value
        Wilcoxon signed-rank p-value of the objective values vs the best solver
        of this size (paired by instance and seed); ``None`` for the best itself.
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
    objective: str = "distance"
    delivery: MeanStd = MeanStd(math.nan, math.nan, 0)
    value: MeanStd = MeanStd(math.nan, math.nan, 0)


def extra_columns(rows: Iterable[RunRecord]) -> list[str]:
    """Names of the extra columns of ``rows``, in order of first appearance."""
    names: dict[str, None] = {}
    for row in rows:
        for key in row.extra:
            names.setdefault(key, None)
    return list(names)


def summarize(rows: Sequence[RunRecord], solvers: Sequence[str] | None = None) -> list[SummaryRow]:
    """Aggregate ``rows`` per objective (in order of appearance), size (ascending) and solver.

    Parameters
    ----------
    rows
        One record per solve; a failed solve has a ``nan`` distance. Solves on
        the same instance with the same seed are paired.
    solvers
        Order of the solvers in the output; order of appearance if not given.
    """
    if solvers is None:
        solvers = list(dict.fromkeys(r.solver for r in rows))
    extras = extra_columns(rows)
    out: list[SummaryRow] = []
    for objective in dict.fromkeys(r.objective for r in rows):
        of = [r for r in rows if r.objective == objective]
        for size in sorted({r.size for r in of}):
            at_size = [r for r in of if r.size == size]
            out += _summarize_size(objective, size, at_size, solvers, extras)
    return out


def _summarize_size(
    objective: str, size: int, rows: Sequence[RunRecord], solvers: Sequence[str], extras: list[str]
) -> list[SummaryRow]:
    def pair(r: RunRecord) -> tuple[str, int, int]:
        return (r.instance_hash, r.seed, r.run)

    pairs = sorted({pair(r) for r in rows})
    by_solver = {s: {pair(r): r for r in rows if r.solver == s} for s in solvers}
    present = [s for s in solvers if by_solver[s]]
    values = {
        s: [by_solver[s][k].objective_value if k in by_solver[s] else math.nan for k in pairs]
        for s in present
    }
    means = {s: mean_std(values[s]).mean for s in present}
    finite = [s for s in present if math.isfinite(means[s])]
    best = min(finite, key=lambda s: means[s]) if finite else None
    out = []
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
                gap_pct=mean_std(r.gap_to_bound_pct for r in ok if r.gap_to_bound_pct is not None),
                num_optimal=sum(r.status == "optimal" for r in ok),
                is_best=s == best,
                p_value=None if best is None or s == best else wilcoxon_p(values[s], values[best]),
                extra={
                    name: mean_std(r.extra[name] for r in ok if name in r.extra) for name in extras
                },
                objective=objective,
                delivery=mean_std(r.mean_delivery_time_s for r in ok),
                value=mean_std(r.objective_value for r in ok),
            )
        )
    return out


def _table_cells(
    summary: Sequence[SummaryRow], columns: Mapping[str, str] | None
) -> tuple[list[str], list[list[str]]]:
    if columns is None:
        columns = {name: name for row in summary for name in row.extra}
    extras = list(columns)
    # a weighted sum is none of the columns: show its value
    weighted = any(row.objective not in COMPONENTS for row in summary)
    header = [
        "Tasks",
        "Solver",
        "Distance (m)",
        "Travel time (s)",
        "Makespan (s)",
        "Mean delivery (s)",
        *(["Objective value"] if weighted else []),
        *(columns[name] for name in extras),
        "Gap to bound (%)",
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
                row.delivery.format(2),
                *([row.value.format(2)] if weighted else []),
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
