"""Settings of the fleet simulator: robot limits, follower, conflicts, time bounds.

The defaults describe a TurtleBot3 Burger driven by a Nav2-like controller:

- body radius 0.105 m, at most 0.22 m/s and 2.84 rad/s, accelerations of
  2.5 m/s^2 and 3.2 rad/s^2 (the ``acc_lim_x`` / ``acc_lim_theta`` of the
  TurtleBot3 Burger Nav2 parameters);
- a regulated pure-pursuit follower: rotate in place towards the path while
  the heading error exceeds 0.3 rad (at Nav2's ``rotate_to_heading_angular_vel``
  of 1.8 rad/s), look ahead 0.4 m, slow down over the last 0.3 m before a stop
  to no less than 0.05 m/s, and count a pickup or drop-off reached within
  0.05 m. Nav2's own ``rotate_to_heading_min_angle`` is 0.785 rad; with it the
  first arc after a corner swings up to ~8 cm off the path, enough to touch a
  wall that the path passes at one robot radius (measured on the warehouse map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from mrta.errors import InputError
from mrta.limits import MAX_COORDINATE_M, MAX_DURATION_S, as_float

#: Smallest simulation step in seconds (ir-sim fails below ~1e-5 s; 1 ms is plenty).
MIN_DT_S = 1e-3

#: TurtleBot3 Burger body radius in metres.
BURGER_RADIUS_M = 0.105
#: TurtleBot3 Burger maximum angular speed in rad/s.
BURGER_MAX_ANGULAR_RPS = 2.84
#: TurtleBot3 Burger linear acceleration limit in m/s^2 (Nav2 ``acc_lim_x``).
BURGER_ACCEL_MPS2 = 2.5
#: TurtleBot3 Burger angular acceleration limit in rad/s^2 (Nav2 ``acc_lim_theta``).
BURGER_ANGULAR_ACCEL_RPS2 = 3.2


def _check_number(name: str, value: object, *, allow_zero: bool = False) -> float:
    v = as_float(value, f"simulation setting {name!r}")
    ok = math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"simulation setting {name!r} must be {bound} and finite, got {value}")
    return v


@dataclass(frozen=True)
class SimConfig:
    """Settings of :func:`mrta.sim.simulate` (all lengths in m, times in s).

    Parameters
    ----------
    dt
        Simulation step in seconds, in [:data:`MIN_DT_S`, 1].
    radius
        Robot body radius (every robot is a circle).
    max_speed
        Linear speed limit in m/s; ``None`` uses each robot's own ``speed``
        from the instance (0.22 m/s by default).
    max_angular
        Angular speed limit in rad/s.
    accel, angular_accel
        Linear (m/s^2) and angular (rad/s^2) acceleration limits.
    lookahead
        Pure-pursuit lookahead distance along the path.
    rotate_threshold
        Heading error (rad) above which the robot turns in place first.
    rotate_speed
        Angular speed (rad/s) of those in-place turns.
    goal_tolerance
        A pickup or drop-off counts as reached within this distance.
    approach_dist, min_approach_speed
        Within ``approach_dist`` of a stop the speed is scaled down linearly,
        but not below ``min_approach_speed``.
    dwell_pickup, dwell_dropoff
        Seconds a robot stands still at each pickup and each drop-off.
    safety_distance
        A robot stops (waits) when another robot is closer than this, centre
        to centre, ahead of it in its lane.
    lane_margin
        Extra side clearance: the lane is ``2 * radius + lane_margin`` wide on
        each side of the direction of travel.
    patience
        Seconds a robot waits for a standing robot before it drives around it,
        and seconds a yielding robot holds aside before it goes on.
    stuck_time
        A robot that gets no closer to finishing for this long (plus the
        longest dwell) is reported stuck and stops.
    start_yaw
        Heading (rad) every robot starts with; ``None`` faces its first stop.
    max_time
        Hard bound on simulated time; ``None`` means
        ``time_factor * (slowest planned robot time + its dwells) + time_margin``.
    time_factor, time_margin
        See ``max_time``.
    """

    dt: float = 0.1
    radius: float = BURGER_RADIUS_M
    max_speed: float | None = None
    max_angular: float = BURGER_MAX_ANGULAR_RPS
    accel: float = BURGER_ACCEL_MPS2
    angular_accel: float = BURGER_ANGULAR_ACCEL_RPS2
    lookahead: float = 0.4
    rotate_threshold: float = 0.3
    rotate_speed: float = 1.8
    goal_tolerance: float = 0.05
    approach_dist: float = 0.3
    min_approach_speed: float = 0.05
    dwell_pickup: float = 0.0
    dwell_dropoff: float = 0.0
    safety_distance: float = 0.5
    lane_margin: float = 0.1
    patience: float = 8.0
    stuck_time: float = 60.0
    start_yaw: float | None = 0.0
    max_time: float | None = None
    time_factor: float = 4.0
    time_margin: float = 120.0

    def __post_init__(self) -> None:
        zero_ok = {"dwell_pickup", "dwell_dropoff", "lane_margin", "time_margin"}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in ("max_speed", "max_time", "start_yaw"):
                continue
            if f.name == "start_yaw":
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise InputError(
                        f"simulation setting 'start_yaw' must be a number, got {value!r}"
                    )
                if not math.isfinite(value):
                    raise InputError(f"simulation setting 'start_yaw' must be finite, got {value}")
                object.__setattr__(self, f.name, float(value))
                continue
            object.__setattr__(
                self, f.name, _check_number(f.name, value, allow_zero=f.name in zero_ok)
            )
        if not MIN_DT_S <= self.dt <= 1.0:
            raise InputError(
                f"simulation setting 'dt' must lie in [{MIN_DT_S:g}, 1] s, got {self.dt:g}"
            )
        for name in ("dwell_pickup", "dwell_dropoff", "max_time", "stuck_time", "patience"):
            value = getattr(self, name)
            if value is not None and value > MAX_DURATION_S:
                raise InputError(
                    f"simulation setting {name!r} must be at most {MAX_DURATION_S:g} s "
                    f"(about a year), got {value:g}"
                )
        for name in ("radius", "max_speed", "accel", "lookahead", "safety_distance"):
            value = getattr(self, name)
            if value is not None and value > MAX_COORDINATE_M:
                raise InputError(
                    f"simulation setting {name!r} must be at most {MAX_COORDINATE_M:g}, "
                    f"got {value:g}"
                )
        if self.rotate_threshold >= math.pi:
            raise InputError(
                "simulation setting 'rotate_threshold' must be below pi, "
                f"got {self.rotate_threshold}"
            )
        if self.rotate_speed > self.max_angular:
            raise InputError(
                f"simulation setting 'rotate_speed' ({self.rotate_speed}) exceeds "
                f"'max_angular' ({self.max_angular})"
            )
        if self.safety_distance <= 2 * self.radius:
            raise InputError(
                f"simulation setting 'safety_distance' ({self.safety_distance}) must exceed "
                f"the robot diameter ({2 * self.radius})"
            )

    @property
    def lane_half_width(self) -> float:
        """Half width of the lane ahead in which another robot blocks, in metres."""
        return 2 * self.radius + self.lane_margin
