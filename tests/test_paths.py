"""Waypoints: straight lines without a map, collision-free paths around obstacles with one."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from mrta.errors import InputError, UnreachableError
from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs, shortest_path
from mrta.maps import FreeSpace, OccupancyGrid, default_map, read_map
from mrta.paths import Waypoint, path_length, plan_waypoints
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.result import solve

DATA = Path(__file__).parent / "data"


def assert_collision_free(space: FreeSpace, points: list[tuple[float, float]]) -> None:
    """Every point every 5 mm along the polyline lies in free space (an independent check)."""
    for a, b in itertools.pairwise(points):
        num = max(2, math.ceil(math.dist(a, b) / 0.005) + 1)
        samples = np.linspace(a, b, num)
        assert space.free_mask(samples).all(), (a, b)


@pytest.fixture(scope="module")
def solved() -> tuple[Problem, Plan, FreeSpace]:
    """Ten paper tasks on the default map, planned on geodesic costs."""
    grid = default_map()
    p = paper_scenario(10, seed=2, grid=grid)
    space = grid.inflate()
    result = solve(p, "greedy", costs=geodesic_costs(p, space))
    return p, result.plan, space


def test_without_map_is_straight_lines(solved: tuple[Problem, Plan, FreeSpace]) -> None:
    """Without a map: start, then each pickup and drop-off, nothing in between."""
    p, plan, _ = solved
    wps = plan_waypoints(p, plan)
    for robot in p.robots:
        kinds = [w.kind for w in wps[robot.id]]
        assert kinds == ["start"] + ["pickup", "dropoff"] * len(plan.route(robot.id))
        assert wps[robot.id][0] == Waypoint(*robot.start, "start")


def test_with_map_goes_around_obstacles(solved: tuple[Problem, Plan, FreeSpace]) -> None:
    """With a map the same stops come in the same order, joined by collision-free via points."""
    p, plan, space = solved
    straight = plan_waypoints(p, plan)
    wps = plan_waypoints(p, plan, space)
    num_via = 0
    for robot in p.robots:
        stops = [w for w in wps[robot.id] if w.kind != "via"]
        assert stops == straight[robot.id]
        vias = [w for w in wps[robot.id] if w.kind == "via"]
        assert all(w.task is None for w in vias)
        num_via += len(vias)
        assert_collision_free(space, [w.xy for w in wps[robot.id]])
    assert num_via > 0  # shelves are in the way of some legs


def test_path_length_matches_geodesic_cost(solved: tuple[Problem, Plan, FreeSpace]) -> None:
    """Each robot's path is at least its straight-line length and within 1.5% of its cost."""
    p, plan, space = solved
    costs = geodesic_costs(p, space)
    wps = plan_waypoints(p, plan, space)
    straight = plan_waypoints(p, plan)
    for i, robot in enumerate(p.robots):
        route = [p.task_index(t) for t in plan.route(robot.id)]
        cost = costs.route_cost(i, route)
        length = path_length(wps[robot.id])
        assert length >= path_length(straight[robot.id]) - 1e-9
        assert length == pytest.approx(cost, rel=0.015, abs=1e-9)


def test_few_waypoints(solved: tuple[Problem, Plan, FreeSpace]) -> None:
    """Smoothing leaves few via points (under 3 per leg), none of them removable."""
    from mrta import _grid_kernels as kernels

    p, plan, space = solved
    wps = plan_waypoints(p, plan, space)
    blocked = np.ascontiguousarray(space.blocked)
    num_via = num_legs = 0
    for pts in wps.values():
        num_legs += sum(w.kind != "via" for w in pts) - 1
        for prev, w, nxt in zip(pts[:-2], pts[1:-1], pts[2:], strict=True):
            if w.kind != "via":
                continue
            num_via += 1
            (u0, v0), (u1, v1) = space.grid.to_cells(np.array([prev.xy, nxt.xy]))
            assert not kernels.visible(blocked, u0, v0, u1, v1), "a via point could be dropped"
    assert 0 < num_via < 3 * num_legs


def test_free_line_needs_no_via() -> None:
    """When the straight line between two stops is free, no via point is added."""
    space = default_map().inflate()
    path = shortest_path(space, (0.0, 0.0), (4.0, 1.0))
    assert path.tolist() == [[0.0, 0.0], [4.0, 1.0]]


def test_shortest_path_ends_exactly_at_the_stops() -> None:
    """A path around a rack starts and ends at the exact points, off the cell centres."""
    space = default_map().inflate()
    a, b = (0.512, 4.013), (2.931, 4.377)  # rack x 1.4..2.0 in between
    path = shortest_path(space, a, b)
    assert tuple(path[0]) == a and tuple(path[-1]) == b and len(path) >= 4
    assert_collision_free(space, [tuple(q) for q in path])


def test_unreachable_stop_names_robot_and_task() -> None:
    """A plan sending a robot to a task in another room fails, naming both."""
    grid = read_map(DATA / "good" / "map_two_rooms.yaml")
    p = Problem((Robot("r0", (0.5, 0.5)),), (Task("t9", (3.0, 0.3), (3.9, 1.8)),))
    with pytest.raises(UnreachableError, match=r"robot 'r0' cannot drive .* pickup of task 't9'"):
        plan_waypoints(p, Plan({"r0": ["t9"]}), grid)


def test_radius_without_map_is_an_error() -> None:
    """robot_radius means nothing without a map."""
    p = Problem((Robot("r0", (0.0, 0.0)),), ())
    with pytest.raises(InputError, match="only with a map"):
        plan_waypoints(p, Plan({}), robot_radius=0.2)


def test_stop_in_obstacle_is_an_error() -> None:
    """With a map, a stop inside an obstacle is rejected before any path is searched."""
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[10:20, 10:20] = True
    grid = OccupancyGrid.from_blocked(blocked, 0.1)
    p = Problem((Robot("r0", (0.5, 0.5)),), (Task("t0", (1.5, 1.5), (3.0, 3.0)),))
    with pytest.raises(InputError, match="task 't0': pickup"):
        plan_waypoints(p, Plan({"r0": ["t0"]}), grid)


def test_route_picture_with_map(tmp_path: Path, solved: tuple[Problem, Plan, FreeSpace]) -> None:
    """The route picture draws the map and the real paths (a non-trivial PNG)."""
    from mrta.plotting import plot_routes

    p, plan, space = solved
    out = tmp_path / "routes.png"
    plot_routes(p, plan, out, grid=space, waypoints=plan_waypoints(p, plan, space))
    assert out.stat().st_size > 20_000
