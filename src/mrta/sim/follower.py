"""A Nav2-like path follower: rotate towards the path, then regulated pure pursuit.

Pure functions on plain floats, called once per robot and step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mrta.sim.config import SimConfig


def wrap_angle(a: float) -> float:
    """``a`` wrapped to ``[-pi, pi)``.

    Examples
    --------
    >>> round(wrap_angle(3 * math.pi / 2), 6)
    -1.570796
    """
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Leg:
    """One leg of a route: a polyline that ends at a stop (pickup or drop-off).

    ``points`` is ``(k, 2)`` with ``k >= 2``; ``cum[i]`` is the arc length at
    ``points[i]``; ``length`` (set from ``cum``) is the arc length of the leg in metres.
    """

    points: np.ndarray
    cum: np.ndarray
    kind: str
    task: str
    length: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", float(self.cum[-1]))

    @classmethod
    def through(cls, pts: list[tuple[float, float]], kind: str, task: str) -> Leg:
        """The leg through ``pts`` (repeated points dropped)."""
        kept = [pts[0]]
        for p in pts[1:]:
            if math.hypot(p[0] - kept[-1][0], p[1] - kept[-1][1]) > 1e-9:
                kept.append(p)
        if len(kept) == 1:
            kept.append(kept[0])
        arr = np.array(kept, dtype=float)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(arr, axis=0).T))])
        arr.setflags(write=False)
        cum.setflags(write=False)
        return cls(arr, cum, kind, task)

    @property
    def goal(self) -> tuple[float, float]:
        """The stop at the end of the leg."""
        return float(self.points[-1, 0]), float(self.points[-1, 1])

    def point_at(self, s: float) -> tuple[float, float]:
        """The point at arc length ``s`` (clipped to the leg)."""
        if s <= 0:
            return float(self.points[0, 0]), float(self.points[0, 1])
        if s >= self.length:
            return self.goal
        k = int(np.searchsorted(self.cum, s, side="right")) - 1
        seg = self.cum[k + 1] - self.cum[k]
        f = (s - self.cum[k]) / seg if seg > 0 else 0.0
        a, b = self.points[k], self.points[k + 1]
        return float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1]))

    def next_corner(self, s: float) -> int | None:
        """Index of the first interior vertex beyond arc length ``s``, if any."""
        k = int(np.searchsorted(self.cum, s + 1e-9, side="right"))
        return k if k < len(self.points) - 1 else None

    def project(self, x: float, y: float, s_lo: float, s_hi: float) -> float:
        """Arc length of the point of the leg nearest ``(x, y)`` with ``s`` in ``[s_lo, s_hi]``."""
        best_s, best_d = s_lo, math.inf
        for k in range(len(self.points) - 1):
            c0, c1 = float(self.cum[k]), float(self.cum[k + 1])
            if c1 < s_lo or c0 > s_hi:
                continue
            ax, ay = self.points[k]
            bx, by = self.points[k + 1]
            dx, dy = bx - ax, by - ay
            seg2 = dx * dx + dy * dy
            f = ((x - ax) * dx + (y - ay) * dy) / seg2 if seg2 > 0 else 0.0
            s = min(max(c0 + f * (c1 - c0), s_lo, c0), min(s_hi, c1))
            px, py = self.point_at(s)
            d = (px - x) ** 2 + (py - y) ** 2
            if d < best_d:
                best_s, best_d = s, d
        return best_s


def drive_command(
    x: float,
    y: float,
    yaw: float,
    target: tuple[float, float],
    dist_to_stop: float,
    max_speed: float,
    cfg: SimConfig,
    rotate_threshold: float | None = None,
) -> tuple[float, float]:
    """Velocity ``(v, w)`` that steers a robot at ``(x, y, yaw)`` towards ``target``.

    Turns in place while the heading error exceeds ``rotate_threshold``
    (``cfg.rotate_threshold`` unless given: a straight move off the path is
    driven with a tighter one, so that the arc stays on the checked line);
    otherwise follows the pure-pursuit arc through ``target`` at ``max_speed``,
    slowed linearly within ``cfg.approach_dist`` of the stop (``dist_to_stop``
    metres away) and limited so the arc respects ``cfg.max_angular``.

    Examples
    --------
    >>> cfg = SimConfig()
    >>> drive_command(0, 0, 0, (1, 0), 5.0, 0.22, cfg)
    (0.22, 0.0)
    >>> v, w = drive_command(0, 0, 0, (0, 1), 5.0, 0.22, cfg)  # 90 degrees off: turn first
    >>> v, w > 0
    (0.0, True)
    """
    dx, dy = target[0] - x, target[1] - y
    ld = math.hypot(dx, dy)
    if ld < 1e-9:
        return 0.0, 0.0
    alpha = wrap_angle(math.atan2(dy, dx) - yaw)
    if abs(alpha) > (cfg.rotate_threshold if rotate_threshold is None else rotate_threshold):
        # decelerate the turn so it ends on the heading instead of overshooting
        w = min(
            cfg.rotate_speed, math.sqrt(2 * cfg.angular_accel * abs(alpha)), abs(alpha) / cfg.dt
        )
        return 0.0, math.copysign(w, alpha)
    v = max_speed
    if dist_to_stop < cfg.approach_dist:
        v = max(cfg.min_approach_speed, max_speed * dist_to_stop / cfg.approach_dist)
    v = min(v, max_speed, max(dist_to_stop, 0.0) / cfg.dt)
    curvature = 2.0 * math.sin(alpha) / ld
    w = v * curvature
    if abs(w) > cfg.max_angular:
        v = cfg.max_angular / abs(curvature)
        w = math.copysign(cfg.max_angular, curvature)
    return v, w
