"""What a robot is sent, from the dispatcher's state (no ROS needed)."""

from __future__ import annotations

from mrta.dispatch import Dispatcher
from mrta.maps import as_free_space, default_map
from mrta.problem import Robot, Task
from mrta.ros.route import robot_route, robot_routes

TASKS = [Task("t0", (1, 1), (4, 12), pickup_service=2.0), Task("t1", (1, 8), (3, 8))]


def dispatcher() -> Dispatcher:
    """One robot at the origin with both tasks, the first one picked up."""
    d = Dispatcher([Robot("r0", (0.0, 0.0))], policy="insertion")
    d.release_many(TASKS, 0.0)
    return d


def test_a_carried_item_is_dropped_off_first() -> None:
    """After a pickup the route starts with that drop-off; stop indices point at the stops."""
    d = dispatcher()
    first = d.plan.route("r0")[0]
    d.reached_pickup("r0", first, 10.0)
    route = robot_routes(d.state(), d.task, d.schedule)["r0"]
    assert route.status == "carrying"
    assert (route.stops[0].kind, route.stops[0].task) == ("dropoff", first)
    assert len(route.stops) == 3  # drop-off of the carried item, then pickup + drop-off
    assert [route.points[i] for i in route.indices] == list(route.stops)
    assert all(eta is not None and eta >= 10.0 for eta in route.etas)


def test_on_a_map_via_points_lie_between_the_stops() -> None:
    """Geodesic paths add via points; indices still name the stops; services come along."""
    d = dispatcher()
    space = as_free_space(default_map())
    route = robot_route(d.state()["robots"][0], d.task, d.schedule, space)
    assert route.warning is None and len(route.points) > len(route.stops) + 1
    assert [route.points[i] for i in route.indices] == list(route.stops)
    entry = route.to_dict()
    t0_pickup = next(s for s in entry["stops"] if s["task"] == "t0" and s["kind"] == "pickup")
    assert t0_pickup["service_s"] == 2.0 and entry["route"] == list(d.plan.route("r0"))


def test_same_stops_keep_the_path_and_new_times() -> None:
    """A route with unchanged stops reuses the previous path (the robot is on it)."""
    d = dispatcher()
    space = as_free_space(default_map())
    before = robot_route(d.state()["robots"][0], d.task, d.schedule, space)
    d.position("r0", (0.5, 0.2), 3.0)
    after = robot_route(d.state()["robots"][0], d.task, d.schedule, space, before)
    assert after.points == before.points and after.position == (0.5, 0.2)


def test_a_start_in_a_wall_falls_back_to_straight_lines() -> None:
    """A pose inside the inflated walls cannot be routed: straight lines, with a warning."""
    d = Dispatcher([Robot("r0", (2.0, 5.0))], policy="insertion")  # (2, 5) lies in a rack
    d.release(Task("t0", (1, 8), (3, 8)), 0.0)
    route = robot_route(d.state()["robots"][0], d.task, d.schedule, as_free_space(default_map()))
    assert route.warning is not None and "straight lines" in route.warning
    assert len(route.points) == 3
