"""Obstacle-aware (geodesic) distances on an occupancy grid.

The geodesic distance between two points is the length of the shortest path
a robot's centre can drive between them without entering an inflated
obstacle (:func:`mrta.maps.inflate`). :func:`geodesic_costs` turns it into the
same ``S``, ``T``, ``L`` matrices as :func:`mrta.costs.euclidean_costs`, so
every solver plans on it unchanged.

Method (see ``benchmarks/geodesic_accuracy.py`` for the measurements behind
the choice): second-order **fast marching** (the eikonal equation
``|grad T| = 1`` on the free cells, compiled with numba) from each pickup,
rather than Dijkstra on an 8-connected grid. Dijkstra measures octile, not
Euclidean, length: a 22.5-degree straight line comes out 8% too long however
fine the grid, while fast marching converges to the true length. Details:

- *Only the needed searches*: the map is symmetric, so one march from pickup
  ``p_k`` gives ``S[i, k] = c(s_i, p_k)`` for every start, ``T[j, k] =
  c(d_j, p_k)`` for every drop-off and ``L[k] = c(p_k, d_k)``: ``m``
  marches in all.
- *Points are not cell centres*: cells within 8 cells of the source and in
  its line of sight start at their exact distance; the field is then
  interpolated bilinearly at each target (over the stencil cells connected to
  the target's cell).
- *Exact where possible*: a pair whose straight segment crosses only free
  cells gets its Euclidean length exactly, and no entry is ever below the
  Euclidean distance (``max(geodesic, euclidean)``).
- *Bounded memory*: one distance field per thread at a time; sources run in
  chunks, so memory is the matrices plus ``O(cells)``.

Errors: fast marching's own error is below 0.5% of the distance on open
ground (``benchmarks/geodesic_accuracy.py``), and paths that hug a corner
come out up to about half a cell longer or shorter than the ideal one,
because obstacles are resolved to cells. With a robot radius, the free cells
keep the radius from the walls everywhere (:func:`mrta.maps.inflate`), which
leaves up to one cell less room beside each obstacle than the exact
clearance would: a distance is that of a path with at least, not exactly,
the radius to spare.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from mrta import _grid_kernels as kernels
from mrta.costs import (
    CostMatrices,
    check_stop_memory,
    matrix_dtype,
    open_ends,
    stop_points,
)
from mrta.errors import UnreachableError
from mrta.maps import FreeSpace, OccupancyGrid, as_free_space
from mrta.problem import Problem

#: Cells within this many cell sides of a source start at their exact distance.
SEED_RADIUS_CELLS = 8.0
#: Sources handed to the compiled kernel at once (bounds memory, drives the progress bar).
CHUNK_SOURCES = 64


def check_points(problem: Problem, space: FreeSpace) -> None:
    """Raise :class:`~mrta.errors.InputError` for a start, pickup or drop-off a robot cannot occupy.

    The message names the robot or task, the point and why: off the map, in
    an obstacle, in unknown space or within the inflation radius.
    """
    for robot in problem.robots:
        space.check_point(robot.start, f"robot {robot.id!r}: start")
    for task in problem.tasks:
        space.check_point(task.pickup, f"task {task.id!r}: pickup")
        space.check_point(task.dropoff, f"task {task.id!r}: drop-off")


def _distances(
    space: FreeSpace,
    sources: np.ndarray,
    targets: np.ndarray,
    *,
    exact_visible: bool = True,
    progress: bool = False,
) -> np.ndarray:
    """``(len(sources), len(targets))`` geodesic distances in metres (points already checked)."""
    grid = space.grid
    blocked = np.ascontiguousarray(space.blocked, dtype=np.bool_)
    sources = np.asarray(sources, dtype=float).reshape(-1, 2)
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    src = grid.to_cells(sources)
    tgt = grid.to_cells(targets)
    out = np.empty((len(src), len(tgt)))
    if len(src) == 0 or len(tgt) == 0:
        return out
    idx, wts = kernels.target_stencils(blocked, tgt[:, 0], tgt[:, 1])
    tu = np.ascontiguousarray(tgt[:, 0])
    tv = np.ascontiguousarray(tgt[:, 1])
    starts = range(0, len(src), CHUNK_SOURCES)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(src), desc="geodesic distances", unit="source", leave=False)
    try:
        for a in starts:
            b = min(a + CHUNK_SOURCES, len(src))
            block = np.empty((b - a, len(tgt)))
            kernels.geodesic_block(
                blocked,
                np.ascontiguousarray(src[a:b, 0]),
                np.ascontiguousarray(src[a:b, 1]),
                tu,
                tv,
                idx,
                wts,
                SEED_RADIUS_CELLS,
                exact_visible,
                numba.get_num_threads(),
                block,
            )
            # Straight-line distances computed as euclidean_costs does, so that
            # visible pairs match it bit for bit and no entry falls below it.
            straight = np.linalg.norm(targets[None, :, :] - sources[a:b, None, :], axis=2)
            out[a:b] = np.where(block < 0, straight, np.maximum(block * grid.resolution, straight))
            if bar is not None:
                bar.update(b - a)
    finally:
        if bar is not None:
            bar.close()
    return out


def geodesic_costs(
    problem: Problem,
    grid: OccupancyGrid | FreeSpace,
    *,
    robot_radius: float | None = None,
    safety_margin: float | None = None,
    exact_visible: bool = True,
    progress: bool = False,
) -> CostMatrices:
    """Cost matrices of ``problem`` on shortest collision-free paths over ``grid``.

    Parameters
    ----------
    problem
        The instance; every point must lie in free space.
    grid
        The map, inflated here by ``robot_radius + safety_margin``, or an
        already inflated :class:`~mrta.maps.FreeSpace`.
    robot_radius, safety_margin
        Inflation in metres (defaults 0.105, TurtleBot3 Burger, and 0).
    exact_visible
        Give pairs in each other's line of sight their exact straight-line
        distance (default). Off, every entry comes from fast marching (used to
        measure its error).
    progress
        Show a progress bar on stderr.

    Returns
    -------
    CostMatrices
        ``metric="geodesic"``. ``S[i, j]`` is infinite where robot ``i``
        cannot reach task ``j`` (every solver must respect it); ``T[j, k]`` is
        infinite between tasks in separate regions; ``T[k, k] = L[k]``.

    Raises
    ------
    InputError
        If a start, pickup or drop-off is off the map or inside an (inflated)
        obstacle or unknown space; the message names the point.
    UnreachableError
        If a task's drop-off cannot be reached from its pickup, or no robot
        can reach its pickup.

    Examples
    --------
    A 4 m wall between a robot and its task: the robot drives around it.

    >>> import numpy as np
    >>> from mrta.problem import Robot, Task
    >>> blocked = np.zeros((100, 100), bool)
    >>> blocked[:80, 48:52] = True                    # x 2.4..2.6 m, y 0..4 m
    >>> grid = OccupancyGrid.from_blocked(blocked, 0.05)
    >>> p = Problem([Robot("r0", (1.0, 1.0))], [Task("t0", (4.0, 1.0), (1.0, 4.5))])
    >>> c = geodesic_costs(p, grid, robot_radius=0.0)
    >>> round(float(c.S[0, 0]), 2), float(np.hypot(3.0, 0.0))
    (6.89, 3.0)
    """
    space = as_free_space(grid, robot_radius, safety_margin)
    check_points(problem, space)
    if not problem.is_classic:
        return _stop_costs(problem, space, exact_visible=exact_visible, progress=progress)
    starts, pickups, dropoffs = problem.starts(), problem.pickups(), problem.dropoffs()
    n, m = problem.num_robots, problem.num_tasks
    targets = np.vstack([starts, dropoffs])
    # One search per pickup (columns): the map is symmetric, c(a, b) == c(b, a).
    cols = _distances(space, pickups, targets, exact_visible=exact_visible, progress=progress)
    S = np.ascontiguousarray(cols[:, :n].T)
    L = np.diag(cols[:, n:]).copy() if m else np.zeros(0)
    # T in the dtype euclidean_costs uses at this size, copied once and the
    # float64 columns dropped, so the peak is one float64 matrix plus T
    T: np.ndarray = np.ascontiguousarray(cols[:, n:].T, dtype=matrix_dtype(m))
    del cols
    _check_reachable(problem, S, L)
    return CostMatrices(S, T, L, metric="geodesic")


def _stop_costs(
    problem: Problem, space: FreeSpace, *, exact_visible: bool, progress: bool
) -> CostMatrices:
    """Geodesic costs with the stop matrix ``D`` (the full model), S, T, L taken from it."""
    for robot in problem.robots:
        if robot.end is not None:
            space.check_point(robot.end, f"robot {robot.id!r}: end")
    n, m = problem.num_robots, problem.num_tasks
    check_stop_memory(n, m)
    pts = stop_points(problem)
    D = _distances(space, pts, pts, exact_visible=exact_visible, progress=progress)
    D = open_ends(problem, np.minimum(D, D.T))  # the map is symmetric; one value per pair
    S = np.ascontiguousarray(D[2 * m : 2 * m + n, :m])
    T: np.ndarray = np.ascontiguousarray(D[m : 2 * m, :m], dtype=matrix_dtype(m))
    L = np.ascontiguousarray(np.diag(D[:m, m : 2 * m]))
    _check_reachable(problem, S, L)
    return CostMatrices(S, T, L, metric="geodesic", D=D)


def _check_reachable(problem: Problem, S: np.ndarray, L: np.ndarray) -> None:
    problems = []
    for j, task in enumerate(problem.tasks):
        if not math.isfinite(L[j]):
            problems.append(
                f"task {task.id!r}: its drop-off {task.dropoff} cannot be reached from its "
                f"pickup {task.pickup} on the map"
            )
        elif not np.isfinite(S[:, j]).any():
            problems.append(
                f"task {task.id!r}: no robot can reach its pickup {task.pickup} on the map"
            )
    if problems:
        more = f" (and {len(problems) - 1} more unreachable task(s))" if len(problems) > 1 else ""
        raise UnreachableError(problems[0] + more)


def geodesic_distance(
    space: FreeSpace, a: tuple[float, float], b: tuple[float, float], *, exact_visible: bool = True
) -> float:
    """Geodesic distance in metres between two points (``inf`` if walled off).

    Raises
    ------
    InputError
        If either point is off the map or in an obstacle.
    """
    space.check_point(a, "point a")
    space.check_point(b, "point b")
    d = _distances(space, np.array([a], float), np.array([b], float), exact_visible=exact_visible)
    return float(d[0, 0])


def distance_field(space: FreeSpace, source: tuple[float, float]) -> np.ndarray:
    """Geodesic distance in metres from ``source`` to every cell centre (``inf`` where blocked).

    Row 0 is the bottom row, as in :class:`~mrta.maps.OccupancyGrid`.
    """
    space.check_point(source, "source")
    grid = space.grid
    blocked = np.ascontiguousarray(space.blocked, dtype=np.bool_)
    flat, Wp = kernels.pad(blocked)
    buf = kernels.MarchBuffers(flat.shape[0], SEED_RADIUS_CELLS)
    su, sv = grid.to_cells(np.array(source, float))[0]
    seeds, seed_values = kernels.point_seeds(blocked, su, sv, SEED_RADIUS_CELLS)
    dist = buf.march(flat, Wp, seeds, seed_values)
    p = kernels.PAD
    field = dist.reshape(grid.height + 2 * p, grid.width + 2 * p)[p:-p, p:-p]
    return np.asarray(field * grid.resolution)


def shortest_path(space: FreeSpace, a: tuple[float, float], b: tuple[float, float]) -> np.ndarray:
    """A short collision-free path from ``a`` to ``b`` as ``(k, 2)`` points in metres.

    The shortest 8-connected cell path (no corner cutting) is pulled taut by
    line-of-sight shortcuts on the inflated grid, so it turns only near
    obstacle corners. The first and last points are ``a`` and ``b`` exactly;
    every segment crosses free cells only.

    Raises
    ------
    InputError
        If either point is off the map or in an obstacle.
    UnreachableError
        If ``b`` cannot be reached from ``a``.
    """
    space.check_point(a, "path start")
    space.check_point(b, "path end")
    grid = space.grid
    blocked = np.ascontiguousarray(space.blocked, dtype=np.bool_)
    (ua, va), (ub, vb) = grid.to_cells(np.array([a, b], float))
    if kernels.visible(blocked, ua, va, ub, vb):
        return np.array([a, b], dtype=float)
    ra, ca = grid.cell_of(*a)
    rb, cb = grid.cell_of(*b)
    cells = kernels.astar(blocked, ra, ca, rb, cb)
    if len(cells) == 0:
        raise UnreachableError(f"no collision-free path from {a} to {b} on the map")
    uv = np.column_stack([cells[:, 1] + 0.5, cells[:, 0] + 0.5]).astype(float)
    uv[0] = (ua, va)
    uv[-1] = (ub, vb)
    # Pull taut twice: the second pass over the kept points drops corners that
    # the first, walking cell by cell, kept too early.
    for _ in range(2):
        keep = kernels.shortcut(
            blocked, np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1])
        )
        uv = uv[keep]
    pts = grid.to_world(uv)
    pts[0], pts[-1] = a, b
    return pts
