"""Traffic rules of the fleet simulator: who waits, who yields, who drives around whom.

Each step, :meth:`Fleet.resolve` looks at the robots about to move:

- **Wait.** A robot whose lane (a strip ahead of it, ``lane_half_width`` to
  each side, ``safety_distance`` long) holds another robot's centre stands
  still this step.
- **Break deadlocks.** When robots block each other in a ring (two head-on,
  or more at a crossing), the one of lowest priority *yields*: it steps
  aside and holds there until the other has passed; if it cannot, the next
  one of the ring tries. Lowest priority: a finished robot before any busy
  one, then the one with the least work left (:meth:`Agent.time_to_go`, so
  the robot that finishes last does not wait for one that finishes before
  it), then the one later in the instance. Where there is no room to step
  aside (a long, narrow aisle), it *backs off* along the way it came, up to
  :data:`MAX_BACKOFF_M`, to the first place that has room, and steps aside
  there.
- **A refuge off the other's path.** The place a robot steps or backs off to
  keeps ``lane_half_width`` (plus 5 cm) from the *path* the other robot
  will drive next (:meth:`Fleet.path_ahead`: its next
  :data:`PATH_HORIZON_M` metres beyond the yielding robot, across its
  stops), not only from its lane as it points now: a robot waiting beside a
  stop, or where the other turns next, would block it again. Only where no
  such place is in reach does the robot fall back to leaving the other's
  lane as it points now.
- **Make way at once.** A finished robot in another's lane, and a robot
  holding aside for another yet in that robot's lane, move off its path
  (:meth:`Fleet.start_yield`) as soon as it waits, rather than after
  ``patience``: neither has anything to wait for. A robot that steps aside
  again from a place off its path comes back the way it went (through
  where it held, to the point of its path it left).
- **Drive around.** A robot that has waited ``patience`` seconds for a robot
  that stands still (dwelling, holding aside for a third, stuck) drives
  around it, if the map leaves room, and comes back onto its path at a
  point it can reach on a straight line clear of the walls.

Every move off the planned path is a straight segment checked against the
walls and the other robots, and ends back on the path (a yield's ``rejoin``,
a detour's last point): that is what keeps robots off the walls, since the
planned path is the only line known to keep the robot radius from them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrta.sim.config import SimConfig
from mrta.sim.follower import Leg
from mrta.sim.world import SimObstacles

#: Mode of a robot driving its route.
MOVING = "drive"
#: How far a robot backs off along its path to make way (m), and in which steps.
MAX_BACKOFF_M = 8.0
BACKOFF_STEP_M = 0.25
#: How far ahead along the other robot's path a refuge must stay clear of it (m),
#: beyond the yielding robot: as far as that robot may back off, and then some, so
#: that a robot backing off along the other's path does not stop on it further on.
PATH_HORIZON_M = MAX_BACKOFF_M + 2.0
#: Farthest a robot steps aside in one straight move (m).
MAX_REFUGE_M = 1.0
_STEP_LENGTHS = (0.35, 0.5, 0.75, MAX_REFUGE_M)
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
    #: Who kept it waiting when it was reported stuck (:meth:`Fleet.block_report`).
    stuck_block: dict[str, Any] | None = None
    #: Where a robot that stepped aside returns to its path before it goes on.
    rejoin: tuple[float, float] | None = None
    #: Points it drives back through first, on the way it came: where it stood
    #: when it stepped aside again from a place off its path.
    rejoin_via: list[tuple[float, float]] = field(default_factory=list)
    #: Robots in its lane when it last had to wait (nearest first), and since when it waits.
    blocked_by: list[int] = field(default_factory=list)
    blocked_since: float | None = None

    @property
    def active(self) -> bool:
        """True while the robot still drives (neither done nor stuck)."""
        return self.mode not in ("done", "stuck")

    rest: list[float] = field(default_factory=list)  # length of the legs after each leg

    def __post_init__(self) -> None:
        self.rest = [0.0] * len(self.legs)  # summed from the end: linear in the legs
        for k in range(len(self.legs) - 2, -1, -1):
            self.rest[k] = self.rest[k + 1] + self.legs[k + 1].length

    def time_to_go(self, dwell_s: float) -> float:
        """Seconds of work left from the start of its current leg: driving at top speed, dwells.

        Counted from the leg's start, not from where the robot stands, so that
        backing off along the leg to make way does not change it: the order of
        the robots it sets changes only when a robot reaches a stop.
        """
        if not self.active or not self.legs:
            return 0.0
        drive = self.legs[self.leg].length + self.rest[self.leg]
        return drive / self.vmax + (len(self.legs) - self.leg) * dwell_s

    def remaining(self) -> float:
        """Path length still to drive, in metres."""
        if not self.active:
            return 0.0
        return max(self.legs[self.leg].length - self.s, 0.0) + self.rest[self.leg]


Point = tuple[float, float]
#: A test of a refuge: True where a robot at that point no longer blocks the other.
Clear = Callable[[Point], bool]


def _dist_to_polyline(q: Point, pts: np.ndarray) -> float:
    """Distance from ``q`` to the polyline through ``pts`` (``(k, 2)``, ``k >= 1``)."""
    if len(pts) == 1:
        return math.dist(q, (float(pts[0, 0]), float(pts[0, 1])))
    a, b = pts[:-1], pts[1:]
    d = b - a
    seg2 = np.einsum("ij,ij->i", d, d)
    qa = np.array(q) - a
    f = np.clip(np.einsum("ij,ij->i", qa, d) / np.where(seg2 > 0, seg2, 1.0), 0.0, 1.0)
    near = a + f[:, None] * d
    return float(np.min(np.hypot(near[:, 0] - q[0], near[:, 1] - q[1])))


class Fleet:
    """The traffic rules: who waits, who yields, who drives around whom."""

    def __init__(self, agents: list[Agent], cfg: SimConfig, obstacles: SimObstacles | None):
        self.agents = agents
        self.cfg = cfg
        self.obstacles = obstacles

    # -- geometry helpers ------------------------------------------------------
    def _free(self, a: Point, b: Point, xy: np.ndarray, skip: int) -> bool:
        """Whether the straight move ``a -> b`` is clear of obstacles and of the other robots.

        No other robot's centre may be within ``2 * radius + lane_margin`` of
        the segment (of its end point, when the robot already stands that
        close to the start: it may drive away from a robot beside it).
        """
        cfg = self.cfg
        if self.obstacles is not None and not self.obstacles.segment_is_free(
            a, b, cfg.radius + 0.02
        ):
            return False
        gap = 2 * cfg.radius + cfg.lane_margin
        seg = np.array([a, b])
        for j in range(len(self.agents)):
            if j == skip:
                continue
            pj = (float(xy[j, 0]), float(xy[j, 1]))
            if math.dist(b, pj) < gap:
                return False
            if math.dist(a, pj) >= gap and _dist_to_polyline(pj, seg) < gap:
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

    def path_ahead(self, j: int, xy: np.ndarray, horizon: float) -> np.ndarray:
        """The next ``horizon`` metres robot ``j`` will drive, as a ``(k, 2)`` polyline.

        From where it stands: through its detour or rejoin point if it has
        one, then along its current leg and the legs after it (past its stops:
        a stop is where a robot stands, not where its way ends). A robot that
        has finished, or is stuck, drives nowhere: just its position.
        """
        a = self.agents[j]
        pts: list[Point] = [(float(xy[j, 0]), float(xy[j, 1]))]
        if not a.active or not a.legs:
            return np.array(pts)
        left = horizon

        def add(q: Point) -> bool:  # False once the horizon is used up
            nonlocal left
            d = math.dist(pts[-1], q)
            if d < 1e-12:
                return True  # the point it stands on, or a leg's end and the next leg's start
            if d >= left:
                f = left / d if d > 0 else 0.0
                p = pts[-1]
                pts.append((p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1])))
                left = 0.0
                return False
            pts.append(q)
            left -= d
            return True

        for q in [*a.detour, *a.rejoin_via, *([a.rejoin] if a.rejoin is not None else [])]:
            if not add(q):
                return np.array(pts)
        leg_k, s = a.leg, a.s
        if a.detour_kind == "detour":
            s = max(s, a.resume_s)
        if a.mode == "dwell":  # at the stop that ends this leg
            leg_k, s = leg_k + 1, 0.0
        while leg_k < len(a.legs):
            leg = a.legs[leg_k]
            if not add(leg.point_at(s)):
                break
            stop = False
            for k in range(len(leg.points)):
                if leg.cum[k] > s and not add((float(leg.points[k, 0]), float(leg.points[k, 1]))):
                    stop = True
                    break
            if stop:
                break
            leg_k, s = leg_k + 1, 0.0
        return np.array(pts)

    # -- deadlock breaking -----------------------------------------------------
    def _heading(
        self, j: int, yaw: np.ndarray, targets: dict[int, Point], xy: np.ndarray
    ) -> tuple[float, float]:
        """Unit direction robot ``j`` wants to go: towards its target, else its heading."""
        if j in targets:
            dx, dy = targets[j][0] - xy[j, 0], targets[j][1] - xy[j, 1]
            norm = math.hypot(dx, dy)
            if norm > 1e-9:
                return dx / norm, dy / norm
        return math.cos(yaw[j]), math.sin(yaw[j])

    def _off_path(self, k: int, other: int, xy: np.ndarray) -> Clear:
        """Test of a refuge for ``k``: clear of the path ``other`` drives next.

        The path is taken :data:`PATH_HORIZON_M` beyond ``k``'s distance from
        ``other``, so the refuge stays clear until ``other`` has passed.
        """
        horizon = math.dist(xy[k], xy[other]) + PATH_HORIZON_M
        path = self.path_ahead(other, xy, horizon)
        need = self.cfg.lane_half_width + 0.05
        return lambda q: _dist_to_polyline(q, path) >= need

    def _off_lane(
        self, other: int, xy: np.ndarray, yaw: np.ndarray, targets: dict[int, Point]
    ) -> Clear:
        """Test of a refuge: out of ``other``'s lane as it points now (or behind it)."""
        heading = self._heading(other, yaw, targets, xy)
        return lambda q: self._out_of_lane(q, other, xy, heading)

    def start_yield(
        self,
        t: float,
        k: int,
        other: int,
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, Point],
    ) -> bool:
        """Robot ``k`` makes way for robot ``other``; False if it cannot.

        It steps aside where it stands (:meth:`_sidestep`); where there is no
        room (a narrow aisle), it backs off along its own path to the first
        place with room and steps aside there (:meth:`_backoff`). The place
        must be off the path ``other`` drives next (:meth:`_off_path`); only
        where none is in reach is it enough to leave ``other``'s lane as it
        points now.
        """
        a = self.agents[k]
        here = (float(xy[k, 0]), float(xy[k, 1]))
        for clear, lengths in (
            (self._off_path(k, other, xy), _STEP_LENGTHS),
            (self._off_lane(other, xy, yaw, targets), _STEP_LENGTHS[:2]),
        ):
            step = self._sidestep(k, other, here, xy, yaw, targets, clear, lengths)
            if step is not None:
                route = [step]
                if a.mode == "hold" and a.rejoin is not None:
                    # aside already: come back through here, then the way it came, to the path
                    a.rejoin_via = [here, *a.rejoin_via]
                else:
                    a.rejoin, a.rejoin_via = here, []
                break
            if a.mode == "hold":
                continue  # off its path: it backs off only along the path it drove
            back = self._backoff(k, other, xy, yaw, targets, clear, lengths)
            if back is not None:
                route, s_back = back
                a.rejoin = route[-2] if len(route) > 1 else route[-1]
                a.rejoin_via = []
                if a.completion is None:
                    a.s = s_back  # it resumes its leg from where it backed off to
                a.best_remaining = math.inf
                break
        else:
            return False
        a.detour, a.detour_kind, a.hold_for = route, "yield", other
        if a.mode in ("hold", "done"):
            a.mode = MOVING  # to the new place; it holds (or stays, if done) there
        a.num_yields += 1
        a.last_progress = t
        a.wait_since = None
        return True

    def _out_of_lane(
        self, q: Point, other: int, xy: np.ndarray, heading: tuple[float, float]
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
        p: Point,
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, Point],
        clear: Clear,
        lengths: tuple[float, ...],
    ) -> Point | None:
        """A straight move from ``p`` to a place where robot ``k`` is ``clear`` of ``other``.

        Of the moves in 16 directions and the given ``lengths``, the one that
        is free of obstacles and robots and keeps the most room to every
        other robot and their lanes, shorter moves first among equals;
        ``None`` if none is.
        """
        cfg = self.cfg
        px, py = p
        lanes = [
            (j, float(xy[j, 0]), float(xy[j, 1]), *self._heading(j, yaw, targets, xy))
            for j in targets
            if j not in (k, other)
        ]
        best: tuple[float, Point] | None = None
        for d in lengths:
            for m in range(16):
                phi = 2 * math.pi * m / 16
                q = (px + d * math.cos(phi), py + d * math.sin(phi))
                if not clear(q):
                    continue  # still in its way
                if not self._free((px, py), q, xy, k):
                    continue
                # room to the others up to the safety distance: the refuge is off the
                # other's path already, and every metre further costs 2 m of driving
                room = min(
                    (math.dist(q, xy[j]) for j in range(len(self.agents)) if j != k),
                    default=10.0,
                )
                room = min(room, cfg.safety_distance)
                for _, jx, jy, ux, uy in lanes:  # stay out of the lanes of robots on the move
                    rx, ry = q[0] - jx, q[1] - jy
                    if 0 < rx * ux + ry * uy < 1.0 and abs(ux * ry - uy * rx) < cfg.lane_half_width:
                        room -= 1.0
                score = room - 0.2 * d
                if best is None or score > best[0]:
                    best = (score, q)
        return None if best is None else best[1]

    def _backoff(
        self,
        k: int,
        other: int,
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, Point],
        clear: Clear,
        lengths: tuple[float, ...],
    ) -> tuple[list[Point], float] | None:
        """A way back along robot ``k``'s leg out of ``other``'s way, and where on the leg it ends.

        The robot walks back in steps of :data:`BACKOFF_STEP_M` (the path it
        came by is clear of walls) while no robot is in the way, up to
        :data:`MAX_BACKOFF_M`; it stops at the first point that is ``clear``
        of the other robot or from which it can step aside. ``None`` if there
        is none (another robot behind it, the leg too short, or the robot no
        longer on its leg).
        """
        a = self.agents[k]
        if a.mode not in (MOVING, "done") or a.detour or not a.legs:
            return None
        leg = a.legs[a.leg]
        s_now = leg.length if a.completion is not None else a.s
        prev = (float(xy[k, 0]), float(xy[k, 1]))
        if math.dist(prev, leg.point_at(s_now)) > 0.5:
            return None  # it stands off its leg (a finished robot that made way before)
        route: list[Point] = []
        d = BACKOFF_STEP_M
        while d <= min(MAX_BACKOFF_M, s_now) + 1e-9:
            s_back = s_now - d
            p = leg.point_at(s_back)
            if not self._free(prev, p, xy, k):
                return None  # a robot (or a wall, off the path) behind it
            route.append(p)
            if clear(p):
                return route, s_back
            step = self._sidestep(k, other, p, xy, yaw, targets, clear, lengths)
            if step is not None:
                return [*route, step], s_back
            prev = p
            d += BACKOFF_STEP_M
        return None

    def start_detour(self, i: int, b: int, xy: np.ndarray, target: Point) -> bool:
        """Robot ``i`` drives around the standing robot ``b``; False if there is no room.

        The detour passes ``b`` on one side (two points) and comes back onto
        ``i``'s leg at the first point past ``b`` that it reaches on a
        straight line clear of the walls: cutting back to the path by pure
        pursuit could clip a corner the path goes around.
        """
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
        past = (pb[0] + hx * back, pb[1] + hy * back)
        s_past = leg.project(past[0], past[1], a.s, leg.length)
        for side in (first, -first):
            nx, ny = -hy * side, hx * side
            q1 = (pb[0] - hx * back + nx * off, pb[1] - hy * back + ny * off)
            q2 = (pb[0] + hx * back + nx * off, pb[1] + hy * back + ny * off)
            if not (self._free(p, q1, xy, i) and self._free(q1, q2, xy, i)):
                continue
            back_on = self._rejoin_point(leg, s_past, q2, pb, xy, i)
            if back_on is None:
                continue
            a.detour, a.detour_kind = [q1, q2, back_on[1]], "detour"
            a.resume_s = back_on[0]
            a.num_detours += 1
            return True
        return False

    def _rejoin_point(
        self, leg: Leg, s_from: float, q: Point, pb: Point, xy: np.ndarray, i: int
    ) -> tuple[float, Point] | None:
        """Where on ``leg`` (at or after ``s_from``) a robot at ``q`` gets back on a free line.

        The point must keep clear of the passed robot at ``pb``; ``None`` if
        no point within 1 m along the leg will do.
        """
        cfg = self.cfg
        s = s_from
        while s <= min(s_from + 1.0, leg.length) + 1e-9:
            r = leg.point_at(s)
            if math.dist(r, pb) >= 2 * cfg.radius + cfg.lane_margin and self._free(q, r, xy, i):
                return s, r
            s += BACKOFF_STEP_M / 2
        return None

    def block_report(self, i: int, xy: np.ndarray) -> dict[str, Any]:
        """Who keeps robot ``i`` waiting: where it is, since when, and its blockers.

        ``blocked_by`` lists the robots last seen in its lane (nearest first),
        each with its mode, position and, if it waits itself, the robots it
        waits for, so that a chain (``r2`` waits for ``r1``, which waits for
        ``r0``) reads off directly.
        """
        a = self.agents[i]

        def at(j: int) -> list[float]:
            return [round(float(xy[j, 0]), 3), round(float(xy[j, 1]), 3)]

        return {
            "at": at(i),
            "since": None if a.blocked_since is None else round(a.blocked_since, 6),
            "blocked_by": [
                {
                    "robot": self.agents[j].rid,
                    "mode": self.agents[j].mode,
                    "at": at(j),
                    "waits_for": [self.agents[m].rid for m in self.agents[j].blocked_by],
                }
                for j in a.blocked_by
            ],
        }

    def resolve(
        self,
        t: float,
        moving: list[int],
        xy: np.ndarray,
        yaw: np.ndarray,
        targets: dict[int, Point],
        to_stop: dict[int, float],
    ) -> set[int]:
        """Robots (among those about to move) that must stand still this step."""
        cfg = self.cfg
        agents = self.agents
        blocked = {i: self.blockers(i, xy, yaw, to_stop[i]) for i in moving}
        blocked = {i: b for i, b in blocked.items() if b}
        for i in moving:
            a = agents[i]
            if i in blocked:
                if not a.blocked_by:
                    a.blocked_since = t
                a.blocked_by = blocked[i]
            else:
                a.blocked_by, a.blocked_since = [], None

        dwell = (cfg.dwell_pickup + cfg.dwell_dropoff) / 2

        def rank(j: int) -> tuple[bool, float, int]:  # larger = gives way first
            # finished robots first, then the one with the least work left (the one
            # that finishes last never waits for one that finishes before it), then
            # the one later in the instance
            return (agents[j].completion is not None, -agents[j].time_to_go(dwell), j)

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
            bj = agents[j]
            # a finished robot has nothing to lose, and one that holds aside for this
            # very robot but stands in its way must not keep it waiting: either makes
            # way at once (and keeps trying); others are driven around after patience
            at_once = bj.mode == "done" or (bj.mode == "hold" and bj.hold_for == i)
            if at_once and waited >= 2 * cfg.dt and self.start_yield(t, j, i, xy, yaw, targets):
                continue
            standing = bj.mode in _STANDING or (j in blocked and i not in blocked[j])
            if (standing and waited >= cfg.patience) or waited >= 4 * cfg.patience:
                self.start_detour(i, j, xy, targets[i])
        return set(blocked)


def describe_block(report: dict[str, Any]) -> str:
    """One line for :meth:`Fleet.block_report`: who waits where, since when, for whom.

    Examples
    --------
    >>> describe_block({"at": [7.89, 2.96], "since": 5592.8, "blocked_by": [
    ...     {"robot": "r0", "mode": "done", "at": [7.66, 2.53], "waits_for": []}]})
    'waiting since 5592.8 s at (7.89, 2.96) for r0 (done at (7.66, 2.53))'
    >>> describe_block({"at": [1.0, 2.0], "since": None, "blocked_by": []})
    'at (1.00, 2.00), no robot in its lane'
    """
    x, y = report["at"]
    if not report["blocked_by"]:
        return f"at ({x:.2f}, {y:.2f}), no robot in its lane"
    parts = []
    for b in report["blocked_by"]:
        bx, by = b["at"]
        waits = f", itself waiting for {' '.join(b['waits_for'])}" if b["waits_for"] else ""
        parts.append(f"{b['robot']} ({b['mode']} at ({bx:.2f}, {by:.2f}){waits})")
    since = report["since"]
    when = f"since {since:.1f} s " if since is not None else ""
    return f"waiting {when}at ({x:.2f}, {y:.2f}) for {', '.join(parts)}"


def passed(a: Agent, other: int, xy: np.ndarray, yaw: np.ndarray, cfg: SimConfig) -> bool:
    """Whether robot ``other``, which ``a`` made way for, is past ``a`` or far enough."""
    dx, dy = xy[a.k, 0] - xy[other, 0], xy[a.k, 1] - xy[other, 1]
    dist = math.hypot(dx, dy)
    if dist > 2 * cfg.safety_distance:
        return True
    behind = dx * math.cos(yaw[other]) + dy * math.sin(yaw[other]) < 0
    return behind and dist > cfg.safety_distance


__all__ = ["MOVING", "Agent", "Fleet", "describe_block", "passed"]
