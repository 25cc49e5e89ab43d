"""The simulator's world: obstacle grids, their rectangles, and the ir-sim wrapper."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mrta.errors import InputError
from mrta.sim.world import IrsimWorld, SimObstacles, cell_rectangles

WALL = SimObstacles(np.array([[0, 1, 0], [0, 1, 0]], dtype=bool), 1.0, (0.0, 0.0))


def test_obstacles_are_frozen_and_validated() -> None:
    """The grid is made read-only; empty grids and bad resolutions are refused."""
    assert not WALL.occupied.flags.writeable
    assert WALL.extent == (0.0, 3.0, 0.0, 2.0)
    with pytest.raises(InputError, match="non-empty 2-D"):
        SimObstacles(np.zeros((0, 3), dtype=bool), 1.0)
    with pytest.raises(InputError, match="resolution must be positive"):
        SimObstacles(np.zeros((2, 2), dtype=bool), 0.0)


def test_free_points_and_segments_keep_their_clearance() -> None:
    """A point is free when its disc misses every occupied square; off the grid is free."""
    assert WALL.is_free(0.5, 1.0)
    assert not WALL.is_free(1.5, 1.0)
    assert WALL.is_free(0.5, 1.0, clearance=0.49)
    assert not WALL.is_free(0.5, 1.0, clearance=0.5)  # exactly at the clearance counts as touching
    assert WALL.is_free(-5.0, 1.0)
    assert WALL.segment_is_free((0.2, 0.2), (0.2, 1.8), clearance=0.1)
    assert not WALL.segment_is_free((0.5, 1.0), (2.5, 1.0))


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 7), st.integers(1, 7))))
def test_rectangles_cover_exactly_the_occupied_cells(occupied: np.ndarray) -> None:
    """The rectangles do not overlap and their union is the set of occupied cells."""
    cover = np.zeros(occupied.shape, dtype=int)
    for r0, r1, c0, c1 in cell_rectangles(occupied):
        assert r0 < r1 and c0 < c1
        cover[r0:r1, c0:c1] += 1
    assert (cover == occupied.astype(int)).all()


def test_irsim_world_moves_robots_under_their_limits() -> None:
    """A forward command moves a robot along its heading, clipped to its top speed."""
    world = IrsimWorld(
        [(0.0, 0.0, 0.0), (3.0, 3.0, np.pi / 2)],
        [0.22, 0.1],
        radius=0.105,
        max_angular=2.84,
        accel=100.0,
        angular_accel=100.0,
        dt=0.1,
        bounds=(-1.0, 5.0, -1.0, 5.0),
        obstacles=SimObstacles(np.zeros((2, 2), dtype=bool), 1.0),
    )
    try:
        for _ in range(10):
            world.step(np.array([[1.0, 0.0], [1.0, 0.0]]))
        states = world.states()
        assert states[0, 0] == pytest.approx(0.22, abs=0.03) and abs(states[0, 1]) < 1e-6
        assert states[1, 1] == pytest.approx(3.1, abs=0.02)
        assert world.velocities()[1, 0] == pytest.approx(0.1)
        assert world.contacts() == [set(), set()]
    finally:
        world.close()


def test_irsim_world_reports_contacts_between_robots() -> None:
    """Two overlapping bodies see each other as contacts."""
    world = IrsimWorld(
        [(0.0, 0.0, 0.0), (0.15, 0.0, 0.0)],
        [0.22, 0.22],
        radius=0.105,
        max_angular=2.84,
        accel=2.5,
        angular_accel=3.2,
        dt=0.1,
        bounds=(-1.0, 1.0, -1.0, 1.0),
    )
    try:
        world.step(np.zeros((2, 2)))
        assert world.contacts() == [{"robot:1"}, {"robot:0"}]
    finally:
        world.close()
