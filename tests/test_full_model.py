"""Tests of the full pickup-and-delivery model: loads, windows, ends, shifts, stops, robots term."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

from mrta.costs import euclidean_costs
from mrta.errors import InputError
from mrta.objectives import evaluator_for, parse_objective
from mrta.plan import Plan, evaluate, plan_from_dict, plan_to_dict
from mrta.problem import Problem, Robot, Task, problem_from_dict, problem_to_dict
from mrta.result import solve


def _robot(**kw: Any) -> Robot:
    return Robot("r0", (0.0, 0.0), speed=1.0, **kw)


def _cart() -> Problem:
    """One cart of capacity 3 on a line, back to (0, 0) by 100 s; two tasks."""
    robot = _robot(capacity=3, end=(0.0, 0.0), shift=(0.0, 100.0))
    tasks = (
        Task("a", (10.0, 0.0), (20.0, 0.0), demand=2, pickup_window=(15.0, 30.0)),
        Task("b", (12.0, 0.0), (25.0, 0.0), dropoff_window=(0.0, 40.0), pickup_service=5.0),
    )
    return Problem((robot,), tasks, "cart")


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"demand": -1}, ["task 't'", "demand", ">= 0"]),
        ({"demand": math.nan}, ["task 't'", "demand"]),
        ({"demand": True}, ["task 't'", "demand", "number"]),
        (
            {"pickup_window": (5, 3)},
            ["task 't'", "pickup_window", "earliest 5 s is after latest 3"],
        ),
        ({"dropoff_window": [1]}, ["task 't'", "dropoff_window", "[earliest, latest]"]),
        ({"dropoff_window": (-1, 3)}, ["task 't'", "dropoff_window: earliest", ">= 0"]),
        ({"pickup_window": "0,3"}, ["task 't'", "pickup_window"]),
    ],
)
def test_task_fields_are_checked(kwargs: dict[str, Any], words: list[str]) -> None:
    """A bad demand or window is one line naming the task and the field."""
    with pytest.raises(InputError) as info:
        Task("t", (0, 0), (1, 1), **kwargs)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"capacity": 0}, ["robot 'r0'", "capacity", "> 0"]),
        ({"capacity": math.inf}, ["robot 'r0'", "capacity"]),
        ({"end": (1.0, math.nan)}, ["robot 'r0'", "end", "finite"]),
        ({"shift": (10, 5)}, ["robot 'r0'", "shift", "after latest"]),
    ],
)
def test_robot_fields_are_checked(kwargs: dict[str, Any], words: list[str]) -> None:
    """A bad capacity, end or shift is one line naming the robot and the field."""
    with pytest.raises(InputError) as info:
        _robot(**kwargs)
    for w in words:
        assert w in str(info.value)


def test_demand_above_every_capacity_is_refused() -> None:
    """A task no robot can carry is an error naming it and the largest capacity."""
    with pytest.raises(InputError, match=r"task 't': demand 5 .* \(largest capacity 3\)"):
        Problem((_robot(capacity=3),), (Task("t", (0, 0), (1, 1), demand=5),))


def test_is_classic_and_fields() -> None:
    """Defaults are today's model; each field off its default is named once."""
    classic = Problem((_robot(),), (Task("t", (0, 0), (1, 1)),))
    assert classic.is_classic and classic.full_model_fields() == []
    p = _cart()
    assert not p.is_classic
    assert p.full_model_fields() == [
        "capacity (robot 'r0': 3)",
        "end (robot 'r0': [0, 0])",
        "shift (robot 'r0': [0, 100])",
        "demand (task 'a': 2)",
        "pickup_window (task 'a': [15, 30])",
        "dropoff_window (task 'b': [0, 40])",
    ]


def test_json_round_trip_and_classic_unchanged() -> None:
    """Full fields survive JSON; a classic instance writes no new key."""
    p = _cart()
    d = problem_to_dict(p)
    assert d["robots"][0]["capacity"] == 3 and d["robots"][0]["shift"] == [0.0, 100.0]
    assert d["tasks"][0]["pickup_window"] == [15.0, 30.0] and "demand" not in d["tasks"][1]
    assert problem_from_dict(json.loads(json.dumps(d))) == p
    classic = problem_to_dict(Problem((_robot(),), (Task("t", (0, 0), (1, 1)),)))
    assert set(classic["robots"][0]) == {"id", "start", "speed"}
    assert set(classic["tasks"][0]) == {"id", "pickup", "dropoff"}


def test_plan_stops_and_normalisation() -> None:
    """Stops give routes in pickup order; sequential stops are not kept."""
    p = Plan.from_stops({"r0": ["a+", "b+", "a-", "b-"], "r1": [("c", True), ("c", False)]})
    assert p.route("r0") == ("a", "b") and p.route("r1") == ("c",)
    assert p.is_interleaved and list(p.stop_routes) == ["r0"]
    assert p.stops("r1") == (("c", True), ("c", False))
    assert p.stops("nobody") == ()
    assert not Plan.from_stops({"r0": ["a+", "a-", "b+", "b-"]}).is_interleaved
    assert Plan.from_stops({"r0": ["x-y+", "x-y-"]}).route("r0") == ("x-y",)  # marks are last


@pytest.mark.parametrize(
    ("stops", "words"),
    [
        (["a+", "a+", "a-"], "picks up task 'a' twice"),
        (["a-", "a+"], "drops off task 'a' before picking it up"),
        (["a+", "a-", "a-"], "drops off task 'a' twice"),
        (["a+"], "never drops it off"),
        (["a"], "followed by + (pickup) or - (drop-off)"),
        ([3], "expected (task id, is_pickup)"),
    ],
)
def test_bad_stops(stops: list[Any], words: str) -> None:
    """Each malformed stop sequence is one line naming the robot and the task."""
    with pytest.raises(InputError) as info:
        Plan.from_stops({"r0": stops})
    assert words in str(info.value) and "robot 'r0'" in str(info.value)


def test_route_must_match_the_stops() -> None:
    """A route given beside stops must be their pickup order."""
    with pytest.raises(InputError, match="not the order of the pickups"):
        Plan({"r0": ["b", "a"]}, {"r0": ["a+", "b+", "a-", "b-"]})


def test_evaluate_waits_and_reports_each_violation() -> None:
    """Waiting for earliest; a missed window, an overload and a late return, each by how much."""
    p = _cart()
    good = Plan.from_stops({"r0": ["a+", "b+", "a-", "b-"]})
    ev = evaluate(p, good)
    # to a (10), wait for 15, to b (17) +5 service = 22, to a- (30), to b- (35), home (60)
    assert ev.schedule["a"].pickup_s == 15.0 and ev.schedule["b"].pickup_s == 17.0
    assert ev.schedule["a"].dropoff_s == 30.0 and ev.schedule["b"].dropoff_s == 35.0
    assert ev.total_distance == 50.0 and ev.robots["r0"].finish == 60.0
    assert ev.robots["r0"].peak_load == 3.0 and ev.is_feasible and ev.makespan == 60.0
    # b+ at 12, +5 service, b- at 30, a+ at 45: 15 s after a's pickup window closes at 30
    late = evaluate(p, Plan.from_stops({"r0": ["b+", "b-", "a+", "a-"]}))
    assert [(v.kind, v.task, v.amount) for v in late.violations] == [("pickup_window", "a", 15.0)]
    heavy = Problem(
        (_robot(capacity=2, end=(0.0, 0.0), shift=(0.0, 40.0)),),
        (Task("a", (10, 0), (20, 0), demand=2), Task("b", (12, 0), (25, 0), pickup_window=(0, 5))),
    )
    ev = evaluate(heavy, Plan.from_stops({"r0": ["a+", "b+", "a-", "b-"]}))
    kinds = {v.kind: v for v in ev.violations}
    assert set(kinds) == {"pickup_window", "capacity", "shift"}
    assert kinds["pickup_window"].amount == 7.0 and kinds["pickup_window"].task == "b"
    assert "starts its pickup at 12.00 s, 7.00 s after its window [0, 5] s closes" in (
        kinds["pickup_window"].message
    )
    assert kinds["capacity"].amount == 1.0 and "1 over its capacity 2" in kinds["capacity"].message
    assert (
        kinds["shift"].amount == 10.0 and "after its shift ends at 40 s" in kinds["shift"].message
    )
    assert not ev.is_feasible


def test_sequential_route_on_the_full_model_matches_the_classic_distance() -> None:
    """With only a capacity changed, a one-by-one route scores as in the classic model."""
    tasks = (Task("a", (3, 4), (3, 0)), Task("b", (6, 0), (6, 4)))
    classic = Problem((_robot(),), tasks)
    full = Problem((_robot(capacity=2),), tasks)
    plan = Plan({"r0": ["a", "b"]})
    e1, e2 = evaluate(classic, plan), evaluate(full, plan)
    assert e1.total_distance == e2.total_distance == 16.0
    assert e1.makespan == e2.makespan
    assert e1.schedule == e2.schedule


def test_plan_json_has_stops_only_for_the_full_model() -> None:
    """Capacity-1 plan JSON is as before (no stops key); the full model writes stops and checks."""
    classic = Problem((_robot(),), (Task("t", (0, 0), (1, 1)),))
    plan = Plan({"r0": ["t"]})
    d = plan_to_dict(classic, plan, evaluate(classic, plan))
    assert list(d) == [
        "instance", "routes", "metric", "total_distance", "robots", "objective",
        "makespan", "total_delivery_time", "mean_delivery_time", "schedule",
    ]  # fmt: skip
    p = _cart()
    plan = Plan.from_stops({"r0": ["a+", "b+", "a-", "b-"]})
    d = plan_to_dict(p, plan, evaluate(p, plan, objective="robots,distance"))
    assert d["stops"] == {"r0": ["a+", "b+", "a-", "b-"]} and d["routes"] == {"r0": ["a", "b"]}
    assert d["feasible"] is True and d["violations"] == [] and d["robots_used"] == 1
    assert d["objective"] == {
        "name": "robots,distance",
        "levels": {"robots": 1.0, "distance": 50.0},
        "value": 1.0,
    }
    assert plan_from_dict(json.loads(json.dumps(d))) == plan


def test_interleaved_plan_on_a_classic_problem_is_refused() -> None:
    """Capacity 1 forbids carrying two items: one line saying so."""
    p = Problem((_robot(),), (Task("a", (0, 0), (1, 1)), Task("b", (2, 2), (3, 3))))
    with pytest.raises(InputError, match="carries several items at once"):
        evaluate(p, Plan.from_stops({"r0": ["a+", "b+", "a-", "b-"]}))


def test_robots_term_and_lexicographic_objectives() -> None:
    """robots counts used robots; names without weights are levels in order."""
    obj = parse_objective("robots,distance")
    assert obj.is_lexicographic and obj.levels == ("robots", "distance")
    assert obj.name == "robots,distance" and obj.components == {"robots", "distance"}
    assert parse_objective("robots=100,distance=1").weights == {"robots": 100.0, "distance": 1.0}
    assert not parse_objective("robots").is_lexicographic
    for bad, words in (
        ("robots,distance=1", "write weights as name=number"),
        ("robots,robots", "names a term twice"),
        ("robots,speed", "unknown objective 'speed'"),
        ("robots,,distance", "empty name"),
    ):
        with pytest.raises(InputError, match=words):
            parse_objective(bad)
    p = Problem(
        (_robot(), Robot("r1", (5.0, 0.0), speed=1.0)),
        (Task("a", (1, 0), (2, 0)), Task("b", (4, 0), (6, 0))),
    )
    ev = evaluate(p, Plan({"r0": ["a"], "r1": ["b"]}), objective="robots=10,distance=1")
    assert ev.num_robots_used == 2 and ev.objective_value == 20.0 + ev.total_distance
    lex = evaluator_for(p, euclidean_costs(p), "robots,distance")
    assert lex.key([[0, 1], []]) < lex.key([[0], [1]])  # one robot beats two, whatever the distance
    assert lex.key([[0], [1]]) == (2.0, 5.0, 5.0)


def test_d_matrix_agrees_with_s_t_l() -> None:
    """The stop matrix holds S, T and L, and open ends cost nothing."""
    p = Problem(
        (_robot(capacity=2), Robot("r1", (9.0, 9.0), end=(1.0, 1.0))),
        (Task("a", (3, 4), (3, 0)), Task("b", (6, 0), (6, 4))),
    )
    c = euclidean_costs(p)
    assert c.D is not None
    m, n = 2, 2
    assert np.array_equal(c.D[2 * m : 2 * m + n, :m], c.S)
    assert np.array_equal(c.D[m : 2 * m, :m], c.T)
    assert np.array_equal(np.diag(c.D[:m, m : 2 * m]), c.L)
    assert (c.D[:, 2 * m + n] == 0).all()  # r0 has no end
    assert c.D[m, 2 * m + n + 1] == math.dist((3, 0), (1, 1))
    assert euclidean_costs(Problem((_robot(),), (Task("a", (0, 0), (1, 1)),))).D is None


@pytest.mark.parametrize("solver", ["pso", "aco-paper"])
def test_solvers_without_the_full_model_refuse_naming_the_field(solver: str) -> None:
    """One line naming the first field the solver does not model."""
    with pytest.raises(InputError) as info:
        solve(_cart(), solver, seed=0, time_limit=1.0)
    msg = str(info.value)
    assert f"solver {solver!r} does not model capacity (robot 'r0': 3)" in msg
    assert "\n" not in msg and "milp" in msg


def test_geodesic_stop_matrix() -> None:
    """On a map, D goes around a wall, and S, T, L are read from it."""
    from mrta.geodesic import geodesic_costs
    from mrta.maps import OccupancyGrid

    blocked = np.zeros((100, 100), bool)
    blocked[:80, 48:52] = True  # a wall at x 2.4..2.6 m from y 0 to 4 m
    grid = OccupancyGrid.from_blocked(blocked, 0.05)
    p = Problem(
        (Robot("r0", (1.0, 1.0), capacity=2, end=(1.0, 4.5)),),
        (Task("a", (4.0, 1.0), (1.0, 4.5)), Task("b", (1.5, 2.0), (4.0, 2.0))),
    )
    c = geodesic_costs(p, grid, robot_radius=0.0)
    e = euclidean_costs(p)
    assert c.D is not None and e.D is not None and c.metric == "geodesic"
    assert c.S[0, 0] > 6.0 > e.S[0, 0] == 3.0  # around the wall
    assert np.array_equal(c.D[4:5, :2], c.S) and np.array_equal(np.diag(c.D[:2, 2:4]), c.L)
    assert (c.D >= e.D - 1e-9).all()


def test_waypoints_and_picture_follow_the_stops(tmp_path: Any) -> None:
    """Consumers of a plan drive (and draw) its stops in order, not task by task."""
    from mrta.paths import plan_waypoints
    from mrta.plotting import plot_routes

    p = _cart()
    plan = Plan.from_stops({"r0": ["a+", "b+", "a-", "b-"]})
    kinds = [(w.kind, w.task) for w in plan_waypoints(p, plan)["r0"]]
    assert kinds == [("start", None), ("pickup", "a"), ("pickup", "b"), ("dropoff", "a"),
                     ("dropoff", "b")]  # fmt: skip
    out = tmp_path / "r.png"
    plot_routes(p, plan, out, finish={"r0": 60.0})
    assert out.stat().st_size > 10_000


def test_stop_matrix_memory_is_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    """A stop matrix beyond the memory budget is refused before it is built."""
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "1e-7")  # 100 bytes: D here needs 576
    with pytest.raises(InputError, match="the stop matrix of 2 tasks x 1 robots"):
        euclidean_costs(_cart())
