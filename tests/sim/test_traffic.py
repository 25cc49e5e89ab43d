"""Tests of mrta.sim.traffic: robots meeting in narrow aisles make way, off each other's path."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import mrta.sim.traffic as traffic
from mrta.loaders import load_instance, load_plan_for
from mrta.maps import OccupancyGrid, default_map, read_map
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.sim import SimConfig, simulate
from mrta.sim.engine import _advance, _traffic_commands, obstacles_from_grid
from mrta.sim.follower import Leg


def _two_rooms_and_an_aisle() -> OccupancyGrid:
    """Two 3 m x 3 m rooms joined by a 6 m long, 0.8 m wide aisle (0.05 m cells)."""
    res = 0.05
    blocked = np.ones((int(3.4 / res), int(12.4 / res)), dtype=bool)
    ys, xs = np.mgrid[0 : blocked.shape[0], 0 : blocked.shape[1]]
    x, y = (xs + 0.5) * res - 0.2, (ys + 0.5) * res - 0.2
    rooms = ((x < 3) | (x > 9)) & (x > 0) & (x < 12) & (y > 0) & (y < 3)
    aisle = (x >= 3) & (x <= 9) & (y > 1.2) & (y < 2.0)
    blocked[rooms | aisle] = False
    return OccupancyGrid.from_blocked(blocked, res, (-0.2, -0.2))


def _head_on(third: bool) -> tuple[Problem, Plan]:
    # every path runs along the aisle's centre line, y = 1.6: no room to pass
    robots = [Robot("a", (0.5, 1.6)), Robot("b", (11.4, 1.6))]
    tasks = [Task("ta", (11.0, 1.6), (11.5, 2.5)), Task("tb", (1.0, 1.6), (0.5, 2.5))]
    routes = {"a": ["ta"], "b": ["tb"]}
    if third:  # follows b through the aisle: b cannot back off, a must
        robots.append(Robot("c", (11.8, 1.6)))
        tasks.append(Task("tc", (1.5, 1.6), (2.5, 2.5)))
        routes["c"] = ["tc"]
    return Problem(tuple(robots), tuple(tasks)), Plan(routes)


@pytest.mark.parametrize("third", [False, True])
def test_head_on_in_an_aisle_finishes(third: bool) -> None:
    """Robots meeting head-on in an aisle too narrow to pass finish, without contact."""
    problem, plan = _head_on(third)
    r = simulate(problem, plan, grid=_two_rooms_and_an_aisle())
    assert r.all_done and not r.stuck and r.collisions == 0
    assert sum(s.num_yields for s in r.robots.values()) >= 1


def test_the_robot_with_less_work_left_gives_way() -> None:
    """Head-on, the robot with less work left makes way, though it is first in the instance.

    Warehouse seed 1, makespan plan: with the robot later in the instance always
    giving way, r2 made 15 of the 21 yields and finished at 1.209 times the
    planned makespan, the others at 1.146 and 1.176.
    """
    problem = Problem(
        (Robot("r0", (0, 0)), Robot("r1", (4, 0))),
        (
            Task("a", (0.5, 0), (3.0, 0)),
            Task("b", (3.5, 0), (-0.5, 0)),
            Task("c", (-0.5, 3.0), (-3.0, 3.0)),
        ),
    )
    r = simulate(problem, Plan({"r0": ["a"], "r1": ["b", "c"]}))
    assert r.all_done and r.collisions == 0
    assert r.robots["r0"].num_yields >= 1 and r.robots["r1"].num_yields == 0


def test_a_robot_holding_aside_in_the_others_way_moves_again() -> None:
    """A robot holding aside for another, yet in its lane, steps aside again at once.

    Warehouse seed 1, makespan plan, t = 185 s: r1 had made way for r0 to a place
    off r0's lane as r0 pointed then (no place off r0's path was in reach); r0
    turned towards it and waited 20 s, until r1's hold ran out. r1 now moves at
    once, off r0's path, and keeps the way back to its own path.
    """
    r0 = _agent(0, "r0", [[(0.0, 0.0), (4.0, 0.0)]], 1.0)
    r1 = _agent(1, "r1", [[(3.0, 0.0), (0.0, 0.0)]], 1.4)
    r1.mode, r1.hold_for, r1.rejoin = "hold", 0, (1.6, 0.0)
    fleet = traffic.Fleet([r0, r1], SimConfig(), None)
    xy = np.array([[1.0, 0.0], [1.4, 0.1]])
    yaw = np.array([0.0, np.pi])
    r0.wait_since = 9.7
    assert fleet.resolve(10.0, [0], xy, yaw, {0: (1.4, 0.0)}, {0: 3.0}) == {0}
    assert r1.mode == traffic.MOVING and r1.detour_kind == "yield" and r1.hold_for == 0
    assert abs(r1.detour[-1][1]) >= SimConfig().lane_half_width  # off r0's path, y = 0
    # back the way it came: where it stood, then the point of its own path it left
    assert r1.rejoin_via == [(1.4, 0.1)] and r1.rejoin == (1.6, 0.0)
    assert fleet.path_ahead(1, xy, 5.0)[2:4].tolist() == [[1.4, 0.1], [1.6, 0.0]]


def test_without_backing_off_they_deadlock(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same meeting without the back-off rule ends with stuck robots (what it fixes)."""
    monkeypatch.setattr(traffic, "MAX_BACKOFF_M", 0.0)
    problem, plan = _head_on(False)
    r = simulate(problem, plan, grid=_two_rooms_and_an_aisle())
    assert r.stuck


# -- encounters distilled from two 200-task warehouse plans (issue 26) ---------------


def _dist_to_polyline(q: tuple[float, float], pts: list[tuple[float, float]]) -> float:
    """Distance from ``q`` to a polyline (the tests' own, independent of the module's)."""
    best = float("inf")
    for (ax, ay), (bx, by) in itertools.pairwise(pts):
        dx, dy = bx - ax, by - ay
        f = max(0.0, min(1.0, ((q[0] - ax) * dx + (q[1] - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, float(np.hypot(ax + f * dx - q[0], ay + f * dy - q[1])))
    return best


def _agent(k: int, rid: str, legs: list[list[tuple[float, float]]], s: float) -> traffic.Agent:
    agent = traffic.Agent(
        k, rid, [Leg.through(p, "dropoff", f"t{k}{n}") for n, p in enumerate(legs)], 0.22
    )
    agent.s = s
    return agent


def _warehouse_fleet(agents: list[traffic.Agent]) -> traffic.Fleet:
    return traffic.Fleet(agents, SimConfig(), obstacles_from_grid(default_map()))


def test_finished_robot_beside_a_stop_makes_way() -> None:
    """A finished robot 0.28 m from another's last stop in an aisle moves off that robot's path.

    Warehouse seed 23, t = 5600 s: r0 had finished and stood beside r1's last
    drop-off, in a 1.2 m aisle; no place out of r1's lane as r1 pointed then
    was in reach, so r0 stayed and r1 waited until it was reported stuck,
    199 of 200 tasks done. Off r1's path (which ends at that stop) there is room.
    """
    r0 = _agent(0, "r0", [[(5.932, 6.82), (7.825, 2.909)]], 0.0)
    r0.mode, r0.completion = "done", 3031.4
    r1 = _agent(1, "r1", [[(7.618, 6.65), (7.912, 2.662)]], 3.70)
    fleet = _warehouse_fleet([r0, r1])
    xy = np.array([[7.655, 2.53], [7.89, 2.96]])
    yaw = np.radians([-121.0, -85.0])
    assert fleet.start_yield(5600.0, 0, 1, xy, yaw, {1: (7.912, 2.662)})
    refuge = r0.detour[-1]
    path = [(7.89, 2.96), (7.912, 2.662)]
    assert _dist_to_polyline(refuge, path) >= SimConfig().lane_half_width
    walls = fleet.obstacles
    assert walls is not None
    route = [(7.655, 2.53), *r0.detour]
    assert all(
        walls.segment_is_free(a, b, SimConfig().radius) for a, b in itertools.pairwise(route)
    )


def test_yield_refuge_keeps_off_the_others_next_leg() -> None:
    """The robot that yields waits off the path the other drives next, beyond its stop.

    Warehouse seed 5, t = 638.6 s: r0 drives up an aisle to a pickup, then out
    of it to the north-east; r1 comes down the aisle and yields. It used to
    wait 0.19 m from r0's next leg (out of r0's lane as r0 pointed then), so
    r0 later had to drive around it.
    """
    r0 = _agent(
        0,
        "r0",
        [[(2.435, 4.572), (2.185, 5.988)], [(2.185, 5.988), (3.175, 6.675), (9.275, 6.675)]],
        1.053,
    )
    r1 = _agent(1, "r1", [[(2.175, 6.575), (2.394, 2.391)]], 0.47)
    fleet = _warehouse_fleet([r0, r1])
    xy = np.array([[2.2525, 5.6092], [2.1910, 6.1026]])
    yaw = np.array([1.754, -1.506])
    targets = {0: (2.185, 5.988), 1: (2.213, 5.70)}
    assert fleet.start_yield(638.6, 1, 0, xy, yaw, targets)
    refuge = r1.detour[-1]
    path = [(2.2525, 5.6092), (2.185, 5.988), (3.175, 6.675), (9.275, 6.675)]
    assert _dist_to_polyline(refuge, path) >= SimConfig().lane_half_width
    walls = fleet.obstacles
    assert walls is not None
    route = [tuple(xy[1]), *r1.detour]
    assert all(
        walls.segment_is_free(a, b, SimConfig().radius) for a, b in itertools.pairwise(route)
    )


def test_detour_comes_back_onto_the_path_clear_of_walls() -> None:
    """A detour ends on the robot's own path, reached on a straight line clear of the racks.

    Warehouse seed 5, t = 652.3 s: r0 drove around r1 (holding aside) and
    left the detour 0.15 m off its path next to a rack's corner, then cut
    back to the path's corner beyond the rack and touched it.
    """
    r0 = _agent(0, "r0", [[(2.185, 5.988), (3.175, 6.675), (9.275, 6.675)]], 0.065)
    r1 = _agent(1, "r1", [[(2.175, 6.575), (2.394, 2.391)]], 0.0)
    r1.mode = "hold"
    fleet = _warehouse_fleet([r0, r1])
    xy = np.array([[2.2558, 6.0004], [2.5102, 6.4254]])
    assert fleet.start_detour(0, 1, xy, r0.legs[0].point_at(0.465))
    end = r0.detour[-1]
    assert _dist_to_polyline(end, [(2.185, 5.988), (3.175, 6.675), (9.275, 6.675)]) < 1e-9
    assert r0.legs[0].point_at(r0.resume_s) == pytest.approx(end)  # it goes on from there
    walls = fleet.obstacles
    assert walls is not None
    route = [tuple(xy[0]), *r0.detour]
    assert all(
        walls.segment_is_free(a, b, SimConfig().radius) for a, b in itertools.pairwise(route)
    )


def test_path_ahead_runs_through_stops_and_ends_at_the_horizon() -> None:
    """path_ahead follows the current leg from s, then the next legs, cut at the horizon."""
    a = _agent(0, "a", [[(0.0, 0.0), (2.0, 0.0)], [(2.0, 0.0), (2.0, 3.0)]], 0.5)
    fleet = traffic.Fleet([a], SimConfig(), None)
    xy = np.array([[0.5, 0.0]])
    path = fleet.path_ahead(0, xy, 2.5)
    assert path.tolist() == [[0.5, 0.0], [2.0, 0.0], [2.0, 1.0]]
    a.mode = "done"
    assert fleet.path_ahead(0, xy, 2.5).tolist() == [[0.5, 0.0]]


def _dead_end() -> OccupancyGrid:
    """A 3 x 2 m room with a dead-end 0.4 m wide, 1.5 m long, off its east wall."""
    res = 0.05
    blocked = np.ones((int(2.4 / res), int(5.0 / res)), dtype=bool)
    ys, xs = np.mgrid[0 : blocked.shape[0], 0 : blocked.shape[1]]
    x, y = (xs + 0.5) * res - 0.2, (ys + 0.5) * res - 0.2
    room = (x > 0) & (x < 3) & (y > 0) & (y < 2)
    dead_end = (x >= 3) & (x < 4.5) & (y > 0.8) & (y < 1.2)
    blocked[room | dead_end] = False
    return OccupancyGrid.from_blocked(blocked, res, (-0.2, -0.2))


def test_a_stuck_robot_says_who_blocks_it_where_and_since_when() -> None:
    """A robot that cannot reach its stop names the robot in its way, in JSON and summary."""
    problem = Problem(
        (Robot("r0", (4.15, 1.0)), Robot("r1", (1.0, 1.0))),
        (Task("t0", (2.0, 1.0), (4.0, 1.0)),),
    )
    r = simulate(
        problem,
        Plan({"r0": [], "r1": ["t0"]}),
        grid=_dead_end(),
        config=SimConfig(stuck_time=10.0, start_yaw=None),
    )
    assert r.stuck == ["r1"]
    block = r.robots["r1"].stuck_block
    assert block is not None
    (by,) = block["blocked_by"]
    assert by["robot"] == "r0" and by["mode"] == "done"
    assert by["at"] == pytest.approx([4.15, 1.0], abs=0.01)
    assert block["since"] is not None and 0 < block["since"] < r.robots["r1"].completion_time
    assert "for r0 (done at (4.15, 1.00))" in (r.robots["r1"].stuck_reason or "")
    assert "r1 at (" in r.summary() and "blocked by r0 (done) at (4.15, 1.00) since" in r.summary()
    assert r.to_dict()["robots"]["r1"]["stuck_block"] == block


_REPRO = Path(__file__).parent.parent / "data" / "good" / "warehouse200"
_CORRIDOR = Path(__file__).parent.parent / "data" / "good" / "corridor60"


@pytest.mark.slow
@pytest.mark.parametrize(
    "instance, plan",
    [
        ("instance_seed23.json", "plan_seed23_stuck.json"),  # r1 was stuck after 199/200
        ("instance_seed5.json", "plan_seed5_collision.json"),  # r0 touched a rack
    ],
)
def test_warehouse_200_task_plans_run_clean(instance: str, plan: str) -> None:
    """Two 200-task warehouse plans that used to end stuck or in a contact now run clean."""
    problem = load_instance(_REPRO / instance)
    r = simulate(problem, load_plan_for(problem, _REPRO / plan), grid=default_map())
    assert r.all_done and not r.stuck and r.collisions == 0
    assert sum(s.tasks_done for s in r.robots.values()) == 200
    assert r.makespan / r.planned_makespan < 1.17


def test_a_straight_move_off_the_path_is_driven_on_its_line() -> None:
    """A robot turns to within 0.05 rad of a move off its path before it drives it.

    Corridor map of ``benchmarks/sim_traffic_stress.py``, seed 1, makespan plan
    (5 iterations), t = 150 s: r0, backing out of a 0.6 m wide corridor to make
    way, reached a point of its way back heading 0.22 rad off the next straight
    move (checked against the walls with 2 cm to spare), set off on the
    pure-pursuit arc at once and touched the corridor's wall 4 cm off the line.
    """
    cfg = SimConfig()
    start, end = (5.045, 11.513), (4.75, 12.21)
    a = _agent(0, "r0", [[(5.12, 10.0), (5.04, 11.52)]], 1.0)
    a.detour, a.detour_kind = [end], "yield"
    fleet = traffic.Fleet([a], cfg, None)
    state = np.array([[*start, 2.188]])
    off_line = 0.0
    for step in range(200):
        t = step * cfg.dt
        _advance(a, t, state[:, :2], state[:, 2], {"pickup": 0.0, "dropoff": 0.0}, cfg, [], [a])
        if not a.detour:
            break
        commands, _ = _traffic_commands(fleet, t, state[:, :2], state[:, 2], cfg)
        v, w = commands[0]
        x, y, yaw = state[0]
        state[0] = (x + v * np.cos(yaw) * cfg.dt, y + v * np.sin(yaw) * cfg.dt, yaw + w * cfg.dt)
        off_line = max(off_line, _dist_to_polyline((state[0, 0], state[0, 1]), [start, end]))
    assert not a.detour  # it got there
    assert off_line < 0.02  # it was 0.04 m with the follower's own 0.3 rad threshold


@pytest.mark.slow
def test_corridor_plan_runs_clean() -> None:
    """The corridor-map plan whose robot touched a corridor wall backing out now runs clean.

    ``benchmarks/sim_traffic_stress.py``'s corridor map (written as a ROS map),
    seed 1, 60 tasks, makespan plan of 5 iterations.
    """
    problem = load_instance(_CORRIDOR / "instance_seed1.json")
    plan = load_plan_for(problem, _CORRIDOR / "plan_seed1_it5_makespan.json")
    r = simulate(problem, plan, grid=read_map(_CORRIDOR / "corridor_map.yaml"))
    assert r.all_done and not r.stuck and r.collisions == 0
