"""Traffic rules of the fleet simulator: who waits, who yields, who drives around whom.

Each step, :meth:`Fleet.resolve` looks at the robots about to move:

- **Wait.** A robot whose lane (a strip ahead of it, ``lane_half_width`` to
  each side, ``safety_distance`` long) holds another robot's centre stands
  still this step.
- **Break deadlocks.** When robots block each other in a ring (two head-on,
  or more at a crossing), the one of lowest priority (later in the
  instance; a finished robot before any busy one) *yields*: it steps out of
  the other's lane and holds there until the other has passed. Where there
  is no room to step aside (a long, narrow aisle), it *backs off* along the
  way it came, up to :data:`MAX_BACKOFF_M`, to the first place that has room,
  and steps aside there; if it cannot, the other robot of the pair tries.
- **Drive around.** A robot that has waited ``patience`` seconds for a robot
  that stands still (dwelling, finished, stuck) drives around it, if the map
  leaves room; a finished robot in the way moves aside instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mrta.sim.config import SimConfig
from mrta.sim.follower import Leg
from mrta.sim.world import SimObstacles

#: Mode of a robot driving its route.
MOVING = "drive"
#: How far a robot backs off along its path to make way (m), and in which steps.
MAX_BACKOFF_M = 8.0
BACKOFF_STEP_M = 0.25
_STANDING = ("dwell", "hold", "done", "stuck")


@dataclass
class Agent:
    """Mutable simulation state of one robot."""

    k: int
    rid: str
    legs: list[Leg]
    vmax: float
    mode: str = MOVING
    leg: int = 0
    s: float = 0.0
    dwell_end: float = 0.0
    detour: list[tuple[float, float]] = field(default_factory=list)
    detour_kind: str | None = None
    resume_s: float = 0.0
    hold_for: int | None = None
    hold_since: float = 0.0
    wait_since: float | None = None
    waiting_time: float = 0.0
    num_waits: int = 0
    num_yields: int = 0
    num_detours: int = 0
    collisions: int = 0
    distance: float = 0.0
    completion: float | None = None
    tasks_done: int = 0
    best_remaining: float = math.inf
    last_progress: float = 0.0
    stuck_reason: str | None = None
    #: Where a robot that stepped aside returns to its path before it goes on.
    rejoin: tuple[float, float] | None = None

    @property
    def active(self) -> bool:
        """True while the robot still drives (neither done nor stuck)."""
        return self.mode not in ("done", "stuck")

    rest: list[float] = field(default_factory=list)  # length of the legs after each leg

    def __post_init__(self) -> None:
        self.rest = [0.0] * len(self.legs)  # summed from the end: linear in the legs
        for k in range(len(self.legs) - 2, -1, -1):
            self.rest[k] = self.rest[k + 1] + self.legs[k + 1].length

    def remaining(self) -> float:
        """Path length still to drive, in metres."""
        if not self.active:
            return 0.0
        return max(self.legs[self.leg].length - self.s, 0.0) + self.rest[self.leg]


class Fleet:
    """The traffic rules: who waits, who yields, who drives around whom."""

    def __init__(self, agents: list[Agent], cfg: SimConfig, obstacles: SimObstacles | None):
        self.agents = agents
        self.cfg = cfg
        self.obstacles = obstacles

    # -- geometry helpers ------------------------------------------------------
    def _free(
        self, a: tuple[float, float], b: tuple[float, float], xy: np.ndarray, skip: int
    ) -> bool:
        """Whether the move ``a -> b`` is clear of obstacles and ``b`` of the other robots."""
        cfg = self.cfg
        if self.obstacles is not None and not self.obstacles.segment_is_free(
            a, b, cfg.radius + 0.02
        ):
            return False
        for j in range(len(self.agents)):
            if j != skip and math.dist(b, xy[j]) < 2 * cfg.radius + cfg.lane_margin:
                return False
        return True

    def blockers(self, i: int, xy: np.ndarray, yaw: np.ndarray, to_stop: float) -> list[int]:
        """Robots in the lane ahead of robot ``i``, nearest first.

        The lane ends ``safety_distance`` ahead, or just past the robot's next
        stop (``to_stop`` metres away) when that is nearer.
        """
        cfg = self.cfg
        reach = min(cfg.safety_distance, to_stop + 2 * cfg.radius + cfg.lane_margin / 2)
        hx, hy = math.cos(yaw[i]), math.sin(yaw[i])
        found: list[tuple[float, int]] = []
        for j in range(len(self.agents)):
            if j == i:
                continue
            dx, dy = xy[j, 0] - xy[i, 0], xy[j, 1] - xy[i, 1]
            dist = math.hypot(dx, dy)
            if dist >= cfg.safety_distance:
                continue
            along = dx * hx + dy * hy
            lateral = abs(hx * dy - hy * dx)
            if 0 < along < reach and lateral < cfg.lane_half_width:
                found.append((dist, j))
        return [j for _, j in sorted(found)]

    # -- deadlock breaking -----------------------------------------------------
    def _heading(
        self, j: int, yaw: np.ndarray, targets: dict[int, tuple[float, float]], xy: np.ndarray
    ) -> tuple[float, float]:
        """Unit direction robot ``j`` wants to go: towards its target, else its heading."""
        if j in targets:
            dx, dy = targets[j][0] - xy[j, 0], targets[j][1] - xy[j, 1]
            norm = math.hypot(dx, dy)
            if norm > 1e-9:
                return dx / norm, dy / norm
        return math.cos(yaw[j]), math.sin(yaw[j])

    def start_yield(
        self,
        t: float,
        k: int,
        other: int,
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, tuple[float, float]],
    ) -> bool:
        """Robot ``k`` makes way for robot ``other``; False if it cannot.

        It steps aside where it stands (:meth:`_sidestep`); where there is no
        room (a narrow aisle), it backs off along its own path to the first
        place with room and steps aside there (:meth:`_backoff`).
        """
        a = self.agents[k]
        here = (float(xy[k, 0]), float(xy[k, 1]))
        step = self._sidestep(k, other, here, xy, yaw, targets)
        if step is not None:
            route, a.rejoin = [step], here
        else:
            back = self._backoff(k, other, xy, yaw, targets)
            if back is None:
                return False
            route, s_back = back
            a.rejoin = route[-2] if len(route) > 1 else route[-1]
            if a.completion is None:
                a.s = s_back  # it resumes its leg from where it backed off to
            a.best_remaining = math.inf
        a.detour, a.detour_kind, a.hold_for = route, "yield", other
        a.num_yields += 1
        a.last_progress = t
        a.wait_since = None
        return True

    def _out_of_lane(
        self, q: tuple[float, float], other: int, xy: np.ndarray, heading: tuple[float, float]
    ) -> bool:
        """Whether a robot at ``q`` is out of robot ``other``'s lane (or behind it)."""
        hx, hy = heading
        rx, ry = q[0] - float(xy[other, 0]), q[1] - float(xy[other, 1])
        along, lat = rx * hx + ry * hy, abs(hx * ry - hy * rx)
        return lat >= self.cfg.lane_half_width + 0.05 or along <= -2 * self.cfg.radius

    def _sidestep(
        self,
        k: int,
        other: int,
        p: tuple[float, float],
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, tuple[float, float]],
    ) -> tuple[float, float] | None:
        """A short move from ``p`` that takes robot ``k`` out of robot ``other``'s lane.

        Of 32 moves (16 directions, two lengths) the one that is free of
        obstacles and robots and keeps the most room to every other robot and
        their lanes; ``None`` if none is.
        """
        cfg = self.cfg
        px, py = p
        heading = self._heading(other, yaw, targets, xy)
        lanes = [
            (j, float(xy[j, 0]), float(xy[j, 1]), *self._heading(j, yaw, targets, xy))
            for j in targets
            if j not in (k, other)
        ]
        best: tuple[float, tuple[float, float]] | None = None
        for d in (0.35, 0.5):
            for m in range(16):
                phi = 2 * math.pi * m / 16
                q = (px + d * math.cos(phi), py + d * math.sin(phi))
                if not self._out_of_lane(q, other, xy, heading):
                    continue  # still in its way
                if not self._free((px, py), q, xy, k):
                    continue
                room = min(
                    (math.dist(q, xy[j]) for j in range(len(self.agents)) if j != k),
                    default=10.0,
                )
                for _, jx, jy, ux, uy in lanes:  # stay out of the lanes of robots on the move
                    rx, ry = q[0] - jx, q[1] - jy
                    if 0 < rx * ux + ry * uy < 1.0 and abs(ux * ry - uy * rx) < cfg.lane_half_width:
                        room -= 1.0
                score = min(room, 1.0) - 0.2 * d
                if best is None or score > best[0]:
                    best = (score, q)
        return None if best is None else best[1]

    def _backoff(
        self,
        k: int,
        other: int,
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, tuple[float, float]],
    ) -> tuple[list[tuple[float, float]], float] | None:
        """A way back along robot ``k``'s leg out of ``other``'s way, and where on the leg it ends.

        The robot walks back in steps of :data:`BACKOFF_STEP_M` (the path it
        came by is clear of walls) while no robot is in the way, up to
        :data:`MAX_BACKOFF_M`; it stops at the first point that is out of the
        other robot's lane or from which it can step aside. ``None`` if there
        is none (another robot behind it, or the leg too short).
        """
        a = self.agents[k]
        if a.mode not in (MOVING, "done") or a.detour or not a.legs:
            return None
        leg = a.legs[a.leg]
        s_now = leg.length if a.completion is not None else a.s
        heading = self._heading(other, yaw, targets, xy)
        prev = (float(xy[k, 0]), float(xy[k, 1]))
        route: list[tuple[float, float]] = []
        d = BACKOFF_STEP_M
        while d <= min(MAX_BACKOFF_M, s_now) + 1e-9:
            s_back = s_now - d
            p = leg.point_at(s_back)
            if not self._free(prev, p, xy, k):
                return None  # a robot (or a wall, off the path) behind it
            route.append(p)
            if self._out_of_lane(p, other, xy, heading):
                return route, s_back
            step = self._sidestep(k, other, p, xy, yaw, targets)
            if step is not None:
                return [*route, step], s_back
            prev = p
            d += BACKOFF_STEP_M
        return None

    def start_detour(self, i: int, b: int, xy: np.ndarray, target: tuple[float, float]) -> bool:
        """Robot ``i`` drives around the standing robot ``b``; False if there is no room."""
        cfg = self.cfg
        a = self.agents[i]
        if a.detour:
            return False
        leg = a.legs[a.leg]
        goal = leg.goal
        pb = (float(xy[b, 0]), float(xy[b, 1]))
        if math.dist(goal, pb) < 2 * cfg.radius + cfg.lane_margin:
            return False  # it stands on our stop: only waiting helps
        p = (float(xy[i, 0]), float(xy[i, 1]))
        dx, dy = target[0] - p[0], target[1] - p[1]
        norm = math.hypot(dx, dy)
        if norm < 1e-9:
            return False
        hx, hy = dx / norm, dy / norm
        lat = hx * (pb[1] - p[1]) - hy * (pb[0] - p[0])
        first = -1.0 if lat > 0 else 1.0  # pass on the side away from it
        off = cfg.lane_half_width + 0.1
        back = cfg.radius * 2 + 0.15
        for side in (first, -first):
            nx, ny = -hy * side, hx * side
            q1 = (pb[0] - hx * back + nx * off, pb[1] - hy * back + ny * off)
            q2 = (pb[0] + hx * back + nx * off, pb[1] + hy * back + ny * off)
            if self._free(p, q1, xy, i) and self._free(q1, q2, xy, i):
                a.detour, a.detour_kind = [q1, q2], "detour"
                past = (pb[0] + hx * back, pb[1] + hy * back)
                a.resume_s = leg.project(past[0], past[1], a.s, leg.length)
                a.num_detours += 1
                return True
        return False

    def resolve(
        self,
        t: float,
        moving: list[int],
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, tuple[float, float]],
        to_stop: dict[int, float],
    ) -> set[int]:
        """Robots (among those about to move) that must stand still this step."""
        cfg = self.cfg
        agents = self.agents
        blocked = {i: self.blockers(i, xy, yaw, to_stop[i]) for i in moving}
        blocked = {i: b for i, b in blocked.items() if b}

        def rank(j: int) -> tuple[bool, int]:  # larger = gives way first
            return (agents[j].completion is not None, j)

        handled: set[int] = set()
        for i in sorted(blocked):
            a = agents[i]
            if i in handled or a.wait_since is None:
                continue  # just stopped: give it a step
            j = blocked[i][0]
            # a ring of robots each waiting for the next: the lowest rank gives way
            ring = [i]
            nxt = j
            while nxt in blocked and nxt not in ring:
                ring.append(nxt)
                nxt = blocked[nxt][0]
            if nxt in ring and len(ring) - ring.index(nxt) >= 2:
                ring = ring[ring.index(nxt) :]
                handled.update(ring)
                w = agents[max(ring, key=rank)].wait_since
                if w is not None and t - w >= 2 * cfg.dt:
                    # the lowest rank gives way; if it cannot, the next one tries
                    for low in sorted(ring, key=rank, reverse=True):
                        if self.start_yield(t, low, blocked[low][0], xy, yaw, targets):
                            break
                continue
            if a.detour_kind == "yield":
                continue  # stepping aside already
            waited = t - a.wait_since
            standing = agents[j].mode in _STANDING or (j in blocked and i not in blocked[j])
            if (standing and waited >= cfg.patience) or waited >= 4 * cfg.patience:
                # a robot that has finished moves out of the way; others are driven around
                if agents[j].mode == "done" and self.start_yield(t, j, i, xy, yaw, targets):
                    agents[j].mode = MOVING
                else:
                    self.start_detour(i, j, xy, targets[i])
        return set(blocked)


def passed(a: Agent, other: int, xy: np.ndarray, yaw: np.ndarray, cfg: SimConfig) -> bool:
    """Whether robot ``other``, which ``a`` made way for, is past ``a`` or far enough."""
    dx, dy = xy[a.k, 0] - xy[other, 0], xy[a.k, 1] - xy[other, 1]
    dist = math.hypot(dx, dy)
    if dist > 2 * cfg.safety_distance:
        return True
    behind = dx * math.cos(yaw[other]) + dy * math.sin(yaw[other]) < 0
    return behind and dist > cfg.safety_distance


__all__ = ["MOVING", "Agent", "Fleet", "passed"]
