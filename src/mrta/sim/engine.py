"""Drive a plan: every robot follows its waypoints in ir-sim; traffic rules keep them apart.

Each step, for every robot:

1. **Follow.** A robot drives its route leg by leg (start or previous stop ->
   via points -> next pickup or drop-off) with the Nav2-like follower of
   :mod:`mrta.sim.follower`, and dwells at each stop.
2. **Traffic rules** (:mod:`mrta.sim.traffic`): a robot waits for a robot
   in its lane, yields or backs off to break a deadlock, drives around a
   robot that stands still.
3. **Give up.** A robot that gets no closer to finishing for ``stuck_time``
   seconds, or is still busy at the time bound (:func:`time_bound`), is
   reported stuck and stops. A run that could need more than
   ``MRTA_MAX_SIM_STEPS`` steps is refused before it starts.

ir-sim integrates the motion under the speed and acceleration limits and
checks the bodies for contact; contacts are counted, never hidden.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.errors import InputError, MrtaWarning
from mrta.limits import check_memory, env_limit
from mrta.maps import FreeSpace, OccupancyGrid
from mrta.paths import Waypoint, path_length, plan_waypoints, polyline_length
from mrta.plan import Plan, check_plan
from mrta.problem import Problem
from mrta.sim.config import SimConfig
from mrta.sim.follower import Leg, drive_command
from mrta.sim.result import RobotSimStats, SimEvent, SimResult
from mrta.sim.traffic import MOVING, Agent, Fleet, describe_block, passed
from mrta.sim.world import IrsimWorld, SimObstacles

#: A path corner counts as passed within this distance (m): less than one step
#: at top speed, so the robot turns on the corner rather than before it.
_CORNER_TOL = 0.02
#: Heading error (rad) above which a robot turns in place before it drives a
#: straight move off its path (a detour, a yield, the way back), when the move's
#: end is farther than :data:`_STRAIGHT_MIN_M`. Those moves are checked against
#: the walls with 2 cm to spare; the pure-pursuit arc from the follower's
#: 0.3 rad swings up to ~5 cm off a 0.75 m move (a robot backing out of a 0.6 m
#: corridor touched its wall so), from 0.05 rad about 1 cm.
STRAIGHT_ROTATE_RAD = 0.05
_STRAIGHT_MIN_M = 0.15


def map_waypoints(
    problem: Problem, plan: Plan, grid: OccupancyGrid | FreeSpace, cfg: SimConfig
) -> dict[str, list[Waypoint]]:
    """Paths around the obstacles of ``grid`` for the simulator to drive.

    The planner's paths (:func:`mrta.paths.plan_waypoints`) on ``grid``
    inflated by the robot radius ``cfg.radius``, or on ``grid`` as given if it
    is already a :class:`~mrta.maps.FreeSpace` (inflate it with a safety
    margin for more room). Every segment crosses only cells whose every point
    keeps the inflation radius from the walls (:func:`mrta.maps.inflate`), so
    a robot exactly on the path does not touch a wall. No margin is added for
    the follower's tracking errors: in the 30 warehouse runs of
    ``benchmarks/sim_map_contacts.py`` no robot touched a wall without one.

    Raises
    ------
    InputError, UnreachableError
        As :func:`mrta.paths.plan_waypoints` (a stop in an obstacle, or walled off).
    """
    if isinstance(grid, FreeSpace):
        return plan_waypoints(problem, plan, grid)
    return plan_waypoints(problem, plan, grid, robot_radius=cfg.radius)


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
        expected = [(("pickup" if up else "dropoff"), t) for t, up in plan.stops(robot.id)]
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


def simulate(
    problem: Problem,
    plan: Plan,
    *,
    grid: OccupancyGrid | FreeSpace | None = None,
    obstacles: SimObstacles | None = None,
    waypoints: Mapping[str, Sequence[Waypoint]] | None = None,
    config: SimConfig | None = None,
    map_name: str | None = None,
    progress: Callable[[float, float], None] | None = None,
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
    progress
        Called as ``progress(simulated_s, bound_s)`` every few hundred steps
        (e.g. to draw a progress bar).

    Returns
    -------
    SimResult
        Measured and planned figures per robot and for the fleet.

    Raises
    ------
    InputError
        If the plan does not fit the problem, the waypoints do not fit the
        plan, a stop lies on an obstacle, or the run could take more than
        ``MRTA_MAX_SIM_STEPS`` steps (:func:`check_step_budget`).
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
    speeds = {r.id: r.speed if cfg.max_speed is None else cfg.max_speed for r in problem.robots}
    # Straight lines are the shortest paths: a plan whose run is too long even on them is
    # refused before any path is built (the check below, on the paths, may refuse more).
    check_step_budget(
        time_bound(cfg, _straight_trips(problem, plan, speeds)), cfg.dt, problem.num_robots
    )
    if grid is not None:
        if obstacles is not None:
            raise InputError("give a map (grid) or obstacles, not both")
        obstacles = obstacles_from_grid(grid)
        if waypoints is None:
            waypoints = map_waypoints(problem, plan, grid, cfg)
    wps = _check_waypoints(
        problem, plan, plan_waypoints(problem, plan) if waypoints is None else waypoints
    )
    planned = {rid: path_length(list(pts)) for rid, pts in wps.items()}
    max_time = time_bound(
        cfg, [(planned[r.id], speeds[r.id], 2 * len(plan.route(r.id))) for r in problem.robots]
    )
    check_step_budget(max_time, cfg.dt, problem.num_robots)  # before anything is built
    agents, starts = _make_agents(problem, wps, cfg, obstacles)
    world = IrsimWorld(
        starts,
        [a.vmax for a in agents],
        radius=cfg.radius,
        max_angular=cfg.max_angular,
        accel=cfg.accel,
        angular_accel=cfg.angular_accel,
        dt=cfg.dt,
        bounds=_bounds([w.xy for pts in wps.values() for w in pts], obstacles, 1.0),
        obstacles=obstacles,
    )
    try:
        run = _drive(world, Fleet(agents, cfg, obstacles), cfg, max_time, progress)
    finally:
        world.close()
    robots = {
        a.rid: RobotSimStats(
            robot=a.rid,
            distance=a.distance,
            # times are sums of steps: rounded to the microsecond against float noise
            completion_time=round(float(a.completion if a.completion is not None else run.t), 6),
            waiting_time=round(a.waiting_time, 6),
            planned_distance=planned[a.rid],
            planned_time=planned[a.rid] / a.vmax,
            num_tasks=len(plan.route(a.rid)),
            tasks_done=a.tasks_done,
            num_waits=a.num_waits,
            num_yields=a.num_yields,
            num_detours=a.num_detours,
            collisions=a.collisions,
            stuck=a.mode == "stuck",
            stuck_reason=a.stuck_reason,
            stuck_block=a.stuck_block,
        )
        for a in agents
    }
    return SimResult(
        robots=robots,
        collisions=run.collisions,
        sim_time=round(run.t, 6),
        wall_time_s=time.perf_counter() - t_wall,
        events=run.events,
        times=np.array(run.times),
        trajectory=np.array(run.frames),
        paths={rid: np.array([w.xy for w in pts]) for rid, pts in wps.items()},
        config=cfg,
        map_name=map_name,
        obstacles=obstacles,
    )


def _make_agents(
    problem: Problem,
    wps: Mapping[str, Sequence[Waypoint]],
    cfg: SimConfig,
    obstacles: SimObstacles | None,
) -> tuple[list[Agent], list[tuple[float, float, float]]]:
    """The robots' states and start poses; stops checked on the walls."""
    agents: list[Agent] = []
    starts: list[tuple[float, float, float]] = []
    for k, robot in enumerate(problem.robots):
        legs = _legs(wps[robot.id])
        vmax = robot.speed if cfg.max_speed is None else cfg.max_speed
        agent = Agent(k, robot.id, legs, vmax)
        if not legs:
            agent.mode, agent.completion = "done", 0.0
        agents.append(agent)
        if cfg.start_yaw is not None or not legs:
            yaw0 = cfg.start_yaw or 0.0
        else:
            first = legs[0].points[1]
            yaw0 = math.atan2(first[1] - robot.start[1], first[0] - robot.start[0])
        starts.append((robot.start[0], robot.start[1], yaw0))
        if obstacles is not None:
            _check_stops(robot.id, wps[robot.id], obstacles, cfg)
    return agents, starts


def _check_stops(
    rid: str, points: Sequence[Waypoint], obstacles: SimObstacles, cfg: SimConfig
) -> None:
    for w in points:
        if w.kind == "via":
            continue
        where = f"task {w.task!r} {w.kind}" if w.task else "start"
        if not obstacles.is_free(w.x, w.y):
            raise InputError(f"robot {rid!r}: {where} ({w.x}, {w.y}) lies on an obstacle")
        if not obstacles.is_free(w.x, w.y, cfg.radius):
            # Only where no map check ran at this radius: bare obstacles,
            # or a map inflated by less than cfg.radius.
            warnings.warn(
                f"robot {rid!r}: {where} ({w.x}, {w.y}) is closer to a wall than "
                f"the robot radius {cfg.radius} m; the robot will touch it there",
                MrtaWarning,
                stacklevel=4,
            )


def _straight_trips(
    problem: Problem, plan: Plan, speeds: Mapping[str, float]
) -> list[tuple[float, float, int]]:
    """Per robot, :func:`time_bound`'s trip on straight lines between its stops."""
    pickups, dropoffs, starts = problem.pickups(), problem.dropoffs(), problem.starts()
    trips = []
    for k, robot in enumerate(problem.robots):
        route = plan.route(robot.id)
        seq = plan.stops(robot.id)
        stops = np.empty((len(seq) + 1, 2))
        stops[0] = starts[k]
        for j, (t, up) in enumerate(seq, 1):
            stops[j] = (pickups if up else dropoffs)[problem.task_index(t)]
        trips.append((polyline_length(stops), speeds[robot.id], 2 * len(route)))
    return trips


def time_bound(cfg: SimConfig, trips: Sequence[tuple[float, float, int]]) -> float:
    """Simulated seconds after which the run stops: ``cfg.max_time``, or from the plan.

    ``trips`` holds per robot its planned path length (m), speed (m/s) and
    number of stops. The bound is ``time_factor * (slowest robot's planned
    driving time + its dwells) + time_margin``.
    """
    if cfg.max_time is not None:
        return cfg.max_time
    max_dwell = max(cfg.dwell_pickup, cfg.dwell_dropoff)
    slowest = max((length / v + stops * max_dwell for length, v, stops in trips), default=0.0)
    return cfg.time_factor * slowest + cfg.time_margin


def check_step_budget(max_time: float, dt: float, num_robots: int) -> None:
    """Refuse a run that could take more steps than ``MRTA_MAX_SIM_STEPS``, or too much memory.

    Raises
    ------
    InputError
        Naming the bound, the step and what to change.
    """
    steps = math.ceil(max_time / dt)
    budget = env_limit("MRTA_MAX_SIM_STEPS")
    if steps > budget:
        raise InputError(
            f"the run may take up to {steps:.3g} steps ({max_time:.4g} simulated s at "
            f"dt {dt:g} s), more than the budget of {budget:.3g} steps; lower the dwell "
            "times, give --max-sim-time, use a larger --dt or fewer tasks "
            "(or raise MRTA_MAX_SIM_STEPS)"
        )
    # the trajectory keeps one (x, y, yaw) pose per robot and step, plus its array header
    check_memory(
        steps * (24.0 * num_robots + 120.0),
        f"the trajectory of {num_robots} robots over up to {steps:.3g} steps",
        "give --max-sim-time or a larger --dt",
    )


@dataclass
class _Run:
    """What :func:`_drive` records."""

    t: float = 0.0
    collisions: int = 0
    events: list[SimEvent] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)
    times: list[float] = field(default_factory=list)


#: Steps between two calls of the progress callback.
_PROGRESS_EVERY = 200


def _drive(
    world: IrsimWorld,
    fleet: Fleet,
    cfg: SimConfig,
    max_time: float,
    progress: Callable[[float, float], None] | None,
) -> _Run:
    """Step the world until every robot is done or stuck, or ``max_time`` is reached."""
    agents = fleet.agents
    dwell = {"pickup": cfg.dwell_pickup, "dropoff": cfg.dwell_dropoff}
    max_dwell = max(cfg.dwell_pickup, cfg.dwell_dropoff)
    n = len(agents)
    state = world.states()
    run = _Run(frames=[state.copy()], times=[0.0])
    contacts: list[set[str]] = [set() for _ in range(n)]
    dt = cfg.dt
    step = 0
    contacts, run.collisions = _count_contacts(world, agents, contacts, run.collisions)
    while True:
        t = step * dt
        if progress is not None and step % _PROGRESS_EVERY == 0:
            progress(t, max_time)
        xy, yaw = state[:, :2], state[:, 2]
        for a in agents:
            _advance(a, t, xy, yaw, dwell, cfg, run.events, agents)
        if all(not a.active for a in agents):
            break
        if t >= max_time - 1e-9:
            for a in agents:
                if a.active:
                    _give_up(fleet, a, t, xy, f"time limit {max_time:.0f} s reached")
            break
        for a in agents:
            if a.mode == MOVING and t - a.last_progress > cfg.stuck_time + max_dwell:
                _give_up(fleet, a, t, xy, f"no progress for {cfg.stuck_time + max_dwell:.0f} s")
        commands, waiting = _traffic_commands(fleet, t, xy, yaw, cfg)
        for a in agents:
            if a.mode == "hold" and a.k not in waiting:
                a.waiting_time += dt
        state = _step_world(world, agents, state, commands)
        step += 1
        run.frames.append(state.copy())
        run.times.append(step * dt)
        contacts, run.collisions = _count_contacts(world, agents, contacts, run.collisions)
    run.t = step * dt
    return run


def _give_up(fleet: Fleet, a: Agent, t: float, xy: np.ndarray, why: str) -> None:
    """Report robot ``a`` stuck at time ``t``: why, and who kept it waiting where since when."""
    block = fleet.block_report(a.k, xy)
    a.mode, a.completion, a.stuck_block = "stuck", t, block
    a.stuck_reason = f"{why}; {describe_block(block)}"


def _count_contacts(
    world: IrsimWorld, agents: list[Agent], before: list[set[str]], total: int
) -> tuple[list[set[str]], int]:
    """Count contacts that began this step (a robot pair once, an obstacle per robot)."""
    now = world.contacts()
    for a in agents:
        for what in now[a.k] - before[a.k]:
            a.collisions += 1
            if what == "obstacle" or int(what.split(":")[1]) > a.k:
                total += 1
    return now, total


def _traffic_commands(
    fleet: Fleet, t: float, xy: np.ndarray, yaw: np.ndarray, cfg: SimConfig
) -> tuple[np.ndarray, set[int]]:
    """This step's drive commands after the traffic rules, and the robots told to wait.

    A waiting robot's command is zero; its waits and waiting time are counted.
    """
    agents = fleet.agents
    commands = np.zeros((len(agents), 2))
    targets: dict[int, tuple[float, float]] = {}
    to_stop: dict[int, float] = {}
    for a in agents:
        if a.mode != MOVING:
            continue
        target, left = _target(a, xy[a.k], cfg)
        targets[a.k], to_stop[a.k] = target, left
        x, y = float(xy[a.k, 0]), float(xy[a.k, 1])
        straight = a.detour and math.hypot(target[0] - x, target[1] - y) > _STRAIGHT_MIN_M
        commands[a.k] = drive_command(
            x,
            y,
            float(yaw[a.k]),
            target,
            left,
            a.vmax,
            cfg,
            min(cfg.rotate_threshold, STRAIGHT_ROTATE_RAD) if straight else None,
        )
    moving = [k for k in targets if commands[k, 0] > 1e-9]
    waiting = fleet.resolve(t, moving, xy, yaw, targets, to_stop)
    for a in agents:
        if a.k in waiting:
            commands[a.k] = 0.0
            if a.wait_since is None:
                a.wait_since = t
                a.num_waits += 1
            a.waiting_time += cfg.dt
        elif a.mode == MOVING and a.k in moving:
            a.wait_since = None
    return commands, waiting


def _step_world(
    world: IrsimWorld, agents: list[Agent], state: np.ndarray, commands: np.ndarray
) -> np.ndarray:
    """Step ``world`` with ``commands``, add the distance each robot drove; the new state."""
    world.step(commands)
    new_state = world.states()
    moved = np.hypot(*(new_state[:, :2] - state[:, :2]).T)
    for a in agents:
        a.distance += float(moved[a.k])
    return new_state


def _target(a: Agent, p: np.ndarray, cfg: SimConfig) -> tuple[tuple[float, float], float]:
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


def _advance(
    a: Agent,
    t: float,
    xy: np.ndarray,
    yaw: np.ndarray,
    dwell: dict[str, float],
    cfg: SimConfig,
    events: list[SimEvent],
    agents: list[Agent],
) -> None:
    """Update one robot's mode and progress at time ``t`` (arrivals, dwell ends, holds)."""
    x, y = float(xy[a.k, 0]), float(xy[a.k, 1])
    if a.mode == "dwell" and t >= a.dwell_end - 1e-9:
        _next_leg(a, t)
    if a.mode == "hold":
        a.last_progress = t
        other = a.hold_for
        gone = other is None or agents[other].mode != MOVING or passed(a, other, xy, yaw, cfg)
        if gone or t - a.hold_since >= 2 * cfg.patience:
            a.mode, a.hold_for, a.detour_kind = MOVING, None, None
            if a.rejoin is not None:  # back onto the path first: cutting to it may graze a wall
                a.detour, a.detour_kind, a.resume_s = [*a.rejoin_via, a.rejoin], "rejoin", a.s
                a.rejoin, a.rejoin_via = None, []
    if a.mode == "dwell":
        a.last_progress = t
        return
    if a.mode != MOVING:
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


def _next_leg(a: Agent, t: float) -> None:
    a.leg += 1
    a.s = 0.0
    a.best_remaining = math.inf
    a.last_progress = t
    if a.leg >= len(a.legs):
        a.leg = len(a.legs) - 1
        a.mode, a.completion = "done", t
    else:
        a.mode = MOVING


__all__ = ["map_waypoints", "obstacles_from_grid", "simulate"]
