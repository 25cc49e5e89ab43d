"""An animated GIF of a dispatch run: robots moving, tasks waiting, items carried."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from mrta.errors import InputError
from mrta.problem import Problem
from mrta.sim.render import save_gif

if TYPE_CHECKING:
    from mrta.dispatch.run import RunResult
    from mrta.maps import FreeSpace


def animate_run(
    problem: Problem,
    run: RunResult,
    path: str | Path,
    *,
    grid: FreeSpace | None = None,
    max_frames: int = 150,
    fps: int = 10,
    dpi: int = 60,
) -> int:
    """Write the run's snapshots as an animated GIF; return the number of frames.

    Robots are coloured squares (a black ring while carrying, a cross while
    failed), pickups of waiting tasks white circles.

    Raises
    ------
    InputError
        If the run recorded no snapshots (``run_dispatch(snapshot_every=...)``).
    """
    snaps = run.snapshots
    if not snaps:
        raise InputError("the run has no snapshots to animate (use snapshot_every)")
    idx = np.unique(np.linspace(0, len(snaps) - 1, min(max_frames, len(snaps))).round().astype(int))
    fig = Figure(figsize=(5, 6.8), dpi=dpi)
    canvas: Any = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if grid is not None:
        x0, x1, y0, y1 = grid.grid.bounds
        ax.imshow(
            grid.grid.blocked,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap="Greys",
            vmin=0,
            vmax=1.4,
            interpolation="nearest",
        )
    pts = np.vstack([problem.starts(), problem.pickups(), problem.dropoffs()])
    lo, hi = pts.min(axis=0) - 0.6, pts.max(axis=0) + 0.6
    if grid is not None:
        x0, x1, y0, y1 = grid.grid.bounds
        lo, hi = np.array([x0, y0]), np.array([x1, y1])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{run.instance}: {run.policy}", fontsize=9)
    ids = [r.id for r in problem.robots]
    cmap = plt.get_cmap("tab10")
    colors = [cmap(k % 10) for k in range(len(ids))]
    (waiting,) = ax.plot([], [], "o", ms=5, mfc="white", mec="black", animated=True)
    robots = ax.scatter(
        np.zeros(len(ids)), np.zeros(len(ids)), s=70, c=colors, marker="s", animated=True
    )
    clock = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=8, animated=True)
    fig.tight_layout()
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    failures = {r["id"]: r["failures"] for r in run.robots}
    frames: list[Image.Image] = []
    for k in idx:
        snap = snaps[k]
        canvas.restore_region(background)
        w = np.array(snap.waiting, float).reshape(-1, 2)
        waiting.set_data(w[:, 0], w[:, 1])
        xy = np.array([snap.positions[r] for r in ids], float)
        robots.set_offsets(xy)
        down = [
            any(a <= snap.time and (b is None or snap.time < b) for a, b in failures[r])
            for r in ids
        ]
        robots.set_edgecolor(["black" if r in snap.carrying else "none" for r in ids])
        robots.set_linewidth([2.0 if r in snap.carrying else 0.0 for r in ids])
        robots.set_paths([_marker("x" if d else "s") for d in down])
        clock.set_text(f"t = {snap.time:6.0f} s, {len(w)} waiting, {len(snap.carrying)} carried")
        for artist in (waiting, robots, clock):
            ax.draw_artist(artist)
        canvas.blit(fig.bbox)
        frames.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    return save_gif(frames, path, fps)


def _marker(kind: str) -> Any:
    from matplotlib.markers import MarkerStyle

    style = MarkerStyle(kind)
    return style.get_path().transformed(style.get_transform())
