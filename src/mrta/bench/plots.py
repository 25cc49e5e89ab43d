"""Box plots of benchmark runs (the paper's Fig. 3), headless."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mrta.bench.stats import RunRecord

#: File name of the gap-to-optimum box plots (all sizes in one figure).
GAP_PLOT_NAME = "gap_to_optimum.png"


def boxplot_name(size: int) -> str:
    """File name of the box plot of ``size`` tasks."""
    return f"distance_boxplot_{size}_tasks.png"


def objective_boxplot_name(objective: str, size: int) -> str:
    """File name of the objective-value box plot of ``size`` tasks for ``objective``."""
    safe = "".join(c if c.isalnum() else "_" for c in objective)
    return f"{safe}_boxplot_{size}_tasks.png"


def sim_time_boxplot_name(size: int) -> str:
    """File name of the simulated completion time box plot of ``size`` tasks."""
    return f"sim_time_boxplot_{size}_tasks.png"


def _metric_boxplot(
    samples: list[tuple[str, list[float]]], title: str, ylabel: str, path: str | Path
) -> Figure:
    """One box per ``(solver, values)`` with every value drawn as a dot; writes ``path``."""
    data = [values for _, values in samples]
    names = [name for name, _ in samples]
    fig = Figure(figsize=(max(4.0, 1.4 * len(names) + 1.5), 4.0), layout="constrained")
    ax = fig.add_subplot()
    if data:
        _boxes(ax, data, names)
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=120)
    return fig


def _samples(
    rows: Sequence[RunRecord], size: int, solvers: Sequence[str], value: Callable[[Any], float]
) -> list[tuple[str, list[float]]]:
    """Per solver (in order, those with a value), the finite values at ``size``."""
    out = []
    for s in solvers:
        values = [
            v
            for v in (value(r) for r in rows if r.size == size and r.solver == s)
            if math.isfinite(v)
        ]
        if values:
            out.append((s, values))
    return out


def plot_distance_boxplot(
    rows: Sequence[RunRecord], size: int, solvers: Sequence[str], path: str | Path
) -> Figure:
    """Box plot of total distance by solver at one size, each run drawn as a dot.

    Parameters
    ----------
    rows
        Benchmark records; only those of ``size`` are drawn, failed runs skipped.
    size
        Number of tasks.
    solvers
        Solvers to draw, in order (those without a run at ``size`` are left out).
    path
        PNG file to write.
    """
    samples = _samples(rows, size, solvers, lambda r: r.total_distance_m)
    num_runs = max((len(v) for _, v in samples), default=0)
    metrics = {getattr(r, "metric", "euclidean") for r in rows if r.size == size}
    unit = "total geodesic distance (m)" if metrics == {"geodesic"} else "total distance (m)"
    title = f"{size} tasks: total distance by solver ({num_runs} runs)"
    return _metric_boxplot(samples, title, unit, path)


def plot_sim_time_boxplot(
    rows: Sequence[RunRecord], size: int, solvers: Sequence[str], path: str | Path
) -> Figure:
    """Box plot of the simulated completion time (sum over robots) by solver at one size.

    Parameters are those of :func:`plot_distance_boxplot`; runs without a
    ``sim_time_s`` column are skipped.
    """
    samples = _samples(rows, size, solvers, lambda r: r.extra.get("sim_time_s", math.nan))
    num_runs = max((len(v) for _, v in samples), default=0)
    title = f"{size} tasks: simulated completion time by solver ({num_runs} runs)"
    return _metric_boxplot(samples, title, "sum of completion times (s)", path)


def _boxes(ax: Axes, data: list[list[float]], names: list[str]) -> None:
    """Box per sample (mean as a triangle) with every value drawn as a dot."""
    # Every run is drawn as a dot, so the boxes' own outlier markers would repeat them.
    ax.boxplot(data, tick_labels=names, showmeans=True, showfliers=False)
    # A fixed spread (not random jitter) keeps the picture reproducible.
    for k, values in enumerate(data, start=1):
        offsets = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
        ax.scatter(k + offsets, values, s=12, alpha=0.6, color="tab:gray", zorder=3)


def plot_gap_boxplots(
    rows: Sequence[RunRecord], solvers: Sequence[str], path: str | Path
) -> Figure | None:
    """Gap to the proven optimum (%) by solver, one panel per size.

    Distances vary far more between instances than between solvers; the gap
    removes the instance from the comparison. Returns ``None`` (and writes
    nothing) when no run has a known gap.
    """
    sizes = sorted({r.size for r in rows if r.gap_to_opt_pct is not None})
    if not sizes:
        return None
    fig = Figure(
        figsize=(max(4.0, 1.1 * len(solvers) + 1.0) * len(sizes), 4.0), layout="constrained"
    )
    axes = fig.subplots(1, len(sizes), squeeze=False)[0]
    for ax, size in zip(axes, sizes, strict=True):
        data, names = [], []
        for s in solvers:
            gaps = [
                r.gap_to_opt_pct
                for r in rows
                if r.size == size and r.solver == s and r.gap_to_opt_pct is not None
            ]
            if gaps:
                data.append(gaps)
                names.append(s)
        _boxes(ax, data, names)
        ax.set_title(f"{size} tasks")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("gap to optimum (%)")
    fig.suptitle("Gap to the proven optimum by solver")
    fig.savefig(path, dpi=120)
    return fig


def plot_distance_boxplots(
    rows: Sequence[RunRecord], solvers: Sequence[str], out_dir: str | Path
) -> list[Path]:
    """Write the box plots into ``out_dir``; return their paths.

    One :func:`plot_distance_boxplot` per size, plus :data:`GAP_PLOT_NAME`
    (:func:`plot_gap_boxplots`) when gaps to the optimum are known.
    """
    out = Path(out_dir)
    paths = []
    for size in sorted({r.size for r in rows}):
        path = out / boxplot_name(size)
        plot_distance_boxplot(rows, size, solvers, path)
        paths.append(path)
    gap_path = out / GAP_PLOT_NAME
    if plot_gap_boxplots(rows, solvers, gap_path) is not None:
        paths.append(gap_path)
    return paths


def plot_sim_time_boxplots(
    rows: Sequence[RunRecord], solvers: Sequence[str], out_dir: str | Path
) -> list[Path]:
    """Write :func:`plot_sim_time_boxplot` for every size with simulated runs; return the paths."""
    out = Path(out_dir)
    paths = []
    for size in sorted({r.size for r in rows if "sim_time_s" in r.extra}):
        path = out / sim_time_boxplot_name(size)
        plot_sim_time_boxplot(rows, size, solvers, path)
        paths.append(path)
    return paths


def plot_objective_boxplots(
    rows: Sequence[RunRecord], objective: str, solvers: Sequence[str], out_dir: str | Path
) -> list[Path]:
    """Box plots of the objective value by solver, one per size, for the rows of ``objective``."""
    out = Path(out_dir)
    paths = []
    for size in sorted({r.size for r in rows if r.objective == objective}):
        mine = [r for r in rows if r.objective == objective]
        samples = _samples(mine, size, solvers, lambda r: r.objective_value)
        num_runs = max((len(v) for _, v in samples), default=0)
        path = out / objective_boxplot_name(objective, size)
        title = f"{size} tasks: objective {objective} by solver ({num_runs} runs)"
        _metric_boxplot(samples, title, f"{objective} (objective value)", path)
        paths.append(path)
    return paths
