"""Tests of mrta.sim.traffic: robots meeting head-on in a narrow aisle make way."""

from __future__ import annotations

import numpy as np
import pytest

import mrta.sim.traffic as traffic
from mrta.maps import OccupancyGrid
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.sim import simulate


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


def test_without_backing_off_they_deadlock(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same meeting without the back-off rule ends with stuck robots (what it fixes)."""
    monkeypatch.setattr(traffic, "MAX_BACKOFF_M", 0.0)
    problem, plan = _head_on(False)
    r = simulate(problem, plan, grid=_two_rooms_and_an_aisle())
    assert r.stuck
