"""The exact kinematic executor: motion, arrivals, services, failures, against times by hand."""

from __future__ import annotations

import math

import pytest
from dispatch.checks import fleet_of_two

from mrta.dispatch import Dispatcher, KinematicFleet
from mrta.errors import InputError
from mrta.problem import Robot, Task


def test_kinematic_fleet_drives_exactly() -> None:
    """Events come at distance / speed, delivered once, in time order."""
    d = fleet_of_two("insertion")
    fleet = KinematicFleet(d)
    d.release(Task("t0", (3, 4), (3, 0)), 0.0)
    events = fleet.advance_to(100.0)
    assert [(e["type"], e["robot"], e["time"]) for e in events] == [
        ("pickup", "a", 5.0),
        ("dropoff", "a", 9.0),
    ]
    assert fleet.distances()["a"] == pytest.approx(9.0)
    assert fleet.busy_times()["a"] == pytest.approx(9.0)
    assert fleet.next_event_time() is None


def test_service_times_and_ready_are_driven_as_planned() -> None:
    """Service times and a late-ready robot: the fleet's events match the planned schedule."""
    robots = [Robot("a", (0, 0), speed=1.0, ready=10.0)]
    d = Dispatcher(robots, policy="insertion")
    fleet = KinematicFleet(d)
    u = d.release(Task("t0", (3, 4), (3, 0), pickup_service=2.0, dropoff_service=3.0), 0.0)
    planned = u.schedule["t0"]
    assert (planned.pickup_s, planned.dropoff_s) == (15.0, 24.0)
    events = fleet.advance_to(100.0)
    assert [(e["type"], e["time"]) for e in events] == [("pickup", 15.0), ("dropoff", 24.0)]
    assert fleet.busy_times()["a"] == pytest.approx(14.0)


def test_fleet_starts_tell_the_dispatcher() -> None:
    """A robot that starts away from its instance start is planned from where it is."""
    d = Dispatcher([Robot("a", (0, 0), speed=1.0)], policy="insertion")
    KinematicFleet(d, starts={"a": (3, 0)})
    u = d.release(Task("t0", (3, 4), (3, 0)), 0.0)
    assert u.schedule["t0"].pickup_s == pytest.approx(4.0)


def test_positions_part_way_along_a_leg() -> None:
    """Between events a robot is speed * time along its leg; the dispatcher hears where."""
    d = Dispatcher([Robot("a", (0, 0), speed=0.5)], policy="insertion")
    fleet = KinematicFleet(d)
    d.release(Task("t0", (3, 4), (3, 0)), 0.0)
    assert fleet.advance_to(4.0) == []
    # 2 m of the 5 m towards (3, 4): (0.6, 0.8) * 2
    assert fleet.positions()["a"] == pytest.approx((1.2, 1.6))
    assert d.state()["robots"][0]["position"] == pytest.approx([1.2, 1.6])
    assert fleet.distances()["a"] == pytest.approx(2.0)
    assert fleet.next_event_time() == pytest.approx(10.0)
    assert [e["type"] for e in fleet.advance_to(12.0)] == ["pickup"]
    assert fleet.positions()["a"] == pytest.approx((3.0, 3.0))  # 1 m down from the pickup
    assert fleet.next_event_time() == pytest.approx(18.0)


def test_paths_are_driven_through() -> None:
    """With ``paths`` a robot drives through the given corner points: times from their length."""
    calls: list[tuple[tuple[float, float], tuple[float, float]]] = []

    def via_corner(a: tuple[float, float], b: tuple[float, float]) -> list[tuple[float, float]]:
        calls.append((a, b))
        return [a, (a[0], b[1]), b]  # up first, then across

    d = Dispatcher([Robot("a", (0, 0), speed=1.0)], policy="insertion")
    fleet = KinematicFleet(d, paths=via_corner)
    d.release(Task("t0", (3, 4), (6, 0)), 0.0)
    fleet.advance_to(5.0)
    assert fleet.positions()["a"] == pytest.approx((1.0, 4.0))  # 4 m up, 1 m across
    events = fleet.advance_to(50.0)
    # (0,0) -> (0,4) -> (3,4): 7 m; (3,4) -> (3,0) -> (6,0): 7 m
    assert [(e["type"], e["time"]) for e in events] == [("pickup", 7.0), ("dropoff", 14.0)]
    assert calls == [((0.0, 0.0), (3.0, 4.0)), ((3.0, 4.0), (6.0, 0.0))]
    assert fleet.distances()["a"] == pytest.approx(14.0)


def test_events_of_two_robots_come_in_time_order_however_time_is_cut() -> None:
    """Both robots' events interleave by time; advancing in pieces gives the same events."""
    tasks = [Task("t0", (0, 1), (0, 5)), Task("t1", (10, 2), (10, 3))]
    runs = []
    for stops in ([100.0], [0.5, 2.5, 2.5, 4.0, 100.0]):
        d = fleet_of_two("insertion")
        fleet = KinematicFleet(d)
        d.release_many(tasks, 0.0)
        runs.append([e for t in stops for e in fleet.advance_to(t)])
    expected = [(1.0, "a", "pickup"), (2.0, "b", "pickup"), (3.0, "b", "dropoff")]
    expected.append((5.0, "a", "dropoff"))
    for events in runs:
        assert [(e["time"], e["robot"], e["type"]) for e in events] == expected


def test_a_new_stop_is_driven_from_where_the_robot_is() -> None:
    """When a release changes a driving robot's next stop, it heads there from its position."""
    d = Dispatcher([Robot("a", (0, 0), speed=1.0)], policy="insertion")
    fleet = KinematicFleet(d)
    d.release(Task("far", (10, 0), (10, 1)), 0.0)
    fleet.advance_to(4.0)
    u = d.release(Task("near", (4, 2), (4, 3)), 4.0)
    stop = d.next_stop("a")
    assert stop is not None
    arrive = 4.0 + math.dist((4.0, 0.0), stop.point)
    first = fleet.advance_to(100.0)[0]
    assert (first["task"], first["type"], first["time"]) == (stop.task, "pickup", arrive)
    assert u.schedule[stop.task].pickup_s == pytest.approx(arrive)


def test_a_failed_robot_stands_and_its_item_is_fetched_where_it_fell() -> None:
    """A failure stops the robot where it is; another fetches the item from there."""
    d = fleet_of_two("insertion")
    fleet = KinematicFleet(d)
    d.release(Task("t0", (4, 0), (4, 3)), 0.0)  # a is nearer: 4 m against 6 m
    fleet.advance_to(5.0)  # a picked up at 4 s and is 1 m up the loaded leg
    assert fleet.positions()["a"] == pytest.approx((4.0, 1.0))
    d.fail("a", 5.0, fleet.positions()["a"])
    assert fleet.next_event_time() == pytest.approx(5.0 + math.dist((10, 0), (4, 1)))
    events = fleet.advance_to(100.0)
    pickup = 5.0 + math.dist((10, 0), (4, 1))
    assert [(e["robot"], e["type"]) for e in events] == [("b", "pickup"), ("b", "dropoff")]
    assert [e["time"] for e in events] == pytest.approx([pickup, pickup + 2.0])
    assert fleet.positions()["a"] == pytest.approx((4.0, 1.0))
    assert fleet.distances()["a"] == pytest.approx(5.0)
    assert fleet.busy_times()["a"] == pytest.approx(5.0)
    assert fleet.positions()["b"] == pytest.approx((4.0, 3.0))


def test_a_recovered_robot_drives_again() -> None:
    """After recovery a robot takes work again and drives it from where it stood."""
    d = Dispatcher([Robot("a", (0, 0), speed=2.0)], policy="insertion")
    fleet = KinematicFleet(d)
    d.fail("a", 0.0)
    d.release(Task("t0", (6, 8), (6, 0)), 1.0)
    assert fleet.advance_to(20.0) == [] and fleet.positions()["a"] == (0.0, 0.0)
    d.recover("a", 20.0)
    events = fleet.advance_to(100.0)
    assert [(e["type"], e["time"]) for e in events] == [("pickup", 25.0), ("dropoff", 29.0)]


@pytest.mark.parametrize("t", [4.0, math.nan, math.inf])
def test_advancing_backwards_or_to_no_time_is_refused(t: float) -> None:
    """The fleet moves forward only, to a finite time."""
    fleet = KinematicFleet(fleet_of_two())
    fleet.advance_to(5.0)
    with pytest.raises(InputError, match=r"it is at 5\.0 s already"):
        fleet.advance_to(t)


def test_starts_of_unknown_robots_are_refused() -> None:
    """Starts must name robots of the dispatcher's fleet."""
    with pytest.raises(InputError, match="unknown robot\\(s\\) 'zz'"):
        KinematicFleet(fleet_of_two(), starts={"a": (1, 1), "zz": (0, 0)})


def test_metres_driven_before_carry_on() -> None:
    """``driven`` sets each robot's odometer; an unknown robot is refused."""
    fleet = KinematicFleet(fleet_of_two(), driven={"a": 12.5})
    assert fleet.distances() == {"a": 12.5, "b": 0.0}
    with pytest.raises(InputError, match="driven names unknown robot 'zz'"):
        KinematicFleet(fleet_of_two(), driven={"zz": 1.0})
