"""Box plots of benchmark runs (the paper's Fig. 3), headless."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from mrta.bench.stats import RunRecord


def boxplot_name(size: int) -> str:
    """File name of the box plot of ``size`` tasks."""
    return f"distance_boxplot_{size}_tasks.png"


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
    data: list[list[float]] = []
    names: list[str] = []
    for s in solvers:
        values = [
            r.total_distance_m
            for r in rows
            if r.size == size and r.solver == s and math.isfinite(r.total_distance_m)
        ]
        if values:
            data.append(values)
            names.append(s)
    fig = Figure(figsize=(max(4.0, 1.4 * len(names) + 1.5), 4.0), layout="constrained")
    ax = fig.add_subplot()
    if data:
        ax.boxplot(data, tick_labels=names, showmeans=True)
        # A fixed spread (not random jitter) keeps the picture reproducible.
        for k, values in enumerate(data, start=1):
            offsets = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else [0.0]
            ax.scatter(k + np.asarray(offsets), values, s=12, alpha=0.6, color="tab:gray", zorder=3)
    num_runs = max((len(v) for v in data), default=0)
    ax.set_title(f"{size} tasks: total distance by solver ({num_runs} runs)")
    ax.set_ylabel("total distance (m)")
    ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=120)
    return fig


def plot_distance_boxplots(
    rows: Sequence[RunRecord], solvers: Sequence[str], out_dir: str | Path
) -> list[Path]:
    """One :func:`plot_distance_boxplot` PNG per size in ``out_dir``; returns the paths."""
    out = Path(out_dir)
    paths = []
    for size in sorted({r.size for r in rows}):
        path = out / boxplot_name(size)
        plot_distance_boxplot(rows, size, solvers, path)
        paths.append(path)
    return paths
