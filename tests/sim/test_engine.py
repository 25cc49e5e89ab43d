"""The fleet simulator: timing and distance bounds, traffic rules, bounded runs, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mrta.errors import InputError
from mrta.generate import paper_scenario
from mrta.paths import Waypoint, plan_waypoints
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.result import solve
from mrta.sim import SimConfig, SimObstacles, simulate


def test_completion_time_at_least_planned_distance_over_speed(paper5_solved) -> None:
    """No robot finishes before its planned distance divided by its top speed."""
    problem, plan = paper5_solved
    result = simulate(problem, plan)
    assert result.all_done
    for robot in problem.robots:
        s = result.robots[robot.id]
        assert s.completion_time >= s.planned_distance / robot.speed
        assert s.completion_time >= s.planned_time
    assert result.makespan >= result.planned_makespan > 0


def test_driven_distance_within_tolerance_of_plan(paper5_solved) -> None:
    """Driven distance stays within the stated tolerance of the planned path length.

    Below: at most twice the goal tolerance per stop (a stop counts as reached
    within it); above: at most 3 % (arcs of the pure-pursuit turns).
    """
    problem, plan = paper5_solved
    cfg = SimConfig()
    result = simulate(problem, plan, config=cfg)
    for rid, s in result.robots.items():
        stops = 2 * s.num_tasks
        assert s.distance >= s.planned_distance - 2 * cfg.goal_tolerance * stops - 1e-9, rid
        assert s.distance <= 1.03 * s.planned_distance + 1e-9, rid


def test_no_collisions_on_paper_scenario() -> None:
    """A 10-task paper plan is driven to the end without a single contact."""
    problem = paper_scenario(10, seed=4)
    plan = solve(problem, "aco-paper", seed=4, params={"iterations": 20}).plan
    result = simulate(problem, plan, config=SimConfig(dwell_pickup=1.0, dwell_dropoff=1.0))
    assert result.collisions == 0
    assert result.all_done
    assert sum(s.tasks_done for s in result.robots.values()) == 10
    assert len(result.events) == 20


def test_crossing_paths_wait_without_collision(crossing) -> None:
    """Two robots crossing at one point: one waits (counted), nobody touches."""
    problem, plan = crossing
    result = simulate(problem, plan)
    assert result.collisions == 0 and result.all_done
    assert result.waiting_time > 0
    assert sum(s.num_waits for s in result.robots.values()) >= 1
    # the waiting shows in the finish time of the robot that waited
    waited = max(result.robots.values(), key=lambda s: s.waiting_time)
    assert waited.completion_time > waited.planned_time + waited.waiting_time - 0.5


def test_head_on_robots_yield(head_on) -> None:
    """Head-on on one line: the robot of lower priority steps aside, both arrive."""
    problem, plan = head_on
    result = simulate(problem, plan)
    assert result.collisions == 0 and result.all_done
    assert result.robots["r1"].num_yields >= 1
    assert result.robots["r0"].num_yields == 0
    # r1 left the line y = 0 to make way
    assert np.abs(result.trajectory[:, 1, 1]).max() > 0.3


def test_parked_robot_makes_way_at_once() -> None:
    """A robot without tasks parked on another's path moves off it at once, not after patience."""
    problem = Problem(
        (Robot("r0", (0, 0)), Robot("r1", (2, 0))), (Task("a", (0.5, 0), (4, 0)),), "parked"
    )
    result = simulate(problem, Plan({"r0": ["a"], "r1": []}))
    assert result.collisions == 0 and result.all_done
    s = result.robots["r0"]
    assert result.robots["r1"].num_yields >= 1 and s.num_detours == 0
    assert 0 < s.waiting_time < 3.0  # it used to wait the 8 s of patience


def test_finished_robot_clears_a_shared_dropoff() -> None:
    """Two tasks end at one drop-off: the robot that finished there moves away."""
    problem = Problem(
        (Robot("r0", (0, 0)), Robot("r1", (4, 0))),
        (Task("a", (1, 1), (2, 2)), Task("b", (3, 1), (2, 2))),
        "shared",
    )
    result = simulate(problem, Plan({"r0": ["a"], "r1": ["b"]}))
    assert result.collisions == 0 and result.all_done
    assert result.robots["r0"].num_yields == 1
    # r0's finish time is when it delivered, not when it moved aside later
    delivered = [e.time for e in result.events if e.robot == "r0" and e.kind == "dropoff"]
    assert result.robots["r0"].completion_time == pytest.approx(delivered[0])


def test_dwell_adds_to_completion_time(crossing) -> None:
    """A 3 s dwell at each of a robot's 2 stops delays its finish by about 6 s."""
    problem = Problem((Robot("r0", (0, 0)),), (Task("a", (1, 0), (1, 2)),))
    plan = Plan({"r0": ["a"]})
    base = simulate(problem, plan).robots["r0"].completion_time
    slow = simulate(problem, plan, config=SimConfig(dwell_pickup=3, dwell_dropoff=3))
    assert slow.robots["r0"].completion_time == pytest.approx(base + 6.0, abs=0.25)
    assert slow.robots["r0"].waiting_time == 0


def test_time_limit_stops_the_run_and_reports_stuck(paper5_solved) -> None:
    """A run cut short by max_time ends at that time with the busy robots marked stuck."""
    problem, plan = paper5_solved
    result = simulate(problem, plan, config=SimConfig(max_time=10.0))
    assert result.sim_time == pytest.approx(10.0)
    busy = [rid for rid in problem.robots if plan.route(rid.id)]
    assert set(result.stuck) == {r.id for r in busy}
    for r in busy:
        s = result.robots[r.id]
        assert s.stuck_reason and "time limit" in s.stuck_reason
        assert s.tasks_done < s.num_tasks


def test_blocked_robot_is_reported_stuck_not_spun_forever(dead_end) -> None:
    """A stop held by a robot that cannot make way: stuck after stuck_time, no contact."""
    problem, plan, obstacles = dead_end
    cfg = SimConfig(stuck_time=15.0, patience=3.0)
    result = simulate(problem, plan, obstacles=obstacles, config=cfg)
    assert result.stuck == ["r0"]
    assert "no progress" in (result.robots["r0"].stuck_reason or "")
    assert result.collisions == 0
    assert result.robots["r0"].waiting_time >= cfg.stuck_time - 1
    assert result.sim_time < 60 + cfg.stuck_time  # it drove ~23 s, then gave up


def test_obstacle_contacts_are_counted() -> None:
    """Driving straight through a wall is counted as a collision (ir-sim checks bodies)."""
    occ = np.zeros((60, 60), dtype=bool)
    occ[:, 28:32] = True  # a 0.2 m thick wall at x in [1.4, 1.6)
    obstacles = SimObstacles(occ, 0.05)
    problem = Problem((Robot("r0", (0.5, 1.5)),), (Task("a", (1.0, 1.5), (2.5, 1.5)),))
    result = simulate(problem, Plan({"r0": ["a"]}), obstacles=obstacles)
    assert result.collisions >= 1
    assert result.robots["r0"].collisions == result.collisions


def test_same_input_same_run(crossing) -> None:
    """The simulator is deterministic."""
    problem, plan = crossing
    a, b = simulate(problem, plan), simulate(problem, plan)
    assert np.array_equal(a.trajectory, b.trajectory)
    assert a.to_dict()["robots"] == b.to_dict()["robots"]


def test_result_dict_is_json_with_required_fields(crossing) -> None:
    """to_dict has per-robot distance/completion/waiting, makespan and collisions."""
    problem, plan = crossing
    d = json.loads(json.dumps(simulate(problem, plan).to_dict()))
    for rid in ("r0", "r1"):
        assert {"distance", "completion_time", "waiting_time"} <= set(d["robots"][rid])
    assert d["makespan"] == max(r["completion_time"] for r in d["robots"].values())
    assert d["collisions"] == 0
    assert d["sum_completion_times"] == pytest.approx(
        sum(r["completion_time"] for r in d["robots"].values())
    )


def test_via_waypoints_are_followed() -> None:
    """Given waypoints with a via point, the robot drives the bent path, not the straight line."""
    problem = Problem((Robot("r0", (0, 0)),), (Task("a", (2, 0), (2, 0.5)),))
    plan = Plan({"r0": ["a"]})
    wps = {
        "r0": [
            Waypoint(0, 0, "start"),
            Waypoint(1, 1, "via"),
            Waypoint(2, 0, "pickup", "a"),
            Waypoint(2, 0.5, "dropoff", "a"),
        ]
    }
    result = simulate(problem, plan, waypoints=wps)
    assert result.all_done
    assert result.trajectory[:, 0, 1].max() > 0.8  # went up towards (1, 1)
    assert result.robots["r0"].planned_distance == pytest.approx(2 * math.sqrt(2) + 0.5)


# -- bad input -----------------------------------------------------------------


def test_plan_for_another_instance_is_rejected(crossing) -> None:
    """A plan naming tasks the problem does not have fails with a clear error."""
    problem, _ = crossing
    with pytest.raises(InputError, match="unknown task 't9'"):
        simulate(problem, Plan({"r0": ["a", "t9"], "r1": ["b"]}))


def test_unknown_robot_is_rejected(crossing) -> None:
    """A plan for a robot the problem does not have fails with a clear error."""
    problem, _ = crossing
    with pytest.raises(InputError, match="unknown robot 'r7'"):
        simulate(problem, Plan({"r0": ["a"], "r7": ["b"]}))


@pytest.mark.parametrize("dwell", [-1.0, float("nan"), float("inf"), "2", True])
def test_bad_dwell_is_rejected(dwell: object) -> None:
    """Dwell times must be finite numbers >= 0."""
    with pytest.raises(InputError, match="dwell_pickup"):
        SimConfig(dwell_pickup=dwell)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("dt", 0.0, "'dt' must be > 0"),
        ("dt", 2.0, r"\[0.001, 1\] s"),
        ("safety_distance", 0.15, "must exceed the robot diameter"),
        ("rotate_speed", 5.0, "exceeds 'max_angular'"),
        ("max_time", -3.0, "'max_time' must be > 0"),
    ],
)
def test_bad_settings_are_rejected(field: str, value: float, message: str) -> None:
    """Each bad setting names itself in the error."""
    with pytest.raises(InputError, match=message):
        SimConfig(**{field: value})


def test_waypoints_that_do_not_match_the_plan_are_rejected(crossing) -> None:
    """Waypoints whose stops differ from the plan's are refused."""
    problem, plan = crossing
    wps = plan_waypoints(problem, plan)
    wps["r0"] = [wps["r0"][0], wps["r0"][2], wps["r0"][1]]  # drop-off before pickup
    with pytest.raises(InputError, match="do not match the plan"):
        simulate(problem, plan, waypoints=wps)
    with pytest.raises(InputError, match="unknown robot 'zz'"):
        simulate(problem, plan, waypoints={**plan_waypoints(problem, plan), "zz": []})


def test_stop_on_an_obstacle_is_rejected() -> None:
    """A pickup inside an obstacle is an input error, not a silent collision."""
    occ = np.zeros((20, 20), dtype=bool)
    occ[8:12, 8:12] = True
    problem = Problem((Robot("r0", (0.1, 0.1)),), (Task("a", (0.5, 0.5), (0.9, 0.9)),))
    with pytest.raises(InputError, match=r"task 'a' pickup .* lies on an obstacle"):
        simulate(problem, Plan({"r0": ["a"]}), obstacles=SimObstacles(occ, 0.05))


def test_config_must_be_a_simconfig(crossing) -> None:
    """Passing a dict as config is refused with a clear message."""
    problem, plan = crossing
    with pytest.raises(InputError, match="config must be a SimConfig"):
        simulate(problem, plan, config={"dt": 0.1})  # type: ignore[arg-type]


def test_a_run_too_long_on_straight_lines_is_refused_before_any_path_is_built(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The straight-line bound (4 x 1000 m at 0.22 m/s + 120 s: about 1e5 steps) beats a budget of
    1e4 steps, so no path is built; a budget above it lets the run through that check."""
    import mrta.sim.engine as engine

    problem = Problem((Robot("r0", (0, 0)),), (Task("t0", (0, 0), (1000, 0)),))
    plan = Plan({"r0": ["t0"]})

    def no_paths(*args: object) -> None:
        raise AssertionError("paths were built")

    monkeypatch.setattr(engine, "plan_waypoints", no_paths)
    monkeypatch.setenv("MRTA_MAX_SIM_STEPS", "10000")
    with pytest.raises(InputError, match="the run may take up to"):
        simulate(problem, plan, config=SimConfig(dt=0.2))
    monkeypatch.setenv("MRTA_MAX_SIM_STEPS", "200000")
    with pytest.raises(AssertionError, match="paths were built"):
        simulate(problem, plan, config=SimConfig(dt=0.2))
