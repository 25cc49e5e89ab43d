"""Tests of `mrta import lilim`, `export lilim`, `check lilim` and `mrta solve X.txt`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import run_mrta as run

DATA = Path(__file__).parent / "data" / "lilim"
SMALL = DATA / "lr101_5.txt"


def test_solve_txt_export_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """solve reads the .txt; export writes SINTEF routes the checker accepts; evaluate agrees."""
    plan = tmp_path / "p.json"
    code, out, err = run(
        ["solve", str(SMALL), "--solver", "milp", "--objective", "robots,distance",
         "--out", str(plan)],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    assert "stops (+ pickup, - drop-off)" in out and "robots,distance (5, 345.2)" in out
    data = json.loads(plan.read_text())
    assert data["feasible"] is True and data["robots_used"] == 5 and "stops" in data
    sol = tmp_path / "x.sol"
    code, out, err = run(["export", "lilim", str(SMALL), str(plan), "--out", str(sol)], capsys)
    assert code == 0, err
    assert "checked against lr101_5: feasible, 5 vehicles, distance 345.20" in out
    assert sol.read_text().splitlines()[0] == "Instance name : lr101_5"
    code, out, _ = run(["check", "lilim", str(SMALL), str(sol)], capsys)
    assert code == 0 and "lr101_5: feasible, 5 vehicles, distance 345.20" in out
    code, out, _ = run(["evaluate", str(SMALL), str(plan)], capsys)
    assert code == 0 and "plan is valid" in out and "robots,distance (5, 345.2)" in out


def test_import_then_export_from_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The imported JSON solves like the .txt and exports with the original node ids."""
    inst, plan, sol = tmp_path / "i.json", tmp_path / "p.json", tmp_path / "x.sol"
    code, out, _ = run(["import", "lilim", str(SMALL), "--out", str(inst)], capsys)
    assert code == 0 and "5 tasks (pickup-delivery pairs), 5 robots of capacity 200" in out
    assert json.loads(inst.read_text())["source"]["nodes"]["t14"] == [14, 38]
    code, _, err = run(["solve", str(inst), "--solver", "milp", "--out", str(plan)], capsys)
    assert code == 0, err
    code, out, err = run(
        ["export", "lilim", str(inst), str(plan), "--out", str(sol), "--check", str(SMALL)], capsys
    )
    assert code == 0, err and "feasible" in out
    routes = [line for line in sol.read_text().splitlines() if line.startswith("Route")]
    nodes = sorted(int(x) for line in routes for x in line.split(":")[1].split())
    assert nodes == [2, 5, 8, 11, 14, 17, 20, 38, 73, 85]


def test_infeasible_plan_is_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """evaluate and export say INFEASIBLE with what breaks, exit code 1."""
    plan = tmp_path / "p.json"
    stops = {
        "v1": ["t14+", "t5+", "t2+", "t14-", "t2-", "t5-"],
        "v2": ["t11+", "t8+", "t11-", "t8-"],
    }
    plan.write_text(json.dumps({"stops": stops}))
    code, out, _ = run(["evaluate", str(SMALL), str(plan)], capsys)
    assert code == 1 and "plan is INFEASIBLE: 9 violation(s)" in out
    assert "task 't5': robot 'v1' starts its pickup at 62.02 s, 18.02 s after its window" in out
    sol = tmp_path / "x.sol"
    code, out, _ = run(["export", "lilim", str(SMALL), str(plan), "--out", str(sol)], capsys)
    assert code == 1 and "INFEASIBLE" in out and sol.exists()


def test_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A plain instance JSON cannot be exported; a solver that lacks the model says which field."""
    inst = tmp_path / "i.json"
    inst.write_text(json.dumps({"robots": [{"id": "r0", "start": [0, 0]}], "tasks": []}))
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps({"routes": {"r0": []}}))
    code, _, err = run(
        ["export", "lilim", str(inst), str(plan), "--out", str(tmp_path / "x")], capsys
    )
    assert code == 2 and "holds no Li & Lim node ids" in err and err.count("\n") == 1
    code, _, err = run(["solve", str(SMALL), "--solver", "pso"], capsys)
    assert code == 2 and "solver 'pso' does not model capacity (robot 'v1': 200)" in err
    bad = Path(__file__).parent / "data" / "bad" / "lilim" / "no_depot.txt"
    code, _, err = run(["solve", str(bad)], capsys)
    assert code == 2 and "has no depot (node 0)" in err
