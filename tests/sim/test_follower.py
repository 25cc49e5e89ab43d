"""The Nav2-like follower: legs, projection, rotate-then-pursue commands."""

from __future__ import annotations

import math

import pytest

from mrta.sim import SimConfig
from mrta.sim.follower import Leg, drive_command, wrap_angle


def test_leg_geometry() -> None:
    """A bent leg has the right length, points along it and projections onto it."""
    leg = Leg.through([(0, 0), (2, 0), (2, 0), (2, 1)], "pickup", "t0")
    assert leg.length == pytest.approx(3.0)
    assert len(leg.points) == 3  # the repeated point is dropped
    assert leg.point_at(2.5) == pytest.approx((2.0, 0.5))
    assert leg.point_at(-1) == (0.0, 0.0) and leg.point_at(9) == (2.0, 1.0)
    assert leg.project(1.0, 0.3, 0.0, 3.0) == pytest.approx(1.0)
    assert leg.project(2.4, 0.6, 0.0, 3.0) == pytest.approx(2.6)
    assert leg.project(1.0, 0.3, 1.5, 3.0) == pytest.approx(1.5)  # window respected


def test_turns_in_place_when_heading_is_far_off() -> None:
    """Beyond the rotate threshold the command is a pure turn towards the target."""
    cfg = SimConfig()
    v, w = drive_command(0, 0, 0, (-1, 0.1), 5.0, 0.22, cfg)
    assert v == 0 and 0 < w <= cfg.rotate_speed
    v, w = drive_command(0, 0, 0, (-1, -0.1), 5.0, 0.22, cfg)
    assert v == 0 and w < 0


def test_pure_pursuit_arc_and_limits() -> None:
    """Within the threshold it drives at top speed on the arc through the target."""
    cfg = SimConfig()
    v, w = drive_command(0, 0, 0, (0.4, 0.1), 5.0, 0.22, cfg)
    ld = math.hypot(0.4, 0.1)
    assert v == pytest.approx(0.22)
    assert w == pytest.approx(0.22 * 2 * math.sin(math.atan2(0.1, 0.4)) / ld)
    # near the stop it slows down, but not below the minimum approach speed
    v_near, _ = drive_command(0, 0, 0, (0.1, 0), 0.1, 0.22, cfg)
    assert cfg.min_approach_speed <= v_near < 0.22
    # a tight arc is slowed so the turn rate stays within max_angular
    v_tight, w_tight = drive_command(0, 0, 0, (0.04, 0.0118), 5.0, 0.22, cfg)
    assert abs(w_tight) == pytest.approx(cfg.max_angular) and v_tight < 0.22


def test_wrap_angle_range() -> None:
    """Angles wrap into [-pi, pi)."""
    for a in (-10.0, -math.pi, 0.0, 3.0, 7.0, 100.0):
        b = wrap_angle(a)
        assert -math.pi <= b < math.pi
        assert math.isclose(math.cos(a), math.cos(b), abs_tol=1e-9)
