"""The dispatch policies named in :data:`mrta.dispatch.policies.POLICIES`, each as documented.

The names live in :mod:`mrta.dispatch.policies` (light, for the CLI); what each
policy does lives in :mod:`mrta.dispatch.dispatcher`.
"""

from __future__ import annotations

import argparse

import pytest
from dispatch.checks import fleet_of_two

from mrta.dispatch import Dispatcher
from mrta.dispatch.cli import register
from mrta.dispatch.policies import POLICIES
from mrta.problem import Robot, Task

#: Tasks each policy plans when three arrive together at two idle robots (see the
#: dispatcher's docstring): batch waits for its window, nearest-idle gives one task
#: per idle robot, the others plan all of them (the decentralised ones on the default
#: network, where every robot hears every station and every robot).
PLANNED_AT_ONCE = {
    "replan": 3,
    "insertion": 3,
    "nearest-idle": 2,
    "batch": 0,
    "cbba": 3,
    "auction": 3,
    "cbba-aco": 3,
}


@pytest.mark.parametrize("policy", POLICIES)
def test_each_named_policy_plans_as_documented(policy: str) -> None:
    """Every name in POLICIES is a dispatcher policy and a CLI choice, and plans as it says."""
    assert set(PLANNED_AT_ONCE) == set(POLICIES), "a policy was added or removed: describe it"
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    assert parser.parse_args(["dispatch", "x.json", "--policy", policy]).policy == policy
    d = fleet_of_two(policy, batch_window=10.0)
    assert d.policy == policy
    tasks = [Task("t0", (1, 0), (1, 1)), Task("t1", (9, 0), (9, 1)), Task("t2", (5, 5), (5, 6))]
    u = d.release_many(tasks, 1.0)
    planned = [t for r in u.plan.routes.values() for t in r]
    assert len(planned) == len(set(planned)) == PLANNED_AT_ONCE[policy]
    u = d.tick(10.0)  # the end of batch's first window
    planned = [t for r in u.plan.routes.values() for t in r]
    assert len(planned) == (2 if policy == "nearest-idle" else 3)


def test_nearest_idle_is_first_in_first_out() -> None:
    """The oldest open task goes to the nearest idle robot; one task per robot."""
    d = fleet_of_two("nearest-idle")
    d.release(Task("old", (9, 0), (9, 1)), 0.0)
    u = d.release(Task("new", (1, 0), (1, 1)), 0.0)
    assert u.plan.route("b") == ("old",)  # b is nearest to the oldest
    assert u.plan.route("a") == ("new",)
    u = d.release(Task("third", (0, 0), (0, 1)), 1.0)
    assert "third" not in {t for r in u.plan.routes.values() for t in r}
    assert d.state()["tasks"][2]["status"] == "open"
    d.reached_pickup("a", "new", 1.0)
    u = d.delivered("a", "new", 2.0)
    assert u.plan.route("a") == ("third",)


def test_insertion_never_reorders() -> None:
    """insertion keeps the relative order of queued tasks."""
    d = Dispatcher([Robot("a", (0, 0), speed=1.0)], policy="insertion")
    d.release(Task("t0", (5, 0), (6, 0)), 0.0)
    d.release(Task("t1", (1, 0), (2, 0)), 0.0)
    u = d.release(Task("t2", (3, 0), (4, 0)), 0.0)
    route = u.plan.route("a")
    assert route.index("t1") < route.index("t0")
    assert set(route) == {"t0", "t1", "t2"}


def test_replan_is_no_worse_than_insertion_on_its_frame() -> None:
    """A re-plan keeps the solver's plan only when it beats the insertion plan."""
    ins, rep = fleet_of_two("insertion"), fleet_of_two("replan")
    tasks = [
        Task(f"t{k}", ((7 * k) % 10, (3 * k) % 10), ((5 * k) % 10, (k * k) % 10)) for k in range(8)
    ]
    for d in (ins, rep):
        d.release_many(tasks, 0.0)
    done_ins = sum(t.dropoff_s for t in ins.schedule.values())
    done_rep = sum(t.dropoff_s for t in rep.schedule.values())
    assert done_rep <= done_ins + 1e-9


def test_batch_waits_for_its_window() -> None:
    """batch plans released tasks only at the end of each window."""
    d = fleet_of_two("batch", batch_window=10.0)
    d.tick(0.0)
    u = d.release(Task("t0", (1, 0), (1, 1)), 1.0)
    assert not u.replanned and u.plan.route("a") == ()
    assert d.next_wakeup() == 10.0
    u = d.tick(10.0)
    assert u.replanned and u.plan.route("a") == ("t0",)
    assert d.next_wakeup() is None
