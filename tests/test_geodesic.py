"""Geodesic cost matrices: bounds, known detours, reachability, every solver on infinities."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse import csgraph

from mrta.costs import euclidean_costs
from mrta.errors import InputError, UnreachableError
from mrta.generate import paper_scenario
from mrta.geodesic import distance_field, geodesic_costs, geodesic_distance
from mrta.maps import OccupancyGrid, default_map, read_map
from mrta.problem import Problem, Robot, Task, read_instance
from mrta.result import solve
from mrta.solvers import SOLVERS

DATA = Path(__file__).parent / "data"
RES = 0.05

#: Fast marching's own error on open ground (benchmarks/geodesic_accuracy.py measures
#: at most 0.19%); the tests allow 0.5%.
OPEN_GROUND_REL_ERROR = 0.005


def wall_map() -> OccupancyGrid:
    """6 m x 4 m, 0.05 m cells, a wall x 2.9..3.1 m from y 0 to 3 m (gap above it)."""
    blocked = np.zeros((80, 120), dtype=bool)
    blocked[0:60, 58:62] = True
    return OccupancyGrid.from_blocked(blocked, RES)


def two_rooms() -> OccupancyGrid:
    """The test map with two rooms split by a full wall, and a closed box in the right one."""
    return read_map(DATA / "good" / "map_two_rooms.yaml")


def test_geodesic_never_below_euclidean() -> None:
    """Every S, T and L entry is at least the straight-line distance (default map, 30 tasks)."""
    p = paper_scenario(30, seed=4, grid=default_map())
    e = euclidean_costs(p)
    for exact in (True, False):
        g = geodesic_costs(p, default_map(), exact_visible=exact)
        assert g.metric == "geodesic"
        for name in ("S", "T", "L"):
            assert (getattr(g, name) >= getattr(e, name) - 1e-12).all(), name
    # Obstacles in the way make many pairs strictly longer.
    assert (g.T > e.T + 0.1).mean() > 0.2


def test_empty_map_equals_euclidean() -> None:
    """On an empty map geodesic == Euclidean: exactly by line of sight, to 0.5% by marching."""
    grid = OccupancyGrid.from_blocked(np.zeros((200, 300), dtype=bool), RES)
    rng = np.random.default_rng(1)
    pts = rng.random((25, 2)) * [15.0, 10.0]
    robots = [Robot(f"r{i}", tuple(pts[i])) for i in range(5)]
    tasks = [Task(f"t{j}", tuple(pts[5 + 2 * j]), tuple(pts[6 + 2 * j])) for j in range(10)]
    p = Problem(tuple(robots), tuple(tasks))
    e = euclidean_costs(p)
    g = geodesic_costs(p, grid)
    assert np.array_equal(g.S, e.S) and np.array_equal(g.T, e.T) and np.array_equal(g.L, e.L)
    f = geodesic_costs(p, grid, exact_visible=False)
    for name in ("S", "T", "L"):
        a, b = getattr(f, name), getattr(e, name)
        assert np.all(np.abs(a - b) <= OPEN_GROUND_REL_ERROR * b + 1e-9), name


def test_wall_gives_known_detour() -> None:
    """Around a wall the distance is the path over its corners, to within a cell per corner."""
    space = wall_map().inflate(0.0)
    a, b = (1.0, 1.0), (5.0, 1.0)
    # Around the corners (2.9, 3.0) and (3.1, 3.0) of the free space.
    truth = 2 * math.hypot(1.9, 2.0) + 0.2
    got = geodesic_distance(space, a, b)
    assert truth <= got <= truth + 2 * RES
    assert got > math.dist(a, b) + 1.5
    # The same wall in the cost matrices, both ways round (the map is symmetric).
    p = Problem((Robot("r0", a),), (Task("t0", b, a),))
    c = geodesic_costs(p, space)
    assert c.S[0, 0] == pytest.approx(got) and c.L[0] == pytest.approx(got, rel=0.002)


def test_inflation_lengthens_the_detour() -> None:
    """Inflating the wall by 0.3 m makes the robot go around it farther (but not by more)."""
    a, b = (1.0, 1.0), (5.0, 1.0)
    thin = geodesic_distance(wall_map().inflate(0.0), a, b)
    fat = geodesic_distance(wall_map().inflate(0.3), a, b)
    # The inflated corner lies 0.3 m farther up and out: about 2 x 0.3 m more in all.
    assert thin + 0.3 < fat < thin + 0.8


def test_corridor_detour() -> None:
    """An S-shaped corridor: the distance follows it, not the straight line."""
    blocked = np.zeros((60, 100), dtype=bool)  # 5 m x 3 m
    blocked[0:40, 30:34] = True  # wall x 1.5..1.7, y 0..2 (gap above)
    blocked[20:60, 66:70] = True  # wall x 3.3..3.5, y 1..3 (gap below)
    space = OccupancyGrid.from_blocked(blocked, RES).inflate(0.0)
    a, b = (0.5, 0.5), (4.5, 2.5)
    corners = [(1.5, 2.0), (1.7, 2.0), (3.3, 1.0), (3.5, 1.0)]
    pts = [a, *corners, b]
    truth = sum(math.dist(p, q) for p, q in itertools.pairwise(pts))
    got = geodesic_distance(space, a, b)
    assert truth <= got <= truth + 4 * RES


def test_against_grid_dijkstra_bounds() -> None:
    """Independent check: an 8-connected Dijkstra path is longer, but by at most 8.3%."""
    grid = default_map()
    space = grid.inflate()
    blocked = space.blocked
    H, W = blocked.shape
    free = ~blocked
    index = -np.ones((H, W), dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    rows, cols, wts = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, c0 = np.nonzero(free)
        r1, c1 = r0 + dr, c0 + dc
        ok = (r1 < H) & (c1 >= 0) & (c1 < W)
        r0, c0, r1, c1 = r0[ok], c0[ok], r1[ok], c1[ok]
        ok = free[r1, c1] & ((dr == 0) | (dc == 0) | (free[r0, c1] & free[r1, c0]))
        rows.append(index[r0[ok], c0[ok]])
        cols.append(index[r1[ok], c1[ok]])
        wts.append(np.full(int(ok.sum()), RES * math.hypot(dr, dc)))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    num = int(free.sum())
    graph = sparse.csr_matrix((np.r_[w, w], (np.r_[r, c], np.r_[c, r])), shape=(num, num))
    p = paper_scenario(8, seed=2, grid=grid)
    g = geodesic_costs(p, space)
    centres = []
    for pt in np.vstack([p.starts(), p.pickups(), p.dropoffs()]):
        row, col = grid.cell_of(*pt)
        centres.append((index[row, col], np.array(grid.cell_centre(row, col)), pt))
    n, m = p.num_robots, p.num_tasks
    for k in range(m):
        src, cen, pt = centres[n + k]
        d = csgraph.dijkstra(graph, indices=src)
        for i in range(n):
            tgt, tcen, tpt = centres[i]
            snap = math.dist(pt, cen) + math.dist(tpt, tcen)
            # The octile path is a real path between the cell centres: an upper bound.
            assert g.S[i, k] <= d[tgt] + snap + 1e-9
            # Octile length overstates a path's length by at most 1 / cos(22.5 deg) = 8.24%.
            assert g.S[i, k] >= (d[tgt] - snap) / 1.0824 - 2 * RES


def test_symmetric_within_error() -> None:
    """c(a, b) and c(b, a) agree to 0.5%, which the one-search-per-pickup scheme relies on."""
    space = default_map().inflate()
    p = paper_scenario(6, seed=9, grid=default_map())
    for t in p.tasks:
        ab = geodesic_distance(space, t.pickup, t.dropoff, exact_visible=False)
        ba = geodesic_distance(space, t.dropoff, t.pickup, exact_visible=False)
        assert ab == pytest.approx(ba, rel=0.005)


def test_t_diagonal_is_l_and_read_only() -> None:
    """T[k, k] equals L[k] (the same search), and the matrices are read-only."""
    p = paper_scenario(10, seed=3, grid=default_map())
    c = geodesic_costs(p, default_map())
    assert np.array_equal(np.diag(c.T), c.L)
    with pytest.raises(ValueError, match="read-only"):
        c.S[0, 0] = 1.0


def test_distance_field() -> None:
    """The distance field is 0 at the source's cell, inf on blocked cells, grows away."""
    space = wall_map().inflate(0.0)
    f = distance_field(space, (1.025, 1.025))
    r, c = space.grid.cell_of(1.025, 1.025)
    assert f[r, c] == pytest.approx(0.0, abs=1e-12)
    assert np.isinf(f[space.blocked]).all() and np.isfinite(f[~space.blocked]).all()
    assert f[r, c + 10] == pytest.approx(0.5, rel=OPEN_GROUND_REL_ERROR)


def test_no_tasks() -> None:
    """A problem without tasks gives empty matrices (robot starts are still checked)."""
    p = Problem((Robot("r0", (0.0, 0.0)),), ())
    c = geodesic_costs(p, default_map())
    assert c.S.shape == (1, 0) and c.T.shape == (0, 0) and c.L.shape == (0,)
    with pytest.raises(InputError, match="outside the map"):
        geodesic_costs(Problem((Robot("r0", (20.0, 0.0)),), ()), default_map())


BAD_POINTS = {
    "task_inside_obstacle.json": "task 't3': pickup (1.7, 4) lies in an obstacle",
    "task_in_inflated_margin.json": (
        "task 't1': pickup (1.34, 4) lies in an obstacle (inflated by 0.105 m)"
    ),
    "dropoff_in_wall.json": "task 't2': drop-off (10.45, 3) lies in an obstacle",
    "robot_outside_map.json": "robot 'r0': start (12, 1) lies outside the map",
}


def test_every_bad_point_file_is_tested() -> None:
    """Every instance in tests/data/bad/on_map has a test case."""
    on_disk = {p.name for p in (DATA / "bad" / "on_map").glob("*.json")}
    assert on_disk == set(BAD_POINTS) | {
        "task_dropoff_walled_off.json",
        "task_no_robot_reaches.json",
    }


@pytest.mark.parametrize(("name", "message"), sorted(BAD_POINTS.items()))
def test_bad_point_gives_clear_error(name: str, message: str) -> None:
    """A start, pickup or drop-off a robot cannot occupy is an InputError naming it."""
    p = read_instance(DATA / "bad" / "on_map" / name)
    with pytest.raises(InputError) as info:
        geodesic_costs(p, default_map())
    assert str(info.value).startswith(message)


def test_margin_rejects_point_near_obstacle() -> None:
    """A point free at the robot radius is rejected once a safety margin is added."""
    p = Problem((Robot("r0", (0.0, 0.0)),), (Task("t0", (1.2, 4.0), (0.5, 1.0)),))
    geodesic_costs(p, default_map())  # 0.2 m from the rack: fine
    with pytest.raises(InputError, match=r"robot radius 0.105 m \+ margin 0.2 m"):
        geodesic_costs(p, default_map(), safety_margin=0.2)


def test_dropoff_walled_off_from_pickup() -> None:
    """A task whose drop-off lies in another room than its pickup is unreachable, by name."""
    p = read_instance(DATA / "bad" / "on_map" / "task_dropoff_walled_off.json")
    with pytest.raises(UnreachableError, match="task 't5': its drop-off"):
        geodesic_costs(p, two_rooms())


def test_task_no_robot_can_reach() -> None:
    """A task inside a closed box is unreachable from every robot, by name."""
    p = read_instance(DATA / "bad" / "on_map" / "task_no_robot_reaches.json")
    with pytest.raises(UnreachableError, match="task 't7': no robot can reach its pickup"):
        geodesic_costs(p, two_rooms())


def split_problem() -> Problem:
    """Two robots in two separate rooms, three tasks in each room."""
    robots = (Robot("left", (0.5, 0.5)), Robot("right", (3.8, 0.3)))
    tasks = tuple(
        [Task(f"l{j}", (0.3 + 0.4 * j, 1.5), (1.5, 0.3 + 0.4 * j)) for j in range(3)]
        + [Task(f"r{j}", (2.4 + 0.5 * j, 0.3), (2.5, 1.6 - 0.2 * j)) for j in range(3)]
    )
    return Problem(robots, tasks, "split")


def test_partial_reachability_gives_infinite_entries() -> None:
    """A task reachable by one robot only has infinite S for the others, and T across rooms."""
    c = geodesic_costs(split_problem(), two_rooms())
    assert np.isfinite(c.S[0, :3]).all() and np.isinf(c.S[0, 3:]).all()
    assert np.isinf(c.S[1, :3]).all() and np.isfinite(c.S[1, 3:]).all()
    assert np.isinf(c.T[:3, 3:]).all() and np.isinf(c.T[3:, :3]).all()
    assert np.isfinite(c.T[:3, :3]).all() and np.isfinite(c.L).all()


@pytest.mark.parametrize("solver", sorted(SOLVERS))
def test_every_solver_respects_infinite_costs(solver: str) -> None:
    """Each registered solver plans every task on a robot that can reach it."""
    p = split_problem()
    c = geodesic_costs(p, two_rooms())
    result = solve(p, solver, seed=1, costs=c, time_limit=10.0)
    assert math.isfinite(result.cost)
    assert sorted(result.plan.route("left")) == ["l0", "l1", "l2"]
    assert sorted(result.plan.route("right")) == ["r0", "r1", "r2"]
