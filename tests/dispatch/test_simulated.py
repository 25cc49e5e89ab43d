"""The ir-sim executor on tiny maps: arrivals, deliveries, failures, stuck robots."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrta.dispatch import Dispatcher
from mrta.dispatch.simulated import SimulatedFleet
from mrta.maps import FreeSpace, OccupancyGrid
from mrta.problem import Robot, Task
from mrta.sim import SimConfig

TOL = SimConfig().goal_tolerance


def _open_floor() -> FreeSpace:
    """A 4 m x 2 m room without obstacles."""
    return OccupancyGrid.from_blocked(np.zeros((40, 80), bool), 0.05).inflate()


def _run(fleet: SimulatedFleet) -> list[dict[str, object]]:
    events = []
    while (t := fleet.next_event_time()) is not None:
        events += fleet.advance_to(t)
    return events


def test_one_task_is_driven_and_reported() -> None:
    """Pickup then drop-off, no faster than the speed allows, service time waited, all told."""
    speed, service = 0.2, 1.0
    d = Dispatcher([Robot("a", (0.5, 1.0), speed=speed)], policy="insertion", costs=_open_floor())
    fleet = SimulatedFleet(d, _open_floor())
    d.release(Task("t0", (1.5, 1.0), (2.5, 1.0), pickup_service=service), 0.0)
    events = _run(fleet)
    fleet.close()
    assert [(e["robot"], e["task"], e["type"]) for e in events] == [
        ("a", "t0", "pickup"),
        ("a", "t0", "dropoff"),
    ]
    pickup, dropoff = (float(e["time"]) for e in events)  # type: ignore[arg-type]
    assert pickup >= (1.0 - TOL) / speed
    assert dropoff - pickup >= service + (1.0 - 2 * TOL) / speed
    assert math.dist(fleet.positions()["a"], (2.5, 1.0)) <= TOL + 1e-9
    assert fleet.distances()["a"] >= 2.0 - TOL
    assert fleet.busy_times()["a"] == pytest.approx(dropoff)  # busy from 0 to the drop-off
    assert d.status("a") == "idle" and d.state()["tasks"][0]["dropoff_s"] == dropoff
    assert fleet.report() == {"collisions": 0, "waiting_s": {"a": 0.0}, "stuck": []}


def test_a_failed_robot_stops_and_another_takes_its_task() -> None:
    """A robot the dispatcher marks failed stands still; the other robot delivers its task."""
    space = _open_floor()
    robots = [Robot("a", (0.3, 0.5), speed=0.2), Robot("b", (3.7, 1.7), speed=0.2)]
    d = Dispatcher(robots, policy="insertion", costs=space)
    fleet = SimulatedFleet(d, space)
    d.release(Task("t0", (1.5, 0.5), (1.5, 1.5)), 0.0)  # 1.2 m from a, 2.5 m from b
    assert d.plan.route("a") == ("t0",)
    fleet.advance_to(1.0)
    here, driven = fleet.positions()["a"], fleet.distances()["a"]
    assert 0.0 < driven <= 0.2 * 1.0 + 1e-9
    d.fail("a", fleet.time, here)
    events = _run(fleet)
    fleet.close()
    assert [(e["robot"], e["type"]) for e in events] == [("b", "pickup"), ("b", "dropoff")]
    assert fleet.positions()["a"] == pytest.approx(here, abs=1e-6)
    assert fleet.distances()["a"] == pytest.approx(driven, abs=1e-6)
    assert d.state()["tasks"][0]["robot"] == "b" and d.status("b") == "idle"


def test_a_robot_that_cannot_get_through_is_reported_stuck() -> None:
    """In a dead end blocked by a standing robot, the driver is failed after stuck_time."""
    occ = np.ones((40, 120), dtype=bool)  # 6 m x 2 m of wall
    occ[14:26, 2:110] = False  # a corridor 0.6 m wide, y 0.7..1.3 m, x 0.1..5.5 m
    space = OccupancyGrid.from_blocked(occ, 0.05).inflate()
    robots = [Robot("a", (0.5, 1.0)), Robot("b", (5.2, 1.0))]
    d = Dispatcher(robots, policy="insertion", costs=space)
    cfg = SimConfig(stuck_time=3.0)
    fleet = SimulatedFleet(d, space, cfg)
    d.release(Task("t0", (5.2, 1.0), (0.5, 1.0)), 0.0)  # b stands on it; a stands on its drop
    assert d.plan.route("b") == ("t0",)
    while not fleet.stuck:
        assert fleet.time < 100.0
        fleet.advance_to(fleet.time + 1.0)
    fleet.close()
    (stuck,) = fleet.stuck
    assert (stuck["robot"], stuck["task"]) == ("b", "t0")
    vmax = robots[1].speed
    assert stuck["time"] >= fleet.distances()["b"] / vmax + cfg.stuck_time
    assert d.status("b") == "failed"
    # the item is put down where b stood, and a (the only working robot) is sent to fetch it
    assert d.task("t0").pickup == pytest.approx(fleet.positions()["b"], abs=0.05)
    assert d.plan.route("a") == ("t0",)
    assert fleet.report()["collisions"] == 0


@pytest.mark.slow
def test_an_idle_decentral_robot_drives_to_its_listening_post_and_stops_there() -> None:
    """Under cbba an idle robot with nothing to do drives to its post; arrived, it stands."""
    space = _open_floor()
    d = Dispatcher([Robot("a", (0.5, 1.0), speed=0.5)], policy="cbba", costs=space)
    fleet = SimulatedFleet(d, space)
    d.release_many([Task("t0", (1.0, 0.5), (0.5, 1.5)), Task("t1", (3.0, 1.5), (0.5, 0.5))], 0.0)
    events = _run(fleet)
    fleet.close()
    assert [e["type"] for e in events] == ["pickup", "dropoff", "pickup", "dropoff"]
    # the box of the stops heard of is (0.5, 0.5) - (3, 1.5): its centre is the post
    assert math.dist(fleet.positions()["a"], (1.75, 1.0)) <= 0.3
    assert d.next_stop("a") is None and d.status("a") == "idle"
