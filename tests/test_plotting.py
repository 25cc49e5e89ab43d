"""Route pictures: what is drawn, and that files are written."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
from PIL import Image

from mrta.generate import paper_scenario
from mrta.maps import default_map
from mrta.paths import plan_waypoints
from mrta.plotting import draw_routes, plot_routes  # selects the Agg backend
from mrta.result import solve


def test_draw_routes_draws_every_task_and_one_legend_entry_per_robot() -> None:
    """One marker per pickup and drop-off; the legend counts each robot's tasks."""
    problem = paper_scenario(6, 0)
    plan = solve(problem, "milp").plan
    fig, ax = plt.subplots()
    draw_routes(ax, problem, plan, title="t")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for robot in problem.robots:
        n = len(plan.route(robot.id))
        assert f"{robot.id}: {n} task{'s' if n != 1 else ''}" in labels
    texts = {t.get_text() for t in ax.texts}
    assert {t.id for t in problem.tasks} | {t.id + "'" for t in problem.tasks} <= texts
    assert ax.get_title() == "t"
    # one arrow to each pickup and one to each drop-off
    arrows = [a for a in ax.texts if getattr(a, "arrow_patch", None) is not None]
    assert len(arrows) == 2 * problem.num_tasks
    plt.close(fig)


def test_plot_routes_writes_a_picture_of_the_requested_format(tmp_path: Path) -> None:
    """PNG and SVG by suffix; the PNG opens as an image."""
    problem = paper_scenario(4, 1)
    plan = solve(problem, "greedy").plan
    png, svg = tmp_path / "r.png", tmp_path / "r.svg"
    plot_routes(problem, plan, png)
    plot_routes(problem, plan, svg)
    with Image.open(png) as image:
        assert image.size[0] > 500 and image.size[1] > 500
    assert svg.read_text().lstrip().startswith("<?xml")


def test_a_map_and_real_paths_are_drawn_under_the_routes(tmp_path: Path) -> None:
    """With a map the axes span the map; with waypoints the paths follow them."""
    grid = default_map()
    problem = paper_scenario(3, 2, grid=grid)
    plan = solve(problem, "greedy").plan
    paths = plan_waypoints(problem, plan, grid)
    fig, ax = plt.subplots()
    draw_routes(ax, problem, plan, grid=grid, waypoints=paths)
    x0, x1, y0, y1 = grid.bounds
    assert ax.get_xlim() == (x0, x1) and ax.get_ylim() == (y0, y1)
    assert len(ax.images) == 1
    drawn = sum(len(line.get_xdata()) for line in ax.lines if line.get_linestyle() in ("-", "--"))
    assert drawn >= sum(len(p) for p in paths.values()) - len(paths)
    plt.close(fig)
