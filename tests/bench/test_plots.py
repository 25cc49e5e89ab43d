"""Box plots of benchmark runs: which files, which boxes, which values."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from PIL import Image

from mrta.bench.plots import (
    GAP_PLOT_NAME,
    boxplot_name,
    plot_distance_boxplot,
    plot_distance_boxplots,
    plot_gap_boxplots,
    plot_sim_time_boxplots,
    sim_time_boxplot_name,
)


@dataclass(frozen=True)
class _Run:
    size: int
    run: int
    solver: str
    total_distance_m: float
    gap_to_opt_pct: float | None = None
    extra: Mapping[str, float] = field(default_factory=dict)
    travel_time_s: float = 0.0
    makespan_s: float = 0.0
    runtime_s: float = 0.0
    status: str = "feasible"


ROWS = [
    _Run(5, k, s, d + k, gap, {"sim_time_s": 100.0 + k} if size_sim else {})
    for k in range(3)
    for s, d, gap, size_sim in (("aco", 50.0, 0.0, True), ("pso", 52.0, 4.0, True))
] + [_Run(10, 0, "aco", 90.0), _Run(10, 0, "pso", math.nan)]


def test_distance_box_plot_has_one_box_per_solver_with_runs(tmp_path: Path) -> None:
    """Solvers without a finite value at that size are left out; the file is a PNG."""
    path = tmp_path / "d.png"
    fig = plot_distance_boxplot(ROWS, 10, ["aco", "pso", "milp"], path)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["aco"]
    assert ax.get_title() == "10 tasks: total distance by solver (1 runs)"
    with Image.open(path) as image:
        assert image.format == "PNG"


def test_every_run_is_a_dot(tmp_path: Path) -> None:
    """The scatter dots are exactly the runs' distances."""
    fig = plot_distance_boxplot(ROWS, 5, ["aco", "pso"], tmp_path / "d.png")
    dots = sorted(float(y) for c in fig.axes[0].collections for _, y in c.get_offsets())
    assert dots == sorted(r.total_distance_m for r in ROWS if r.size == 5)


def test_files_written_per_size_and_the_gap_plot_only_with_gaps(tmp_path: Path) -> None:
    """One distance plot per size, the gap plot when gaps are known, sim plots when simulated."""
    paths = plot_distance_boxplots(ROWS, ["aco", "pso"], tmp_path)
    assert [p.name for p in paths] == [boxplot_name(5), boxplot_name(10), GAP_PLOT_NAME]
    assert all(p.is_file() for p in paths)
    no_gaps = [r for r in ROWS if r.gap_to_opt_pct is None]
    assert plot_gap_boxplots(no_gaps, ["aco"], tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()
    sim = plot_sim_time_boxplots(ROWS, ["aco", "pso"], tmp_path)
    assert [p.name for p in sim] == [sim_time_boxplot_name(5)]
