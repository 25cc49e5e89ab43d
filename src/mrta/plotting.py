"""Pictures of plans (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mrta.plan import Plan
from mrta.problem import Problem

if TYPE_CHECKING:
    from mrta.maps import FreeSpace, OccupancyGrid
    from mrta.paths import Waypoint


def _arrow(
    ax: Axes, a: tuple[float, float], b: tuple[float, float], color: object, **kw: object
) -> None:
    ax.annotate(
        "",
        xy=b,
        xytext=a,
        arrowprops={
            "arrowstyle": "-|>",
            "color": color,
            "lw": 1.6,
            "shrinkA": 4,
            "shrinkB": 4,
            **kw,
        },
    )


def draw_map(ax: Axes, grid: OccupancyGrid | FreeSpace) -> None:
    """Draw a map on ``ax``: obstacles dark grey, unknown cells mid grey, inflation light grey."""
    from mrta.maps import FreeSpace

    occ = grid.grid if isinstance(grid, FreeSpace) else grid
    rgba = np.zeros((occ.height, occ.width, 4))
    if isinstance(grid, FreeSpace):
        rgba[grid.blocked] = (0.55, 0.55, 0.55, 0.25)
    rgba[occ.unknown] = (0.7, 0.7, 0.7, 1.0)
    rgba[occ.occupied] = (0.45, 0.45, 0.45, 1.0)
    x0, x1, y0, y1 = occ.bounds
    ax.imshow(rgba, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest", zorder=0)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def _draw_path(ax: Axes, points: list[Waypoint], color: object) -> None:
    """Draw a robot's waypoint path leg by leg: dashed to a pickup, solid to a drop-off."""
    leg = [points[0].xy]
    for w in points[1:]:
        leg.append(w.xy)
        if w.kind == "via":
            continue
        xy = np.array(leg)
        style = "--" if w.kind == "pickup" else "-"
        ax.plot(xy[:, 0], xy[:, 1], style, color=color, lw=1.6, alpha=0.85, zorder=3)
        _arrow(ax, leg[-2], leg[-1], color, linestyle=style, alpha=0.85)
        leg = [w.xy]


def draw_routes(
    ax: Axes,
    problem: Problem,
    plan: Plan,
    *,
    title: str | None = None,
    grid: OccupancyGrid | FreeSpace | None = None,
    waypoints: dict[str, list[Waypoint]] | None = None,
    finish: dict[str, float] | None = None,
) -> None:
    """Draw starts, pickups, drop-offs and each robot's route on ``ax``.

    Each robot has its own colour; empty legs (to a pickup) are dashed and
    loaded legs (pickup to drop-off) solid, both with arrows. Pickups are
    labelled with the task id, drop-offs with the id and a prime. With
    ``grid``, the map is drawn underneath (see :func:`draw_map`); with
    ``waypoints`` (from :func:`mrta.paths.plan_waypoints`), each robot's real
    path is drawn instead of straight legs. With ``finish`` (robot id ->
    seconds), each robot's last drop-off is marked with its finish time.
    """
    if grid is not None:
        draw_map(ax, grid)
    cmap = plt.get_cmap("tab10")
    many = problem.num_robots > 10
    idle = sum(1 for r in problem.robots if not plan.route(r.id))
    for i, robot in enumerate(problem.robots):
        color = cmap(i % 10)
        route = plan.route(robot.id)
        pos = robot.start
        ax.plot(
            *robot.start,
            marker="s",
            ms=11,
            color=color,
            mec="black",
            zorder=5,
            ls="none",
            label=(
                "_nolegend_"  # a large fleet's idle robots are counted in one entry below
                if many and not route
                else f"{robot.id}: {len(route)} task{'s' if len(route) != 1 else ''}"
                + (f", done {finish[robot.id]:.0f} s" if finish and route else "")
            ),
        )
        if finish and route:
            last = problem.tasks[problem.task_index(plan.stops(robot.id)[-1][0])].dropoff
            ax.annotate(
                f"{robot.id} done {finish[robot.id]:.0f} s",
                last,
                xytext=(6, 6),
                textcoords="offset points",
                fontsize=8,
                fontweight="bold",
                color=color,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": color, "alpha": 0.85},
                zorder=7,
            )
        ax.annotate(
            robot.id,
            robot.start,
            xytext=(7, 7),
            textcoords="offset points",
            fontsize=10,
            fontweight="bold",
            color=color,
        )
        if waypoints is not None and robot.id in waypoints:
            _draw_path(ax, waypoints[robot.id], color)
            continue
        load = 0  # items on board: a leg is drawn loaded (solid) when it carries one
        for tid, is_pickup in plan.stops(robot.id):
            task = problem.tasks[problem.task_index(tid)]
            point = task.pickup if is_pickup else task.dropoff
            if load:
                _arrow(ax, pos, point, color)
            else:
                _arrow(ax, pos, point, color, linestyle="--", alpha=0.75)
            load += 1 if is_pickup else -1
            pos = point
        if route and robot.end is not None:  # the full model: back to its end
            _arrow(ax, pos, robot.end, color, linestyle=":", alpha=0.75)
    for task in problem.tasks:
        ax.plot(*task.pickup, marker="o", ms=7, color="white", mec="black", zorder=6)
        ax.plot(*task.dropoff, marker="v", ms=7, color="black", zorder=6)
        for xy, text in ((task.pickup, task.id), (task.dropoff, task.id + "'")):
            ax.annotate(
                text, xy, xytext=(5, -11), textcoords="offset points", fontsize=7, color="0.25"
            )
    ax.plot([], [], "o", color="white", mec="black", label="pickup (t)")
    ax.plot([], [], "v", color="black", label="drop-off (t')")
    ax.plot([], [], "--", color="grey", label="empty leg")
    ax.plot([], [], "-", color="grey", label="loaded leg")
    if any(r.end is not None for r in problem.robots):
        ax.plot([], [], ":", color="grey", label="to the robot's end")
    if many and idle:
        ax.plot([], [], "s", color="white", mec="black", label=f"{idle} robots without tasks")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=4, fontsize=8, frameon=False)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)


def plot_routes(
    problem: Problem,
    plan: Plan,
    path: str | Path,
    *,
    title: str | None = None,
    grid: OccupancyGrid | FreeSpace | None = None,
    waypoints: dict[str, list[Waypoint]] | None = None,
    finish: dict[str, float] | None = None,
) -> Figure:
    """Write a route picture of ``plan`` to ``path`` (PNG, SVG, ... by suffix).

    ``grid``, ``waypoints`` and ``finish`` are passed to :func:`draw_routes`.
    """
    fig, ax = plt.subplots(figsize=(8, 9))
    draw_routes(ax, problem, plan, title=title, grid=grid, waypoints=waypoints, finish=finish)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig


def plot_front(
    values: list[tuple[float, float]],
    proven: list[bool],
    path: str | Path,
    *,
    labels: tuple[str, str],
    title: str = "",
) -> None:
    """Draw a two-objective front: points (filled if proven optimal), joined as a staircase."""
    fig, ax = plt.subplots(figsize=(7, 5))
    if values:
        xs = np.array([v[0] for v in values])
        ys = np.array([v[1] for v in values])
        ax.step(xs, ys, where="post", color="0.6", lw=1.2, zorder=1)
        done = np.array(proven, dtype=bool)
        ax.scatter(xs[done], ys[done], color="tab:blue", zorder=2, label="proven Pareto-optimal")
        ax.scatter(
            xs[~done],
            ys[~done],
            facecolors="none",
            edgecolors="tab:blue",
            zorder=2,
            label="found (not proven)",
        )
        for k, (x, y) in enumerate(values):
            ax.annotate(str(k), (x, y), textcoords="offset points", xytext=(5, 4), fontsize=8)
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
