"""The dispatcher's state machine, rules, policies and errors."""

from __future__ import annotations

import copy

import pytest
from dispatch.checks import fleet_of_two

from mrta.dispatch import POLICIES, Dispatcher
from mrta.errors import InputError
from mrta.problem import Robot, Task


def test_schedule_follows_the_time_rule() -> None:
    """Arrival = ready + distance / speed; completion adds the loaded leg."""
    d = fleet_of_two()
    u = d.release(Task("t0", (3, 4), (3, 0)), 2.0)
    assert u.plan.route("a") == ("t0",)
    assert u.schedule["t0"].pickup_s == pytest.approx(7.0)
    assert u.schedule["t0"].dropoff_s == pytest.approx(11.0)


@pytest.mark.parametrize("policy", POLICIES)
def test_carried_item_stays_with_its_robot(policy: str) -> None:
    """After a pickup, no later plan moves the item or puts anything before its drop-off."""
    d = fleet_of_two(policy, batch_window=1.0)
    d.release(Task("t0", (1, 0), (9, 0)), 0.0)
    d.tick(1.0)
    assert d.plan.route("a")[0] == "t0"
    d.reached_pickup("a", "t0", 1.0)
    for k in range(6):  # new work right next to robot a and to the drop-off
        u = d.release(Task(f"n{k}", (1.0 + k, 0.1), (0, 5)), 2.0 + k)
        d.tick(2.5 + k)
        assert u.plan.route("a")[:1] == ("t0",)
        assert "t0" not in u.reassigned
    assert d.status("a") == "carrying"
    assert d.next_stop("a").kind == "dropoff"  # type: ignore[union-attr]


def test_failure_puts_the_item_down_as_a_new_pickup() -> None:
    """A failed robot stops; its item becomes a pickup where it stood, same drop-off."""
    d = fleet_of_two("replan")
    d.release(Task("t0", (1, 0), (5, 0)), 0.0)
    d.reached_pickup("a", "t0", 1.0)
    u = d.fail("a", 3.0, (3.0, 0.0))
    assert d.status("a") == "failed"
    assert u.plan.route("a") == ()
    assert d.task("t0").pickup == (3.0, 0.0)
    assert d.task("t0").dropoff == (5.0, 0.0)
    assert u.plan.route("b") == ("t0",)
    assert u.reassigned == ["t0"]
    # robot b drives from (10, 0) to (3, 0), then to (5, 0)
    assert u.schedule["t0"].pickup_s == pytest.approx(10.0)
    assert u.schedule["t0"].dropoff_s == pytest.approx(12.0)
    assert d.next_stop("a") is None
    u = d.recover("a", 4.0)  # it stands on the item: the re-plan gives it back
    assert u.plan.route("a") == ("t0",)
    assert u.reassigned == ["t0"]
    state = d.state()
    t0 = next(t for t in state["tasks"] if t["id"] == "t0")
    assert t0["put_down"] == [{"robot": "a", "time": 3.0, "at": [3.0, 0.0]}]
    assert t0["pickup_s"] == 1.0  # the first pickup is kept
    assert state["robots"][0]["failures"] == [[3.0, 4.0]]


@pytest.mark.parametrize(
    ("event", "message"),
    [
        (lambda d: d.release(Task("t0", (0, 0), (1, 1)), 5.0), "released already"),
        (lambda d: d.release(Task("x", (0, 0), (1, 1)), 1.0), "goes backwards"),
        (lambda d: d.reached_pickup("zz", "t0", 6.0), "unknown robot 'zz'"),
        (lambda d: d.reached_pickup("a", "nope", 6.0), "unknown task 'nope'"),
        (lambda d: d.delivered("b", "t0", 6.0), "robot 'b' carries nothing"),
        (lambda d: d.recover("a", 6.0), "has not failed"),
        (lambda d: d.position("a", (float("nan"), 0), 6.0), "not a finite point"),
        (lambda d: d.reached_pickup("b", "t0", 6.0), "not queued for robot 'b'"),
    ],
)
def test_bad_events_raise_and_change_nothing(event: object, message: str) -> None:
    """A bad event raises a one-line InputError; the state is as before."""
    d = fleet_of_two()
    d.release(Task("t0", (1, 0), (1, 1)), 2.0)
    before = copy.deepcopy(d.state())
    with pytest.raises(InputError, match=message):
        event(d)  # type: ignore[operator]
    assert d.state() == before


def test_failing_twice_is_an_error() -> None:
    """A robot that is down cannot fail again."""
    d = fleet_of_two()
    d.fail("a", 1.0)
    with pytest.raises(InputError, match="has failed already"):
        d.fail("a", 2.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"policy": "magic"}, "unknown policy 'magic'"),
        ({"replan_budget": 0.0}, "replan budget must be > 0"),
        ({"replan_iterations": 0}, "replan iterations must be an integer >= 1"),
        ({"objective": "speed"}, "objective 'speed'"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"batch_window": -3}, "batch window"),
    ],
)
def test_bad_options(kwargs: dict[str, object], message: str) -> None:
    """Every option is checked when the dispatcher is made."""
    with pytest.raises(InputError, match=message):
        Dispatcher([Robot("a", (0, 0))], **kwargs)  # type: ignore[arg-type]


def test_all_robots_down_leaves_tasks_open_then_reported() -> None:
    """With every robot failed tasks wait; close() reports them with the reason."""
    d = fleet_of_two()
    d.fail("a", 0.0)
    d.fail("b", 0.0)
    u = d.release(Task("t0", (1, 0), (1, 1)), 1.0)
    assert all(not r for r in u.plan.routes.values())
    u = d.close(2.0)
    assert u.rejected and "has failed" in u.rejected[0][1]
    assert d.state()["tasks"][0]["status"] == "undelivered"


def test_skills_reject_and_restrict() -> None:
    """A task nobody can do is rejected with the reason; a skilled task goes to a skilled robot."""
    robots = [Robot("a", (0, 0), speed=1.0), Robot("b", (9, 0), speed=1.0, skills=("lift",))]
    for policy in POLICIES:
        d = Dispatcher(robots, policy=policy, replan_iterations=5, batch_window=1.0)
        u = d.release(Task("x", (0, 1), (0, 2), skills=("fly",)), 0.0)
        assert u.rejected == [("x", "no robot has the skills ['fly']")]
        d.release(Task("t", (0, 1), (0, 2), skills=("lift",)), 0.5)
        u = d.tick(1.0)
        assert u.plan.route("b") == ("t",) and u.plan.route("a") == ()


def test_map_points_in_obstacles_are_rejected() -> None:
    """On a map, a task whose pickup lies in a wall is rejected with the map's reason."""
    import numpy as np

    from mrta.maps import OccupancyGrid

    blocked = np.zeros((100, 100), bool)
    blocked[:80, 48:52] = True  # a wall x 2.4..2.6 m, y 0..4 m
    grid = OccupancyGrid.from_blocked(blocked, 0.05)
    d = Dispatcher([Robot("a", (1.0, 1.0), speed=1.0)], policy="insertion", costs=grid)
    u = d.release(Task("in_wall", (2.5, 1.0), (1.0, 4.5)), 0.0)
    assert u.rejected and "lies in an obstacle" in u.rejected[0][1]
    u = d.release(Task("around", (4.0, 1.0), (1.0, 4.5)), 0.0)
    assert u.plan.route("a") == ("around",)
    # the wall makes the robot drive around it: more than the straight 3 m
    assert u.schedule["around"].pickup_s > 6.0


def test_replan_after_an_objective_change() -> None:
    """replan(t) plans at once, with the objective as it is now."""
    from mrta.objectives import parse_objective

    d = fleet_of_two("replan")
    d.release_many([Task("near", (1, 0), (1, 1)), Task("far", (0, 8), (0, 9))], 0.0)
    d.objective = parse_objective("distance")
    u = d.replan(0.0)
    assert u.replanned
    assert sorted(t for r in u.plan.routes.values() for t in r) == ["far", "near"]


@pytest.mark.parametrize("policy", POLICIES)
def test_a_restored_snapshot_goes_on_as_the_original(policy: str) -> None:
    """restore(snapshot()) through JSON: same state and plan, then the same answers to events."""
    import json

    def make() -> Dispatcher:
        return fleet_of_two(policy, batch_window=1.0)

    d = make()
    d.release_many([Task(f"t{k}", (1.0 + k, 0.5), (2.0 + k, 3.0)) for k in range(5)], 0.0)
    d.tick(1.0)
    carrier = next(rid for rid in ("a", "b") if d.plan.route(rid))
    first = d.plan.route(carrier)[0]
    d.reached_pickup(carrier, first, 2.0)
    d.fail("b", 3.0, (9.0, 0.0))
    copy_ = make()
    copy_.restore(json.loads(json.dumps(d.snapshot())))
    assert copy_.state() == d.state() and copy_.plan == d.plan
    assert copy_.schedule == d.schedule and copy_.now == d.now
    for dd in (d, copy_):
        dd.recover("b", 4.0)
    u1 = d.release(Task("late", (5, 5), (6, 6)), 5.0)
    u2 = copy_.release(Task("late", (5, 5), (6, 6)), 5.0)
    assert (u1.plan, u1.schedule) == (u2.plan, u2.schedule)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda s: s["robots"].pop(), "this fleet has"),
        (lambda s: s["tasks"][0].update(status="lost"), "unknown status 'lost'"),
        (lambda s: s["robots"][0].update(route=["nope"]), "holds task 'nope'"),
        (lambda s: s.pop("rng"), "cannot be read: KeyError"),
    ],
)
def test_a_snapshot_that_does_not_hold_together_is_refused(change: object, message: str) -> None:
    """Other robots, a bad status, a route naming no open task, a missing key: InputError."""
    d = fleet_of_two("insertion")
    d.release(Task("t0", (1, 0), (5, 0)), 0.0)
    snap = d.snapshot()
    change(snap)  # type: ignore[operator]
    with pytest.raises(InputError, match=message):
        fleet_of_two("insertion").restore(snap)


def test_restore_needs_a_new_dispatcher() -> None:
    """A dispatcher that has had events refuses to take up a snapshot."""
    d = fleet_of_two("insertion")
    d.release(Task("t0", (1, 0), (5, 0)), 0.0)
    with pytest.raises(InputError, match="needs a new dispatcher"):
        d.restore(d.snapshot())
