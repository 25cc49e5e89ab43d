"""``mrta simulate`` in-process: table, JSON, pictures, and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import run_mrta as run


@pytest.fixture
def files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[Path, Path]:
    """A paper instance with 4 tasks and its plan, written by the CLI."""
    inst, plan = tmp_path / "inst.json", tmp_path / "plan.json"
    assert run(["generate", "--tasks", "4", "--seed", "2", "--out", str(inst)], capsys)[0] == 0
    code, _, err = run(
        [
            "solve",
            str(inst),
            "--solver",
            "aco-paper",
            "--param",
            "iterations=10",
            "--out",
            str(plan),
        ],
        capsys,
    )
    assert code == 0, err
    return inst, plan


def test_simulate_prints_table_and_writes_outputs(
    files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The table lists every robot and the fleet; JSON, PNG and GIF are written."""
    inst, plan = files
    out_json, png, gif = tmp_path / "sim.json", tmp_path / "final.png", tmp_path / "run.gif"
    code, out, err = run(
        [
            "simulate",
            str(inst),
            str(plan),
            "--out",
            str(out_json),
            "--png",
            str(png),
            "--gif",
            str(gif),
            "--gif-frames",
            "10",
            "--dwell",
            "1",
        ],
        capsys,
    )
    assert code == 0, err
    for word in ("r0", "r1", "r2", "fleet", "driven (m)", "waiting (s)", "makespan"):
        assert word in out
    data = json.loads(out_json.read_text())
    assert set(data["robots"]) == {"r0", "r1", "r2"}
    assert data["collisions"] == 0 and data["all_done"] is True
    assert data["config"]["dwell_pickup"] == 1.0
    assert f"{data['makespan']:.1f}" in out
    assert png.stat().st_size > 10_000 and gif.stat().st_size > 1_000


def test_plan_made_for_another_instance(
    files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A plan file that names another instance is refused in one line, exit 2."""
    inst, plan = files
    data = json.loads(plan.read_text())
    data["instance"] = "paper-4-s99"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data))
    code, _, err = run(["simulate", str(inst), str(other)], capsys)
    assert code == 2
    assert err.startswith("mrta: error: plan") and "made for instance 'paper-4-s99'" in err
    assert err.count("\n") == 1


def test_unknown_robot_in_plan_file(
    files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A plan naming an unknown robot gives a one-line error."""
    inst, plan = files
    data = json.loads(plan.read_text())
    data["routes"]["r9"] = data["routes"].pop("r0")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    code, _, err = run(["simulate", str(inst), str(bad)], capsys)
    assert code == 2 and "unknown robot 'r9'" in err


@pytest.mark.parametrize("dwell", ["-1", "nan", "abc"])
def test_bad_dwell_option(
    files: tuple[Path, Path], dwell: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """--dwell must be a number >= 0."""
    inst, plan = files
    code, _, err = run(["simulate", str(inst), str(plan), "--dwell", dwell], capsys)
    assert code == 2 and "--dwell" in err


def test_run_that_gets_stuck_exits_1(
    files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    """A run cut off by --max-time reports stuck robots and exits with 1."""
    inst, plan = files
    code, out, _ = run(["simulate", str(inst), str(plan), "--max-time", "5"], capsys)
    assert code == 1 and "stuck" in out


@pytest.mark.parametrize("limit", ["--max-time", "--max-sim-time"])
def test_dwell_and_time_options_reach_the_run(
    files: tuple[Path, Path], limit: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--dwell-pickup overrides --dwell for pickups only; both time-limit spellings apply."""
    inst, plan = files
    out_json = tmp_path / "sim.json"
    args = ["--dwell", "2", "--dwell-pickup", "0.5", limit, "3", "--dt", "0.05"]
    code, _, err = run(["simulate", str(inst), str(plan), *args, "--out", str(out_json)], capsys)
    assert code == 1, err  # cut off after 3 s: robots are still driving
    config = json.loads(out_json.read_text())["config"]
    assert (config["dwell_pickup"], config["dwell_dropoff"]) == (0.5, 2.0)
    assert (config["max_time"], config["dt"]) == (3.0, 0.05)
