"""Online decentralised policies: knowledge by range and gossip, duplicate trips, no loss."""

from __future__ import annotations

import pytest

from mrta.comm import CommSpec, Partition
from mrta.dispatch.decentral import DECENTRAL_POLICIES, DecentralPlanner
from mrta.dispatch.dispatcher import Dispatcher
from mrta.dispatch.kinematic import KinematicFleet
from mrta.dispatch.policies import POLICIES
from mrta.dispatch.run import run_dispatch
from mrta.dispatch.scenario import DynamicInstance
from mrta.errors import InputError
from mrta.problem import Robot, Task
from tests.dispatch.checks import check_run


@pytest.mark.parametrize(
    "policy",
    [
        "cbba",
        pytest.param("auction", marks=pytest.mark.slow),
        pytest.param("cbba-aco", marks=pytest.mark.slow),
    ],
)
def test_failing_stream_every_task_delivered_once(
    policy: str, failing_stream: DynamicInstance
) -> None:
    """~80 % load, a failure, range 6 and 10 % loss: nothing lost, each delivered once."""
    d = Dispatcher(failing_stream.problem.robots, policy=policy, comm="range=6,loss=0.1")
    run = run_dispatch(failing_stream, d, KinematicFleet(d)).to_dict()
    check_run(failing_stream, run)
    dc = run["metrics"]["decentral"]
    assert dc["planning_events"] > 0 and dc["messages"] > 0 and dc["rounds_per_event"] >= 1
    assert dc["duplicate_trips"] == len(dc["duplicates"])


def test_two_robots_out_of_hearing_both_drive_and_the_later_learns_at_the_pickup() -> None:
    """Both hear the station, not each other: both claim; the slower one wastes its trip."""
    robots = [Robot("a", (0, 0), speed=1.0), Robot("b", (10, 0), speed=0.5)]
    apart = CommSpec(partitions=(Partition(0.0, 1e9, (("a",), ("b",))),))
    d = Dispatcher(robots, policy="cbba", comm=apart)
    fleet = KinematicFleet(d)
    d.release(Task("t0", (5.0, 0.0), (5.0, 4.0)), 0.0)
    assert d.plan.route("a") == ("t0",) and d.plan.route("b") == ("t0",)
    for t in range(1, 40):
        fleet.advance_to(float(t))
    m = d.metrics()
    assert m["num_delivered"] == 1
    dc = m["decentral"]
    assert dc["duplicate_trips"] == 1
    assert dc["duplicates"][0]["robot"] == "b"
    assert dc["wasted_m"] == pytest.approx(5.0)
    assert d.plan.route("b") == ()


def test_a_task_no_robot_hears_waits_until_one_comes_near() -> None:
    """Out of every robot's range, a task is planned once a robot drives within range."""
    robots = [Robot("a", (0, 0), speed=1.0)]
    d = Dispatcher(robots, policy="auction", comm="range=3")
    d.release(Task("far", (8.0, 0.0), (9.0, 0.0)), 0.0)
    assert d.plan.route("a") == ()
    d.release(Task("near", (1.0, 0.0), (6.0, 0.0)), 0.0)
    assert d.plan.route("a") == ("near",)
    fleet = KinematicFleet(d)
    for t in range(1, 60):
        fleet.advance_to(float(t))
    assert d.metrics()["num_delivered"] == 2


def test_news_of_a_put_down_item_beats_older_news_that_it_was_taken() -> None:
    """Knowledge is versioned by time: the newer 'open again' wins over 'taken'."""
    p = DecentralPlanner("cbba", "range=5", ["a", "b"])
    pos = {"a": (0.0, 0.0), "b": (1.0, 0.0)}
    p.announce({"t": (0.5, 0.0)}, pos, 0.0)
    p.learn_taken("a", "t", 1.0)
    p.gossip(pos, 1.0, ["a", "b"])
    assert not p.believes_open("b", "t")
    p.announce({"t": (0.5, 0.0)}, pos, 2.0)
    assert p.believes_open("a", "t") and p.believes_open("b", "t")


def test_policies_and_bad_comm() -> None:
    """The three policies are listed; a network for a central policy is refused."""
    assert set(DECENTRAL_POLICIES) <= set(POLICIES)
    robots = [Robot("a", (0, 0))]
    with pytest.raises(InputError, match="applies to the policies cbba"):
        Dispatcher(robots, policy="replan", comm="range=5")
    with pytest.raises(InputError, match="loss must lie"):
        Dispatcher(robots, policy="cbba", comm="loss=3")
    with pytest.raises(ValueError, match="not a decentralised policy"):
        DecentralPlanner("replan", None, ["a"])


def test_an_idle_robot_drives_to_its_listening_post_and_hears_a_far_task() -> None:
    """Idle with nothing known, a robot drives to its listening post, and hears from there."""
    robots = [Robot("a", (0, 0), speed=1.0)]
    d = Dispatcher(robots, policy="cbba", comm="range=3")
    d.release_many(
        [
            Task("t0", (0.0, 1.0), (0.0, -6.0)),
            Task("t1", (0.0, -6.5), (6.0, -6.5)),  # heard on the way down
            Task("far", (3.2, -1.0), (3.2, -1.5)),  # more than 3 m from the whole route
        ],
        0.0,
    )
    fleet = KinematicFleet(d)
    for t in range(1, 16):
        fleet.advance_to(float(t))
    assert d.metrics()["num_delivered"] == 2 and d.status("a") == "idle"
    stop = d.next_stop("a")  # the box of the stops heard of: (0, -6.5) to (6, 1)
    assert stop is not None and (stop.kind, stop.task) == ("listen", "")
    assert stop.point == pytest.approx((3.0, -2.75))
    for t in range(16, 40):
        fleet.advance_to(float(t))
    assert d.metrics()["num_delivered"] == 3


def test_the_listening_post_is_the_centre_of_the_robots_strip() -> None:
    """Robot k of those at work listens at the centre of strip k of the pickups' box."""
    p = DecentralPlanner("cbba", "range=50", ["a", "b", "c"])
    pos = {"a": (0.0, 0.0), "b": (0.0, 0.0), "c": (0.0, 0.0)}
    p.announce({"t0": (0.0, 0.0), "t1": (10.0, 15.0)}, pos, 0.0)
    p.gossip(pos, 0.0, ["a", "b", "c"])
    assert p.listening_post("a", (0.0, 0.0), 0.0) == pytest.approx((5.0, 2.5))
    assert p.listening_post("b", (0.0, 0.0), 0.0) == pytest.approx((5.0, 7.5))
    assert p.listening_post("c", (5.0, 12.0), 0.0) is None  # within a metre already
    # "b" fails: once the others have not heard of it for ALIVE_S, they share its strip
    p.gossip(pos, 30.0, ["a", "c"])
    assert p.listening_post("c", (0.0, 0.0), 30.0) == pytest.approx((5.0, 12.5))
    p.gossip(pos, 61.0, ["a", "c"])
    assert p.listening_post("a", (0.0, 0.0), 61.0) == pytest.approx((5.0, 3.75))
    assert p.listening_post("c", (0.0, 0.0), 61.0) == pytest.approx((5.0, 11.25))
    assert DecentralPlanner("cbba", None, ["a"]).listening_post("a", (0.0, 0.0)) is None


def test_a_robot_trusts_the_claims_of_a_mate_it_heard_lately_unless_it_went_down() -> None:
    """Claims agreed in a group are kept by its members; out of hearing, they are trusted."""
    p = DecentralPlanner("cbba", "range=4", ["a", "b"])
    near = {"a": (0.0, 0.0), "b": (1.0, 0.0)}
    p.announce({"t": (0.5, 0.0)}, near, 0.0)
    p.gossip(near, 0.0, ["a", "b"])
    p.claims["a"]["t"] = p.claims["b"]["t"] = ("b", 0.0)  # as a plan of the group leaves them
    apart = {"a": (0.0, 0.0), "b": (9.0, 0.0)}
    p.gossip(apart, 10.0, ["a", "b"])
    assert p.trusted_claim("a", "t", 10.0) == "b"  # "a" leaves "t" to "b"
    assert p.trusted_claim("a", "t", 100.0) is None  # not heard of "b" for too long
    p.robot_down("b", {"a": (0.0, 0.0), "b": (3.0, 0.0)}, 20.0)  # "a" is near when "b" fails
    assert p.trusted_claim("a", "t", 20.0) is None
    p.gossip(near, 30.0, ["a", "b"])
    assert p.trusted_claim("a", "t", 30.0) is None  # in one group: re-planned together
