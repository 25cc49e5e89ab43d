"""Checks of a dispatch run, and a small fleet, shared by the dispatch tests."""

from __future__ import annotations

import math
from typing import Any

import pytest

from mrta.dispatch.dispatcher import Dispatcher
from mrta.dispatch.scenario import DynamicInstance
from mrta.problem import Robot


def check_run(inst: DynamicInstance, run: dict[str, Any]) -> None:
    """The floors every run must meet: each task delivered once, times ordered, legs driven,
    no stop by a robot while it is down."""
    tasks = {t.id: t for t in inst.problem.tasks}
    speed = {r.id: r.speed for r in inst.problem.robots}
    assert {t["id"] for t in run["tasks"]} == set(tasks)
    drops = [s["task"] for s in run["stops"] if s["type"] == "dropoff"]
    assert sorted(drops) == sorted(tasks), "every task delivered exactly once"
    for t in run["tasks"]:
        assert t["status"] == "delivered"
        assert t["release_s"] <= t["pickup_s"] + 1e-9 <= t["dropoff_s"] + 2e-9
        leg = math.dist(tasks[t["id"]].pickup, tasks[t["id"]].dropoff)
        assert t["dropoff_s"] - t["pickup_s"] >= leg / speed[t["robot"]] - 1e-6
        assert t["release_s"] == pytest.approx(inst.releases[t["id"]])
    for r in run["robots"]:
        for down, up in r["failures"]:
            up = math.inf if up is None else up
            bad = [
                s
                for s in run["stops"]
                if s["robot"] == r["id"]
                and s["type"] in ("pickup", "dropoff")
                and down - 1e-9 < s["time"] < up - 1e-9
            ]
            assert not bad, f"robot {r['id']} stopped while down: {bad[:2]}"
    assert run["metrics"]["lost_tasks"] == 0


def fleet_of_two(policy: str = "insertion", **kw: object) -> Dispatcher:
    """A dispatcher of robots ``a`` at (0, 0) and ``b`` at (10, 0), 1 m/s, 20 iterations."""
    robots = [Robot("a", (0, 0), speed=1.0), Robot("b", (10, 0), speed=1.0)]
    return Dispatcher(robots, policy=policy, replan_iterations=20, **kw)  # type: ignore[arg-type]
