"""Simulator settings: defaults are TurtleBot3 Burger's, bad settings are refused."""

from __future__ import annotations

import math

import pytest

from mrta.errors import InputError
from mrta.sim.config import SimConfig


def test_values_are_stored_as_floats_and_the_lane_follows_the_radius() -> None:
    """Integers become floats; the lane's half width is 2 radius + margin."""
    cfg = SimConfig(dt=1, radius=0.2, lane_margin=0, safety_distance=1)
    assert isinstance(cfg.dt, float) and cfg.dt == 1.0
    assert cfg.lane_half_width == pytest.approx(0.4)
    assert SimConfig(start_yaw=None).start_yaw is None
    assert SimConfig(start_yaw=1).start_yaw == 1.0


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"dt": 0}, "'dt' must be > 0"),
        ({"dt": 2.0}, "'dt' must be at most 1 s"),
        ({"radius": float("nan")}, "'radius' must be > 0 and finite"),
        ({"dwell_pickup": -1}, "'dwell_pickup' must be >= 0"),
        ({"accel": True}, "'accel' must be a number"),
        ({"max_speed": "fast"}, "'max_speed' must be a number"),
        ({"start_yaw": math.inf}, "'start_yaw' must be finite"),
        ({"start_yaw": "north"}, "'start_yaw' must be a number"),
        ({"rotate_threshold": 3.2}, "'rotate_threshold' must be below pi"),
        ({"rotate_speed": 3.0}, "'rotate_speed' .* exceeds 'max_angular'"),
        ({"safety_distance": 0.2}, "'safety_distance' .* must exceed the robot diameter"),
    ],
)
def test_bad_settings_are_one_line_input_errors(settings: dict[str, object], message: str) -> None:
    """Each bad setting is named in the error."""
    with pytest.raises(InputError, match=message):
        SimConfig(**settings)  # type: ignore[arg-type]


def test_zero_is_allowed_where_it_means_none() -> None:
    """Dwells, lane margin and time margin may be 0."""
    cfg = SimConfig(dwell_pickup=0, dwell_dropoff=0, lane_margin=0, time_margin=0)
    assert (cfg.dwell_pickup, cfg.lane_margin, cfg.time_margin) == (0.0, 0.0, 0.0)
