"""Pareto fronts: the exact sweep equals brute force; files, pictures and CLI errors."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from helpers import run_cli

import mrta
from mrta.costs import euclidean_costs
from mrta.errors import InputError
from mrta.generate import fleet_scenario, paper_scenario
from mrta.objectives import evaluator_for
from mrta.pareto import pareto_front, parse_pair
from mrta.problem import Problem, write_instance

PAIRS = [("distance", "makespan"), ("distance", "delivery"), ("makespan", "delivery")]


def brute_front(problem: Problem, pair: tuple[str, str]) -> list[tuple[float, float]]:
    """Non-dominated (f, g) values over every feasible plan, f ascending."""
    ev = evaluator_for(problem, euclidean_costs(problem), "distance")
    index = {"distance": 0, "makespan": 1, "delivery": 2}
    n, m = problem.num_robots, problem.num_tasks
    values = []
    for assign in itertools.product(range(n), repeat=m):
        groups = [[j for j in range(m) if assign[j] == i] for i in range(n)]
        for orders in itertools.product(*(itertools.permutations(g) for g in groups)):
            routes = [list(o) for o in orders]
            if ev.feasible(routes):
                c = ev.components(routes)
                values.append((c[index[pair[0]]], c[index[pair[1]]]))
    front: list[tuple[float, float]] = []
    for f, g in sorted(values):
        if not front or g < front[-1][1] - 1e-5 * max(1.0, abs(front[-1][1])):
            front.append((f, g))
    return front


@pytest.mark.parametrize("pair", PAIRS)
@pytest.mark.parametrize("seed", range(2))
def test_milp_front_equals_brute_force(pair: tuple[str, str], seed: int) -> None:
    """Every non-dominated value pair, and nothing else, each proven."""
    problem = fleet_scenario(3, 5, seed)
    front = pareto_front(problem, pair, time_limit=120)
    expected = brute_front(problem, pair)
    assert front.complete
    assert all(p.proven for p in front.points)
    got = [p.values for p in front.points]
    assert len(got) == len(expected)
    for (f, g), (ef, eg) in zip(got, expected, strict=True):
        assert f == pytest.approx(ef, rel=1e-6)
        assert g == pytest.approx(eg, rel=1e-6)


@pytest.mark.parametrize("seed", range(2))
def test_paper_distance_delivery_front_equals_brute_force(seed: int) -> None:
    """Uniform fleet, arc-flow caps on distance and delivery: the whole front, proven."""
    problem = paper_scenario(5, seed)
    front = pareto_front(problem, ("distance", "delivery"), time_limit=120)
    assert front.complete
    expected = brute_front(problem, ("distance", "delivery"))
    got = [v for p in front.points for v in p.values]
    assert got == pytest.approx([v for e in expected for v in e], rel=1e-6)


def test_arc_flow_front_equals_partition_front() -> None:
    """The two time models give the same distance-makespan front."""
    problem = paper_scenario(5, seed=3)
    a = pareto_front(problem, time_limit=120)
    b = pareto_front(problem, time_limit=120, params={"enumerate_max_tasks": 0})
    flat = [v for p in a.points for v in p.values]
    assert flat == pytest.approx([v for p in b.points for v in p.values], rel=1e-7)


def test_weighted_sum_sweep_is_non_dominated_and_never_beats_the_exact_front() -> None:
    """aco's points dominate one another nowhere and lie on or above the exact front."""
    problem = paper_scenario(6, seed=2)
    exact = pareto_front(problem, time_limit=120)
    sweep = pareto_front(problem, solver="aco", time_limit=1.5, points=3)
    assert sweep.solver == "aco" and sweep.points
    vals = [p.values for p in sweep.points]
    assert vals == sorted(vals)
    assert all(b[1] < a[1] for a, b in itertools.pairwise(vals))
    for f, g in vals:
        better = [(ef, eg) for ef, eg in (p.values for p in exact.points) if ef <= f * (1 + 1e-9)]
        assert better and min(eg for _, eg in better) <= g * (1 + 1e-9)
    # The anchors are the exact extremes on an instance this small.
    assert vals[0][0] == pytest.approx(exact.points[0].values[0], rel=1e-6)


def test_write_saves_plans_front_and_picture(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Every point becomes a plan file whose scores match; front.json lists them."""
    problem = fleet_scenario(3, 6, 4)
    front = pareto_front(problem, ("makespan", "delivery"), time_limit=120)
    front.write(problem, tmp_path / "front")
    summary = json.loads((tmp_path / "front" / "front.json").read_text())
    assert summary["objectives"] == ["makespan", "delivery"]
    assert len(summary["points"]) == len(front.points) >= 1
    assert (tmp_path / "front" / "front.png").stat().st_size > 1000
    for k, point in enumerate(summary["points"]):
        plan = mrta.read_plan(tmp_path / "front" / point["file"])
        ev = mrta.evaluate(problem, plan)
        assert ev.makespan == pytest.approx(point["values"][0])
        assert ev.total_delivery_time == pytest.approx(point["values"][1])
        data = json.loads((tmp_path / "front" / point["file"]).read_text())
        assert data["pareto"]["point"] == k


def test_time_limit_gives_an_incomplete_front() -> None:
    """Out of time early: what was found comes back, marked incomplete."""
    problem = paper_scenario(12, seed=1)
    front = pareto_front(problem, ("distance", "delivery"), time_limit=0.5)
    assert not front.complete
    values = [p.values for p in front.points]
    assert all(b[1] < a[1] for a, b in itertools.pairwise(values))


def test_bad_pairs_are_input_errors() -> None:
    """Unknown, repeated or single names: one-line InputError."""
    assert parse_pair("makespan, delivery") == ("makespan", "delivery")
    for bad, words in (
        ("distance", "two different"),
        ("distance,distance", "two different"),
        ("distance,speed", "unknown objective 'speed'"),
    ):
        with pytest.raises(InputError, match=words):
            parse_pair(bad)
    with pytest.raises(InputError, match="points"):
        pareto_front(paper_scenario(3, 0), points=-1)


def test_cli_pareto(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``mrta pareto`` prints the table and writes DIR; bad input exits 2 with one line."""
    inst = tmp_path / "fleet.json"
    write_instance(fleet_scenario(3, 5, 1), inst)
    out = tmp_path / "out"
    assert run_cli(["pareto", str(inst), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "non-dominated plans for distance vs makespan" in printed and "complete" in printed
    assert (out / "front.png").exists() and (out / "point-00.json").exists()
    assert run_cli(["pareto", str(inst), "--objectives", "distance,speed"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown objective 'speed'" in err[0]
    (tmp_path / "file").write_text("x")
    assert run_cli(["pareto", str(inst), "--out", str(tmp_path / "file")]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    (tmp_path / "theirs").mkdir()
    (tmp_path / "theirs" / "notes.txt").write_text("keep")
    assert run_cli(["pareto", str(inst), "--out", str(tmp_path / "theirs")]) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "theirs" / "notes.txt").read_text() == "keep"


def test_zero_tasks_front() -> None:
    """No task: one point at zero."""
    problem = Problem((mrta.Robot("r0", (0.0, 0.0)),), ())
    front = pareto_front(problem)
    assert front.complete and [p.values for p in front.points] == [(0.0, 0.0)]
    assert not math.isnan(np.sum(front.points[0].values))
