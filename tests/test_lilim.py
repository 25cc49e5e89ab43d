"""Tests of the Li & Lim reader, the SINTEF .sol format and the independent checker."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mrta.errors import InputError
from mrta.lilim import (
    check_solution,
    format_sol,
    is_lilim_file,
    lilim_to_dict,
    node_ids,
    parse_lilim,
    parse_sol,
    read_instance_with_nodes,
    read_lilim,
    read_lilim_data,
    read_sol,
    sol_routes,
    to_problem,
)
from mrta.plan import Plan, evaluate
from mrta.problem import problem_from_dict

DATA = Path(__file__).parent / "data"
LC101 = DATA / "lilim" / "lc101.txt"
SMALL = DATA / "lilim" / "lr101_5.txt"

BAD = {
    "header_two_fields.txt": ["line 1", "vehicles capacity speed"],
    "no_depot.txt": ["no depot"],
    "unpaired_delivery.txt": ["node 1", "does not name it"],
    "coordinate_not_number.txt": ["line 3", "'x' is not a number"],
    "node_twice.txt": ["line 4", "node 1 appears twice"],
}

TINY = "1 10 1\n0 0 0 0 0 100 0 0 0\n1 3 4 5 0 50 1 0 2\n2 6 8 -5 0 90 1 1 0\n"


def test_lc101_reads_as_the_full_model() -> None:
    """lc101: 25 robots of capacity 200 at the depot, 53 tasks with windows and services."""
    p = read_lilim(LC101)
    assert p.name == "lc101" and p.num_robots == 25 and p.num_tasks == 53
    assert not p.is_classic
    r = p.robots[0]
    assert r.capacity == 200 and r.speed == 1.0 and r.start == (40.0, 50.0)
    assert r.end == (40.0, 50.0) and r.shift == (0.0, 1236.0)
    t = p.tasks[0]  # node 3 picks up 10 at (42, 66), delivered at node 75
    assert t.id == "t3" and t.demand == 10 and t.pickup == (42.0, 66.0)
    assert t.pickup_window == (65.0, 146.0) and t.pickup_service == 90.0
    assert t.dropoff == (45.0, 65.0) and t.dropoff_window == (997.0, 1068.0)


def test_node_ids_and_json_source_round_trip(tmp_path: Path) -> None:
    """The JSON of import keeps every task's pickup and delivery node ids."""
    data = read_lilim_data(SMALL)
    out = lilim_to_dict(data)
    assert out["source"]["nodes"]["t2"] == [2, 73]
    path = tmp_path / "i.json"
    import json

    path.write_text(json.dumps(out))
    problem, ids, raw = read_instance_with_nodes(path)
    assert raw is None and ids is not None and ids.nodes == node_ids(data).nodes
    assert problem == to_problem(data) == problem_from_dict(out)


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_files_are_one_line_errors(name: str) -> None:
    """Each broken file gives one line naming the defect."""
    with pytest.raises(InputError) as info:
        read_lilim_data(DATA / "bad" / "lilim" / name)
    msg = str(info.value)
    assert "\n" not in msg
    for word in BAD[name]:
        assert word in msg


def test_detection_by_suffix_and_content(tmp_path: Path) -> None:
    """``.txt`` is Li & Lim, JSON is not, and an unsuffixed file is sniffed by its first line."""
    plain = tmp_path / "lc"
    plain.write_text(TINY)
    other = tmp_path / "x"
    other.write_text('{"robots": []}')
    assert is_lilim_file(LC101) and is_lilim_file(plain)
    assert not is_lilim_file(other) and not is_lilim_file(tmp_path / "a.json")


def test_checker_accepts_a_feasible_route() -> None:
    """The two-node instance: one route, distance 5 + 5 + 10."""
    check = check_solution(parse_lilim(TINY, "tiny"), [[1, 2]])
    assert check.is_feasible and check.num_vehicles == 1 and check.distance == 20.0


@pytest.mark.parametrize(
    ("routes", "words"),
    [
        ([[2, 1]], "comes before its pickup"),
        ([[1]], "not on the route"),
        ([[1, 2, 1]], "visited again"),
        ([[1], [2]], "more than the 1 vehicles"),
        ([[]], "not visited"),
        ([[1, 2, 7]], "not a pickup or delivery"),
    ],
)
def test_checker_rules(routes: list[list[int]], words: str) -> None:
    """Each broken rule is named."""
    check = check_solution(parse_lilim(TINY, "tiny"), routes)
    assert not check.is_feasible
    assert any(words in e for e in check.errors), check.errors


def test_checker_windows_capacity_and_depot() -> None:
    """A late service, an overload and a late return are each caught."""
    late = TINY.replace("1 3 4 5 0 50 1 0 2", "1 3 4 5 0 4 1 0 2")
    assert "after its latest 4" in check_solution(parse_lilim(late, "x"), [[1, 2]]).errors[0]
    heavy = TINY.replace("1 3 4 5", "1 3 4 15").replace("2 6 8 -5", "2 6 8 -15")
    assert "exceeds the capacity 10" in check_solution(parse_lilim(heavy, "x"), [[1, 2]]).errors[0]
    short = TINY.replace("0 0 0 0 0 100", "0 0 0 0 0 21")
    errs = check_solution(parse_lilim(short, "x"), [[1, 2]]).errors
    assert any("back at the depot at 22.0000" in e for e in errs), errs


def test_sol_round_trip_and_evaluation_agree() -> None:
    """Stops -> .sol -> parsed routes; the checker and mrta's evaluation give the same numbers."""
    data = read_lilim_data(SMALL)
    problem = to_problem(data)
    stops = {"v1": ["t14+", "t14-"], "v2": ["t11+", "t11-"], "v3": ["t2+", "t2-"]}
    stops |= {"v4": ["t5+", "t5-"], "v5": ["t8+", "t8-"]}
    for plan, feasible in (
        (Plan.from_stops(stops), True),  # one request per vehicle: feasible by construction
        (
            Plan.from_stops(
                {
                    "v1": ["t14+", "t5+", "t2+", "t14-", "t2-", "t5-"],
                    "v2": ["t11+", "t8+", "t11-", "t8-"],
                }
            ),
            False,
        ),
    ):
        ev = evaluate(problem, plan, objective="robots,distance")
        seqs = {r.id: plan.stops(r.id) for r in problem.robots}
        routes = sol_routes(problem, seqs, node_ids(data))
        text = format_sol(routes, data.name)
        assert parse_sol(text) == routes
        check = check_solution(data, routes)
        assert check.num_vehicles == ev.num_robots_used
        assert math.isclose(check.distance, ev.total_distance, rel_tol=1e-12)
        assert check.is_feasible == ev.is_feasible == feasible
    assert routes == [[14, 5, 2, 38, 73, 85], [11, 8, 20, 17]]
    assert "Route 2 : 11 8 20 17" in text


SCALED = Path(__file__).parents[1] / "benchmarks" / "data" / "lilim_scaled"


@pytest.mark.parametrize("size", ["200", "400"])
def test_scaled_instances_parse_and_their_construction_is_feasible(size: str) -> None:
    """The generated 200-/400-customer files read as Li & Lim, each with a feasible construction."""
    files = sorted((SCALED / size).glob("*.txt"))
    assert len(files) == 12
    for path in files:
        data = read_lilim_data(path)
        assert len(data.pairs) == int(size) // 2
        check = check_solution(data, read_sol(path.with_suffix(".construction.sol")))
        assert check.is_feasible, (path.name, check.errors[:1])
