"""Pictures of a simulated run, headless: a final PNG and an animated GIF."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from PIL import Image

from mrta.errors import InputError
from mrta.problem import Problem
from mrta.sim.result import SimResult
from mrta.sim.world import SimObstacles


def _colors(n: int) -> list[tuple[float, float, float, float]]:
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def _draw_static(
    ax: Axes, problem: Problem, result: SimResult, obstacles: SimObstacles | None
) -> None:
    """Map, planned paths, stops and starts."""
    if obstacles is not None:
        xmin, xmax, ymin, ymax = obstacles.extent
        ax.imshow(
            obstacles.occupied,
            origin="lower",
            extent=(xmin, xmax, ymin, ymax),
            cmap="Greys",
            vmin=0,
            vmax=1.4,
            interpolation="nearest",
            zorder=0,
        )
    colors = _colors(problem.num_robots)
    for k, robot in enumerate(problem.robots):
        path = result.paths.get(robot.id)
        if path is not None and len(path) > 1:
            ax.plot(path[:, 0], path[:, 1], "--", lw=0.9, color=colors[k], alpha=0.6, zorder=2)
        ax.plot(*robot.start, marker="s", ms=8, color=colors[k], mec="black", zorder=4)
    for task in problem.tasks:
        ax.plot(*task.pickup, marker="o", ms=5, color="white", mec="black", zorder=3)
        ax.plot(*task.dropoff, marker="v", ms=5, color="black", zorder=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.25)
    pts = result.trajectory.reshape(-1, 3)[:, :2] if result.trajectory.size else np.zeros((0, 2))
    every = [p for p in result.paths.values() if len(p)] + [pts]
    allp = np.vstack(every) if every else np.zeros((1, 2))
    if obstacles is not None:
        xmin, xmax, ymin, ymax = obstacles.extent
    else:
        xmin, ymin = allp.min(axis=0) - 0.6
        xmax, ymax = allp.max(axis=0) + 0.6
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)


def _robot_patches(poses: np.ndarray, radius: float) -> list[Circle]:
    return [Circle((float(x), float(y)), radius) for x, y, _ in poses]


def plot_final(
    problem: Problem,
    result: SimResult,
    path: str | Path,
    *,
    obstacles: SimObstacles | None = None,
    title: str | None = None,
) -> Figure:
    """Write the final picture: map, planned (dashed) and driven (solid) paths, robots.

    ``obstacles`` defaults to the walls of the run (``result.obstacles``).
    """
    obstacles = obstacles if obstacles is not None else result.obstacles
    if result.trajectory.size == 0:
        raise InputError("the simulation result has no trajectory to draw")
    fig, ax = plt.subplots(figsize=(7.5, 9))
    _draw_static(ax, problem, result, obstacles)
    colors = _colors(problem.num_robots)
    traj = result.trajectory
    for k, robot in enumerate(problem.robots):
        s = result.robots[robot.id]
        label = f"{robot.id}: {s.distance:.1f} m, done at {s.completion_time:.0f} s"
        if s.stuck:
            label += " (stuck)"
        ax.plot(traj[:, k, 0], traj[:, k, 1], "-", lw=1.8, color=colors[k], label=label, zorder=5)
    final = traj[-1]
    radius = result.config.radius
    ax.add_collection(
        PatchCollection(
            _robot_patches(final, radius), facecolor=colors, edgecolor="black", zorder=6
        )
    )
    ax.quiver(
        final[:, 0],
        final[:, 1],
        np.cos(final[:, 2]),
        np.sin(final[:, 2]),
        color="black",
        scale=25,
        width=0.004,
        zorder=7,
    )
    ax.plot([], [], "o", color="white", mec="black", label="pickup")
    ax.plot([], [], "v", color="black", label="drop-off")
    ax.plot([], [], "--", color="grey", label="planned path")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=2, fontsize=8, frameon=False)
    ax.set_title(
        title
        or (
            f"{problem.name}: makespan {result.makespan:.0f} s, "
            f"waiting {result.waiting_time:.0f} s, collisions {result.collisions}"
        ),
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


def animate(
    problem: Problem,
    result: SimResult,
    path: str | Path,
    *,
    obstacles: SimObstacles | None = None,
    max_frames: int = 120,
    fps: int = 12,
    dpi: int = 60,
) -> int:
    """Write an animated GIF of the run (Pillow); returns the number of frames.

    The run is subsampled to at most ``max_frames`` frames (the first and last
    poses are always shown), so a long run still gives a small file. The map,
    paths and stops are drawn once; each frame redraws only the robots, their
    trails and the clock (matplotlib blitting on the Agg canvas).
    ``obstacles`` defaults to the walls of the run (``result.obstacles``).
    """
    obstacles = obstacles if obstacles is not None else result.obstacles
    if result.trajectory.size == 0:
        raise InputError("the simulation result has no trajectory to animate")
    if max_frames < 2:
        raise InputError(f"max_frames must be at least 2, got {max_frames}")
    if fps < 1:
        raise InputError(f"fps must be at least 1, got {fps}")
    traj, times = result.trajectory, result.times
    idx = np.unique(np.linspace(0, len(traj) - 1, min(max_frames, len(traj))).round().astype(int))
    fig = Figure(figsize=(5, 6.8), dpi=dpi)
    canvas: Any = FigureCanvasAgg(fig)  # its blitting methods carry no annotations
    ax = fig.add_subplot()
    _draw_static(ax, problem, result, obstacles)
    colors = _colors(problem.num_robots)
    radius = result.config.radius
    trails = [ax.plot([], [], "-", lw=1.4, color=c, zorder=5, animated=True)[0] for c in colors]
    bodies = PatchCollection(
        _robot_patches(traj[0], radius),
        facecolor=colors,
        edgecolor="black",
        zorder=6,
        animated=True,
    )
    ax.add_collection(bodies)
    heads = ax.quiver(
        traj[0, :, 0],
        traj[0, :, 1],
        np.cos(traj[0, :, 2]),
        np.sin(traj[0, :, 2]),
        color="black",
        scale=25,
        width=0.005,
        zorder=7,
        animated=True,
    )
    clock = ax.text(
        0.01,
        0.99,
        "",
        transform=ax.transAxes,
        va="top",
        fontsize=8,
        animated=True,
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
    )
    ax.set_title(problem.name, fontsize=9)
    fig.tight_layout()
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    done_at = [result.robots[r.id].completion_time for r in problem.robots]
    frames: list[Image.Image] = []
    for frame in idx:
        poses = traj[frame]
        canvas.restore_region(background)
        for k, line in enumerate(trails):
            line.set_data(traj[: frame + 1, k, 0], traj[: frame + 1, k, 1])
        bodies.set_paths(_robot_patches(poses, radius))
        heads.set_offsets(poses[:, :2])
        heads.set_UVC(np.cos(poses[:, 2]), np.sin(poses[:, 2]))
        t = float(times[frame])
        busy = sum(1 for d in done_at if d > t)
        clock.set_text(f"t = {t:5.1f} s, {busy} busy")
        for artist in (*trails, bodies, heads, clock):
            ax.draw_artist(artist)
        canvas.blit(fig.bbox)
        frames.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    return save_gif(frames, path, fps)


def save_gif(frames: list[Any], path: str | Path, fps: float) -> int:
    """Write PIL ``frames`` as a looping GIF at ``fps``; return the number of frames written.

    One palette for the whole film (from the last frame, which holds every
    trail) is much faster than quantizing each frame on its own. Pillow writes
    a frame equal to the one before it as a longer showing of that one, so
    such a frame is not counted.
    """
    palette = frames[-1].quantize(colors=64)
    images = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    num_written: int = 1 + sum(a.tobytes() != b.tobytes() for a, b in itertools.pairwise(images))
    images[0].save(
        str(path),
        save_all=True,
        append_images=images[1:],
        duration=max(20, round(1000 / fps)),
        loop=0,
        optimize=True,
    )
    return num_written
