"""Drive a plan: every robot follows its waypoints in ir-sim; traffic rules keep them apart.

Each step, for every robot:

1. **Follow.** A robot drives its route leg by leg (start or previous stop ->
   via points -> next pickup or drop-off) with the Nav2-like follower of
   :mod:`mrta.sim.follower`, and dwells at each stop.
2. **Wait.** Before it moves, it looks at its lane: a strip ahead of it,
   ``lane_half_width`` to each side, ``safety_distance`` long. If another
   robot's centre lies in it, the robot stands still this step (waiting time).
3. **Break deadlocks.** When two robots block each other (head-on, or meeting
   at a crossing), or a ring of robots blocks itself, the robot of lowest
   priority (later in the instance) *yields*: it steps out of the other's lane
   and holds there until the other has passed. A robot that has waited
   ``patience`` seconds for a robot that stands still (dwelling, finished,
   stuck) drives around it, if the map leaves room.
4. **Give up.** A robot that gets no closer to finishing for ``stuck_time``
   seconds, or is still busy at ``max_time``, is reported stuck and stops.

ir-sim integrates the motion under the speed and acceleration limits and
checks the bodies for contact; contacts are counted, never hidden.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.errors import InputError, MrtaError, MrtaWarning
from mrta.maps import FreeSpace, OccupancyGrid
from mrta.paths import Waypoint, path_length, plan_waypoints
from mrta.plan import Plan, check_plan
from mrta.problem import Problem
from mrta.sim.config import SimConfig
from mrta.sim.follower import Leg, drive_command
from mrta.sim.result import RobotSimStats, SimEvent, SimResult
from mrta.sim.world import IrsimWorld, SimObstacles

_MOVING = "drive"
#: A path corner counts as passed within this distance (m): less than one step
#: at top speed, so the robot turns on the corner rather than before it.
_CORNER_TOL = 0.02
_STANDING = ("dwell", "hold", "done", "stuck")


@dataclass
class _Agent:
    """Mutable simulation state of one robot."""

    k: int
    rid: str
    legs: list[Leg]
    vmax: float
    mode: str = _MOVING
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

    @property
    def active(self) -> bool:
        return self.mode not in ("done", "stuck")

    rest: list[float] = field(default_factory=list)  # length of the legs after each leg

    def __post_init__(self) -> None:
        lengths = [leg.length for leg in self.legs]
        self.rest = [sum(lengths[k + 1 :]) for k in range(len(lengths))]

    def remaining(self) -> float:
        """Path length still to drive, in metres."""
        if not self.active:
            return 0.0
        return max(self.legs[self.leg].length - self.s, 0.0) + self.rest[self.leg]


def map_waypoints(
    problem: Problem, plan: Plan, grid: OccupancyGrid | FreeSpace, cfg: SimConfig
) -> dict[str, list[Waypoint]]:
    """Paths around the obstacles of ``grid`` for the simulator to drive.

    The planner's paths (:func:`mrta.paths.plan_waypoints`, on the map
    inflated by the robot radius) run right along the inflated walls, and
    that inflation is measured between cell centres, so such a path passes
    up to half a cell closer to a wall's face than the radius. Each leg is
    routed instead on the map inflated by ``cfg.path_margin`` more, so the
    follower's small tracking errors do not touch the walls; a stop closer to
    a wall than that is reached by a short straight move from the nearest
    point that keeps the margin. A leg through a passage too narrow for the
    margin keeps the planner's path.

    Raises
    ------
    InputError, UnreachableError
        As :func:`mrta.paths.plan_waypoints` (a stop in an obstacle, or walled off).
    """
    from mrta.geodesic import shortest_path
    from mrta.maps import as_free_space

    if isinstance(grid, FreeSpace):
        base = plan_waypoints(problem, plan, grid)
        raw, radius = grid.grid, grid.inflation
    else:
        base = plan_waypoints(problem, plan, grid, robot_radius=cfg.radius)
        raw, radius = grid, cfg.radius
    if cfg.path_margin <= 0:
        return base
    plain = as_free_space(raw, radius, 0.0)
    safe = as_free_space(raw, radius, cfg.path_margin)
    out: dict[str, list[Waypoint]] = {}
    for rid, pts in base.items():
        route = [pts[0]]
        leg = [pts[0]]
        for w in pts[1:]:
            leg.append(w)
            if w.kind == "via":
                continue
            a, b = _into_margin(safe, plain, leg[0].xy), _into_margin(safe, plain, w.xy)
            path = None
            if a is not None and b is not None:
                try:
                    path = shortest_path(safe, a, b)
                except MrtaError:  # a passage narrower than the margin
                    path = None
            if path is None:
                route.extend(leg[1:-1])
            else:
                inner = [tuple(q) for q in path]
                if math.dist(inner[0], leg[0].xy) < 1e-9:
                    inner = inner[1:]
                if math.dist(inner[-1], w.xy) < 1e-9:
                    inner = inner[:-1]
                route.extend(Waypoint(float(x), float(y), "via") for x, y in inner)
            route.append(w)
            leg = [w]
        out[rid] = route
    return out


def _into_margin(
    safe: FreeSpace, plain: FreeSpace, p: tuple[float, float]
) -> tuple[float, float] | None:
    """``p`` if it keeps the margin, else the nearest point that does and sees ``p``.

    A stop closer to a wall than the margin is then reached by a short straight
    move from the margin's edge rather than by a path along the wall.
    """
    if safe.is_free(*p):
        return p
    step = safe.grid.resolution / 2
    for k in range(1, 13):
        r = k * step
        ring = [
            (p[0] + r * math.cos(2 * math.pi * j / 24), p[1] + r * math.sin(2 * math.pi * j / 24))
            for j in range(24)
        ]
        for q in ring:
            if safe.is_free(*q) and all(
                plain.is_free(p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f)
                for f in np.linspace(0.0, 1.0, 2 * k + 2)
            ):
                return q
    return None


def obstacles_from_grid(grid: OccupancyGrid | FreeSpace) -> SimObstacles:
    """The physical obstacles of a map: its occupied and unknown cells, not inflated.

    Inflation is for planning paths; the simulator checks the robots' real
    bodies against the real walls.
    """
    raw = grid.grid if isinstance(grid, FreeSpace) else grid
    return SimObstacles(raw.blocked, raw.resolution, raw.origin)


def _legs(points: Sequence[Waypoint]) -> list[Leg]:
    legs: list[Leg] = []
    current = [points[0].xy]
    for w in points[1:]:
        current.append(w.xy)
        if w.kind in ("pickup", "dropoff"):
            assert w.task is not None  # checked by _check_waypoints
            legs.append(Leg.through(current, w.kind, w.task))
            current = [w.xy]
    return legs


def _check_waypoints(
    problem: Problem, plan: Plan, waypoints: Mapping[str, Sequence[Waypoint]]
) -> dict[str, list[Waypoint]]:
    """Waypoints of every robot, checked against the plan's stops."""
    known = {r.id for r in problem.robots}
    for rid in waypoints:
        if rid not in known:
            raise InputError(f"waypoints name unknown robot {rid!r}")
    out: dict[str, list[Waypoint]] = {}
    for robot in problem.robots:
        pts = list(waypoints.get(robot.id, ()))
        route = plan.route(robot.id)
        if not pts:
            if route:
                raise InputError(f"no waypoints for robot {robot.id!r}, which has tasks")
            pts = [Waypoint(*robot.start, "start")]
        for w in pts:
            if not isinstance(w, Waypoint):
                raise InputError(f"waypoints of robot {robot.id!r}: {w!r} is not a Waypoint")
            if not (math.isfinite(w.x) and math.isfinite(w.y)):
                raise InputError(f"waypoints of robot {robot.id!r}: ({w.x}, {w.y}) is not finite")
        if pts[0].kind != "start" or math.dist(pts[0].xy, robot.start) > 1e-6:
            raise InputError(
                f"waypoints of robot {robot.id!r} must begin with its start {robot.start}"
            )
        stops = [(w.kind, w.task) for w in pts[1:] if w.kind != "via"]
        expected = [(kind, t) for t in route for kind in ("pickup", "dropoff")]
        if stops != expected:
            raise InputError(
                f"waypoints of robot {robot.id!r} do not match the plan: stops "
                f"{stops[:4]}{'...' if len(stops) > 4 else ''} instead of "
                f"{expected[:4]}{'...' if len(expected) > 4 else ''}"
            )
        if pts[-1].kind == "via":
            raise InputError(f"waypoints of robot {robot.id!r} end with a via point")
        out[robot.id] = pts
    return out


def _bounds(
    points: list[tuple[float, float]], obstacles: SimObstacles | None, margin: float
) -> tuple[float, float, float, float]:
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    if obstacles is not None:
        xmin, xmax, ymin, ymax = obstacles.extent
        xs += [xmin, xmax]
        ys += [ymin, ymax]
    return (min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin)


class _Fleet:
    """The traffic rules: who waits, who yields, who drives around whom."""

    def __init__(self, agents: list[_Agent], cfg: SimConfig, obstacles: SimObstacles | None):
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
        """Robot ``k`` steps out of robot ``other``'s way; False if there is no room.

        Of 32 short moves (16 directions, two lengths) it takes one that leaves
        the other robot's lane (or gets behind it), is free of obstacles and
        robots, and keeps the most room to every other robot and their lanes.
        """
        cfg = self.cfg
        a = self.agents[k]
        px, py = float(xy[k, 0]), float(xy[k, 1])
        hx, hy = self._heading(other, yaw, targets, xy)
        ox, oy = float(xy[other, 0]), float(xy[other, 1])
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
                rx, ry = q[0] - ox, q[1] - oy
                along, lat = rx * hx + ry * hy, abs(hx * ry - hy * rx)
                if lat < cfg.lane_half_width + 0.05 and along > -2 * cfg.radius:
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
        if best is None:
            return False
        a.detour, a.detour_kind, a.hold_for = [best[1]], "yield", other
        a.num_yields += 1
        a.last_progress = t
        a.wait_since = None
        return True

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
                low = max(ring, key=rank)
                w = agents[low].wait_since
                if w is not None and t - w >= 2 * cfg.dt:
                    self.start_yield(t, low, blocked[low][0], xy, yaw, targets)
                continue
            if a.detour_kind == "yield":
                continue  # stepping aside already
            waited = t - a.wait_since
            standing = agents[j].mode in _STANDING or (j in blocked and i not in blocked[j])
            if (standing and waited >= cfg.patience) or waited >= 4 * cfg.patience:
                # a robot that has finished moves out of the way; others are driven around
                if agents[j].mode == "done" and self.start_yield(t, j, i, xy, yaw, targets):
                    agents[j].mode = _MOVING
                else:
                    self.start_detour(i, j, xy, targets[i])
        return set(blocked)


def simulate(
    problem: Problem,
    plan: Plan,
    *,
    grid: OccupancyGrid | FreeSpace | None = None,
    obstacles: SimObstacles | None = None,
    waypoints: Mapping[str, Sequence[Waypoint]] | None = None,
    config: SimConfig | None = None,
    map_name: str | None = None,
) -> SimResult:
    """Drive ``plan`` in ir-sim and measure time, distance, waits and collisions.

    Parameters
    ----------
    problem, plan
        The instance and a valid plan for it.
    grid
        A map (:class:`mrta.maps.OccupancyGrid`, or a :class:`~mrta.maps.FreeSpace`
        inflated from one). Its occupied and unknown cells are the walls the
        robots must not touch, and the robots drive around them
        (:func:`map_waypoints`) unless ``waypoints`` are given.
    obstacles
        Walls given directly as a :class:`SimObstacles` grid (instead of ``grid``).
    waypoints
        Per robot, the path to drive (as from :func:`mrta.paths.plan_waypoints`);
        straight lines between the stops when neither these nor a map are given.
    config
        Simulator settings (TurtleBot3 Burger defaults).
    map_name
        Name of the map, recorded in the result.

    Returns
    -------
    SimResult
        Measured and planned figures per robot and for the fleet.

    Raises
    ------
    InputError
        If the plan does not fit the problem, the waypoints do not fit the
        plan, or a stop lies on an obstacle.
    UnreachableError
        If a stop is walled off on the map.

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (1, 0), (1, 1))])
    >>> r = simulate(p, Plan({"r0": ["t0"]}))
    >>> r.robots["r0"].tasks_done, r.collisions, r.robots["r0"].planned_distance
    (1, 0, 2.0)
    >>> 1.8 < r.robots["r0"].distance <= 2.0  # a stop counts as reached within 5 cm
    True
    """
    t_wall = time.perf_counter()
    cfg = config if config is not None else SimConfig()
    if not isinstance(cfg, SimConfig):
        raise InputError(f"config must be a SimConfig, got {type(cfg).__name__}")
    check_plan(problem, plan)
    if grid is not None:
        if obstacles is not None:
            raise InputError("give a map (grid) or obstacles, not both")
        obstacles = obstacles_from_grid(grid)
        if waypoints is None:
            waypoints = map_waypoints(problem, plan, grid, cfg)
    wps = _check_waypoints(
        problem, plan, plan_waypoints(problem, plan) if waypoints is None else waypoints
    )

    agents: list[_Agent] = []
    starts: list[tuple[float, float, float]] = []
    planned: dict[str, float] = {}
    for k, robot in enumerate(problem.robots):
        legs = _legs(wps[robot.id])
        vmax = robot.speed if cfg.max_speed is None else cfg.max_speed
        agent = _Agent(k, robot.id, legs, vmax)
        if not legs:
            agent.mode, agent.completion = "done", 0.0
        agents.append(agent)
        planned[robot.id] = path_length(wps[robot.id])
        if cfg.start_yaw is not None or not legs:
            yaw0 = cfg.start_yaw or 0.0
        else:
            first = legs[0].points[1]
            yaw0 = math.atan2(first[1] - robot.start[1], first[0] - robot.start[0])
        starts.append((robot.start[0], robot.start[1], yaw0))
        if obstacles is not None:
            for w in wps[robot.id]:
                if w.kind == "via":
                    continue
                where = f"task {w.task!r} {w.kind}" if w.task else "start"
                if not obstacles.is_free(w.x, w.y):
                    raise InputError(
                        f"robot {robot.id!r}: {where} ({w.x}, {w.y}) lies on an obstacle"
                    )
                if not obstacles.is_free(w.x, w.y, cfg.radius):
                    warnings.warn(
                        f"robot {robot.id!r}: {where} ({w.x}, {w.y}) is closer to a wall than "
                        f"the robot radius {cfg.radius} m; the robot will touch it there "
                        "(map inflation measures between cell centres; give the tasks a "
                        "safety margin of half a cell or more)",
                        MrtaWarning,
                        stacklevel=2,
                    )

    dwell = {"pickup": cfg.dwell_pickup, "dropoff": cfg.dwell_dropoff}
    max_dwell = max(cfg.dwell_pickup, cfg.dwell_dropoff)
    if cfg.max_time is not None:
        max_time = cfg.max_time
    else:
        slowest = max(
            (planned[a.rid] / a.vmax + len(a.legs) * max_dwell for a in agents), default=0.0
        )
        max_time = cfg.time_factor * slowest + cfg.time_margin
    all_points = [w.xy for pts in wps.values() for w in pts]
    world = IrsimWorld(
        starts,
        [a.vmax for a in agents],
        radius=cfg.radius,
        max_angular=cfg.max_angular,
        accel=cfg.accel,
        angular_accel=cfg.angular_accel,
        dt=cfg.dt,
        bounds=_bounds(all_points, obstacles, 1.0),
        obstacles=obstacles,
    )
    fleet = _Fleet(agents, cfg, obstacles)
    events: list[SimEvent] = []
    n = len(agents)
    state = world.states()
    frames = [state.copy()]
    times = [0.0]
    contacts: list[set[str]] = [set() for _ in range(n)]
    num_collisions = 0
    dt = cfg.dt
    step = 0
    try:
        contacts, num_collisions = _count_contacts(world, agents, contacts, num_collisions)
        while True:
            t = step * dt
            xy, yaw = state[:, :2], state[:, 2]
            for a in agents:
                _advance(a, t, xy, yaw, dwell, cfg, events, agents)
            if all(not a.active for a in agents):
                break
            if t >= max_time - 1e-9:
                for a in agents:
                    if a.active:
                        a.mode, a.stuck_reason = "stuck", f"time limit {max_time:.0f} s reached"
                        a.completion = t
                break
            for a in agents:
                if a.mode == _MOVING and t - a.last_progress > cfg.stuck_time + max_dwell:
                    a.mode = "stuck"
                    a.stuck_reason = f"no progress for {cfg.stuck_time + max_dwell:.0f} s"
                    a.completion = t
            commands = np.zeros((n, 2))
            targets: dict[int, tuple[float, float]] = {}
            to_stop: dict[int, float] = {}
            for a in agents:
                if a.mode != _MOVING:
                    continue
                target, left = _target(a, xy[a.k], cfg)
                targets[a.k], to_stop[a.k] = target, left
                commands[a.k] = drive_command(
                    float(xy[a.k, 0]), float(xy[a.k, 1]), float(yaw[a.k]), target, left, a.vmax, cfg
                )
            moving = [k for k in targets if commands[k, 0] > 1e-9]
            waiting = fleet.resolve(t, moving, xy, yaw, targets, to_stop)
            for a in agents:
                if a.k in waiting:
                    commands[a.k] = 0.0
                    if a.wait_since is None:
                        a.wait_since = t
                        a.num_waits += 1
                    a.waiting_time += dt
                elif a.mode == "hold":
                    a.waiting_time += dt
                elif a.mode == _MOVING and a.k in moving:
                    a.wait_since = None
            world.step(commands)
            step += 1
            new_state = world.states()
            moved = np.hypot(*(new_state[:, :2] - state[:, :2]).T)
            for a in agents:
                a.distance += float(moved[a.k])
            state = new_state
            frames.append(state.copy())
            times.append(step * dt)
            contacts, num_collisions = _count_contacts(world, agents, contacts, num_collisions)
    finally:
        world.close()

    robots = {}
    for a in agents:
        robot = problem.robots[a.k]
        robots[a.rid] = RobotSimStats(
            robot=a.rid,
            distance=a.distance,
            # times are sums of steps: rounded to the microsecond against float noise
            completion_time=round(
                float(a.completion if a.completion is not None else step * dt), 6
            ),
            waiting_time=round(a.waiting_time, 6),
            planned_distance=planned[a.rid],
            planned_time=planned[a.rid] / a.vmax,
            num_tasks=len(plan.route(robot.id)),
            tasks_done=a.tasks_done,
            num_waits=a.num_waits,
            num_yields=a.num_yields,
            num_detours=a.num_detours,
            collisions=a.collisions,
            stuck=a.mode == "stuck",
            stuck_reason=a.stuck_reason,
        )
    return SimResult(
        robots=robots,
        collisions=num_collisions,
        sim_time=round(step * dt, 6),
        wall_time_s=time.perf_counter() - t_wall,
        events=events,
        times=np.array(times),
        trajectory=np.array(frames),
        paths={rid: np.array([w.xy for w in pts]) for rid, pts in wps.items()},
        config=cfg,
        map_name=map_name,
        obstacles=obstacles,
    )


@dataclass(frozen=True)
class SimTimes:
    """The fleet figures a benchmark needs from one simulated plan (seconds, metres)."""

    makespan: float
    sum_completion_times: float
    total_distance: float
    waiting_time: float
    collisions: int
    all_done: bool

    def to_dict(self) -> dict[str, float | int | bool]:
        """Plain JSON-ready fields."""
        return {
            "makespan": self.makespan,
            "sum_completion_times": self.sum_completion_times,
            "total_distance": self.total_distance,
            "waiting_time": self.waiting_time,
            "collisions": self.collisions,
            "all_done": self.all_done,
        }


def simulated_times(
    problem: Problem,
    plan: Plan,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    config: SimConfig | None = None,
) -> SimTimes:
    """Simulate ``plan`` and return only the fleet figures (for benchmark tables).

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (1, 0), (1, 1))])
    >>> t = simulated_times(p, Plan({"r0": ["t0"]}))
    >>> t.all_done, t.makespan > 2 / 0.22
    (True, True)
    """
    r = simulate(problem, plan, grid=grid, config=config)
    return SimTimes(
        r.makespan,
        r.sum_completion_times,
        r.total_distance,
        r.waiting_time,
        r.collisions,
        r.all_done,
    )


def sim_columns(
    problem: Problem,
    plan: Plan,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    config: SimConfig | None = None,
) -> dict[str, float]:
    """Benchmark columns of one simulated plan, for ``mrta.bench``'s ``evaluate_run`` hook.

    ``sim_time_s`` is the sum of the robots' completion times (the paper's
    "Time (s)"), ``sim_makespan_s`` the last completion; then waiting time,
    collisions and the number of robots that got stuck. Module-level, so a
    ``functools.partial`` of it (e.g. with ``grid=default_map()``) can be sent
    to benchmark worker processes.
    """
    r = simulate(problem, plan, grid=grid, config=config)
    return {
        "sim_time_s": r.sum_completion_times,
        "sim_makespan_s": r.makespan,
        "sim_waiting_s": r.waiting_time,
        "sim_collisions": float(r.collisions),
        "sim_stuck": float(len(r.stuck)),
    }


def _count_contacts(
    world: IrsimWorld, agents: list[_Agent], before: list[set[str]], total: int
) -> tuple[list[set[str]], int]:
    """Count contacts that began this step (a robot pair once, an obstacle per robot)."""
    now = world.contacts()
    for a in agents:
        for what in now[a.k] - before[a.k]:
            a.collisions += 1
            if what == "obstacle" or int(what.split(":")[1]) > a.k:
                total += 1
    return now, total


def _target(a: _Agent, p: np.ndarray, cfg: SimConfig) -> tuple[tuple[float, float], float]:
    """Point to steer at, and the distance left to the next stop."""
    x, y = float(p[0]), float(p[1])
    if a.detour:
        q = a.detour[0]
        rest = sum(math.dist(u, v) for u, v in zip(a.detour, a.detour[1:], strict=False))
        return q, math.hypot(q[0] - x, q[1] - y) + rest
    leg = a.legs[a.leg]
    ahead = a.s + cfg.lookahead
    k = leg.next_corner(a.s)
    if k is not None and leg.cum[k] < ahead:
        # aim at the corner itself rather than cut it: the path around an
        # obstacle turns there, close to the wall
        return (float(leg.points[k, 0]), float(leg.points[k, 1])), leg.length - a.s
    if ahead >= leg.length:
        g = leg.goal
        return g, math.hypot(g[0] - x, g[1] - y)
    return leg.point_at(ahead), leg.length - a.s


def _passed(a: _Agent, other: int, xy: np.ndarray, yaw: np.ndarray, cfg: SimConfig) -> bool:
    """Whether robot ``other``, which ``a`` made way for, is past ``a`` or far enough."""
    dx, dy = xy[a.k, 0] - xy[other, 0], xy[a.k, 1] - xy[other, 1]
    dist = math.hypot(dx, dy)
    if dist > 2 * cfg.safety_distance:
        return True
    behind = dx * math.cos(yaw[other]) + dy * math.sin(yaw[other]) < 0
    return behind and dist > cfg.safety_distance


def _advance(
    a: _Agent,
    t: float,
    xy: np.ndarray,
    yaw: np.ndarray,
    dwell: dict[str, float],
    cfg: SimConfig,
    events: list[SimEvent],
    agents: list[_Agent],
) -> None:
    """Update one robot's mode and progress at time ``t`` (arrivals, dwell ends, holds)."""
    x, y = float(xy[a.k, 0]), float(xy[a.k, 1])
    if a.mode == "dwell" and t >= a.dwell_end - 1e-9:
        _next_leg(a, t)
    if a.mode == "hold":
        a.last_progress = t
        other = a.hold_for
        gone = other is None or agents[other].mode != _MOVING or _passed(a, other, xy, yaw, cfg)
        if gone or t - a.hold_since >= 2 * cfg.patience:
            a.mode, a.hold_for, a.detour_kind = _MOVING, None, None
    if a.mode == "dwell":
        a.last_progress = t
        return
    if a.mode != _MOVING:
        return
    if a.detour:
        if math.hypot(a.detour[0][0] - x, a.detour[0][1] - y) <= max(cfg.goal_tolerance, 0.05):
            a.detour.pop(0)
            if not a.detour:
                if a.detour_kind == "yield" and a.completion is not None:
                    a.mode = "done"  # a finished robot that made way stays there
                elif a.detour_kind == "yield":
                    a.mode, a.hold_since, a.wait_since = "hold", t, None
                else:
                    a.s = max(a.s, a.resume_s)
                a.detour_kind = a.detour_kind if a.mode == "hold" else None
        return
    leg = a.legs[a.leg]
    a.s = max(a.s, leg.project(x, y, a.s, a.s + cfg.lookahead + 0.5))
    k = leg.next_corner(a.s)
    if k is not None and math.hypot(leg.points[k, 0] - x, leg.points[k, 1] - y) <= _CORNER_TOL:
        a.s = float(leg.cum[k])  # at the corner: go on along the next segment
    remaining = a.remaining()
    if remaining < a.best_remaining - 0.02:
        a.best_remaining, a.last_progress = remaining, t
    g = leg.goal
    if math.hypot(g[0] - x, g[1] - y) <= cfg.goal_tolerance:
        events.append(SimEvent(round(t, 6), a.rid, leg.kind, leg.task))
        if leg.kind == "dropoff":
            a.tasks_done += 1
        pause = dwell[leg.kind]
        a.last_progress = t
        if pause > 0:
            a.mode, a.dwell_end = "dwell", t + pause
        else:
            _next_leg(a, t)


def _next_leg(a: _Agent, t: float) -> None:
    a.leg += 1
    a.s = 0.0
    a.best_remaining = math.inf
    a.last_progress = t
    if a.leg >= len(a.legs):
        a.leg = len(a.legs) - 1
        a.mode, a.completion = "done", t
    else:
        a.mode = _MOVING


__all__ = ["SimTimes", "sim_columns", "simulate", "simulated_times"]
