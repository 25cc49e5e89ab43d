"""The compiled grid kernels on hand-made grids (the geodesic tests use them on maps)."""

from __future__ import annotations

import itertools

import numpy as np

from mrta import _grid_kernels as kernels

# 5 x 5 cells, a wall in column 2 from row 0 to row 3 (row 4 is the gap)
BLOCKED = np.zeros((5, 5), dtype=np.bool_)
BLOCKED[0:4, 2] = True


def test_line_of_sight_stops_at_blocked_cells_and_diagonal_gaps() -> None:
    """A segment crossing the wall is not visible; one along a free column is."""
    assert kernels.visible(BLOCKED, 0.5, 0.5, 0.5, 4.5)
    assert not kernels.visible(BLOCKED, 0.5, 0.5, 4.5, 0.5)
    assert kernels.visible(BLOCKED, 0.5, 4.5, 4.5, 4.5)  # through the gap row
    diagonal = np.array([[False, True], [True, False]])
    assert not kernels.visible(diagonal, 0.0, 0.0, 2.0, 2.0)  # no slipping between corners
    assert not kernels.visible(BLOCKED, -1.0, 0.5, 0.5, 0.5)  # off the grid


def test_astar_goes_round_the_wall_without_cutting_corners() -> None:
    """The path joins start and goal through free cells, each step 8-connected and legal."""
    path = kernels.astar(BLOCKED, 0, 0, 0, 4)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (0, 4)
    assert not BLOCKED[path[:, 0], path[:, 1]].any()
    steps = np.diff(path, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all()
    for (r, c), (dr, dc) in zip(path[:-1], steps, strict=True):
        if dr and dc:  # a diagonal step needs both side cells free
            assert not BLOCKED[r + dr, c] and not BLOCKED[r, c + dc]
    assert (path[:, 0] == 4).any()  # it went through the gap


def test_astar_reports_an_unreachable_goal_with_an_empty_path() -> None:
    """A goal sealed off by walls gives an empty path."""
    sealed = np.zeros((3, 3), dtype=np.bool_)
    sealed[:, 1] = True
    assert kernels.astar(sealed, 0, 0, 0, 2).shape[0] == 0


def test_shortcut_keeps_only_the_corner_of_an_l_shaped_path() -> None:
    """A straight run collapses to its ends; the corner round the wall stays."""
    u = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 1.5, 2.5, 3.5, 4.5])
    v = np.array([0.5, 1.5, 2.5, 3.5, 4.5, 4.5, 4.5, 4.5, 4.5])
    keep = kernels.shortcut(BLOCKED, u, v)
    assert keep[0] == 0 and keep[-1] == len(u) - 1
    assert len(keep) < len(u)
    for a, b in itertools.pairwise(keep):
        assert kernels.visible(BLOCKED, u[a], v[a], u[b], v[b])
