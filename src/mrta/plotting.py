"""Pictures of plans (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mrta.plan import Plan
from mrta.problem import Problem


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


def draw_routes(ax: Axes, problem: Problem, plan: Plan, *, title: str | None = None) -> None:
    """Draw starts, pickups, drop-offs and each robot's route on ``ax``.

    Each robot has its own colour; empty legs (to a pickup) are dashed and
    loaded legs (pickup to drop-off) solid, both with arrows. Pickups are
    labelled with the task id, drop-offs with the id and a prime.
    """
    cmap = plt.get_cmap("tab10")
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
            label=f"{robot.id}: {len(route)} task{'s' if len(route) != 1 else ''}",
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
        for tid in route:
            task = problem.tasks[problem.task_index(tid)]
            _arrow(ax, pos, task.pickup, color, linestyle="--", alpha=0.75)
            _arrow(ax, task.pickup, task.dropoff, color)
            pos = task.dropoff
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
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=4, fontsize=8, frameon=False)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)


def plot_routes(
    problem: Problem, plan: Plan, path: str | Path, *, title: str | None = None
) -> Figure:
    """Write a route picture of ``plan`` to ``path`` (PNG, SVG, ... by suffix)."""
    fig, ax = plt.subplots(figsize=(8, 9))
    draw_routes(ax, problem, plan, title=title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig
