"""One robot's agent without ROS: requests, poses, events and /mrta/cbba messages in, routes out."""

from __future__ import annotations

import json

import pytest

from mrta.errors import InputError
from mrta.generate import paper_scenario
from mrta.ros.agent import RobotAllocator

IDS = ["r0", "r1", "r2"]


def _fleet(range_m: float | None = None) -> list[RobotAllocator]:
    problem = paper_scenario(8, seed=1)
    agents = [RobotAllocator(r, IDS, range_m=range_m) for r in IDS]
    for a in agents:
        for r in problem.robots:
            a.on_pose(r.id, r.start)
        for t in problem.tasks[:5]:  # only the first five requests reach every agent
            a.on_request(t.id, t.pickup, t.dropoff, 0.0)
    extra = problem.tasks[5]
    agents[0].on_request(extra.id, extra.pickup, extra.dropoff, 1.0)
    return agents


def _rounds(agents: list[RobotAllocator], n: int = 30) -> None:
    for _ in range(n):
        out = [json.loads(json.dumps(a.step())) for a in agents]  # as on the wire
        for a in agents:
            for msg in out:
                a.on_message(msg)


def test_agents_agree_and_share_every_task_once() -> None:
    """Gossip spreads the request only r0 heard; CBBA splits all six tasks without overlap."""
    agents = _fleet()
    _rounds(agents)
    assert all(a.converged for a in agents)
    routes = [a.route for a in agents]
    done = sorted(t for r in routes for t in r)
    assert done == sorted(f"t{k}" for k in range(6))
    assert all(a.new_route() is not None for a in agents)
    assert all(a.new_route() is None for a in agents)  # published once


def test_out_of_range_messages_are_dropped() -> None:
    """With range 4.5 r1 hears no one: it plans every task alone."""
    agents = _fleet(range_m=4.5)
    _rounds(agents)
    assert sorted(agents[1].route) == [f"t{k}" for k in range(5)]
    assert "t5" not in agents[1].tasks


def test_pickup_and_delivery_events() -> None:
    """A pickup takes the task out of every agent's open set; the delivery is reported."""
    agents = _fleet()
    _rounds(agents)
    owner = next(a for a in agents if a.route)
    task = owner.route[0]
    owner.on_status("reached_pickup", task, 10.0)
    assert owner.carrying == task and task not in owner.route
    assert owner.stops()[0][1:] == ("dropoff", task)
    _rounds(agents)
    assert all(task not in a.route for a in agents)
    owner.on_status("delivered", task, 20.0)
    rows = owner.task_states()
    assert rows[0]["id"] == task and rows[0]["status"] == "delivered"
    assert rows[0]["pickup_s"] == 10.0 and rows[0]["dropoff_s"] == 20.0


def test_bad_options_are_refused() -> None:
    """An unknown robot or a bad range is one clear error."""
    with pytest.raises(InputError, match="not in the fleet"):
        RobotAllocator("r9", IDS)
    with pytest.raises(InputError, match="range must be a positive"):
        RobotAllocator("r0", IDS, range_m=-1.0)


def test_a_task_the_running_table_gives_away_leaves_the_published_route_at_once() -> None:
    """Re-allocating after a new request, a robot stops driving to what another now wins."""
    agents = _fleet()
    _rounds(agents)
    for a in agents:
        a.new_route()
    owner = next(a for a in agents if a.route)
    task = owner.route[0]
    assert owner.ceded() == set()
    # a new request starts a fresh run; mid-run, the table names another winner of ``task``
    problem = paper_scenario(8, seed=1)
    extra = problem.tasks[6]
    owner.on_request(extra.id, extra.pickup, extra.dropoff, 2.0)
    owner.step()
    assert not owner.converged
    other = (owner.me + 1) % 3
    assert owner._agent is not None
    owner._agent.z[owner._open.index(task)] = other
    assert owner.ceded() == {task}
    route = owner.new_route()
    assert route is not None and task not in route
    assert [s for s in owner.stops() if s[2] == task] == []
