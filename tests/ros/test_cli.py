"""``mrta export nav2|rosbag`` in-process."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import run_mrta as run

from mrta.ros import load_mission, read_rosbag


@pytest.fixture
def files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[Path, Path]:
    """A paper instance (3 tasks) and its plan."""
    inst, plan = tmp_path / "inst.json", tmp_path / "plan.json"
    run(["generate", "--tasks", "3", "--seed", "1", "--out", str(inst)], capsys)
    run(
        [
            "solve",
            str(inst),
            "--solver",
            "aco-paper",
            "--param",
            "iterations=5",
            "--out",
            str(plan),
        ],
        capsys,
    )
    return inst, plan


def test_export_nav2_and_rosbag(files: tuple[Path, Path], tmp_path: Path, capsys) -> None:
    """Both exports write readable output and say how to use them."""
    inst, plan = files
    code, out, err = run(
        ["export", "nav2", str(inst), str(plan), "--out", str(tmp_path / "n")], capsys
    )
    assert code == 0, err
    assert "FollowWaypoints" in out
    assert set(load_mission(tmp_path / "n")) == {"r0", "r1", "r2"}
    code, out, err = run(
        ["export", "rosbag", str(inst), str(plan), "--out", str(tmp_path / "b")], capsys
    )
    assert code == 0, err
    assert "version 8, sqlite3" in out and "ros2 bag play" in out
    assert set(read_rosbag(tmp_path / "b")) == {"/r0/plan", "/r1/plan", "/r2/plan"}
    code, _, err = run(
        ["export", "rosbag", str(inst), str(plan), "--out", str(tmp_path / "b")], capsys
    )
    assert code == 0, err  # a bag mrta wrote is replaced as a whole
    assert set(read_rosbag(tmp_path / "b")) == {"/r0/plan", "/r1/plan", "/r2/plan"}
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    code, _, err = run(
        ["export", "rosbag", str(inst), str(plan), "--out", str(tmp_path / "mine")], capsys
    )
    assert code == 2 and "notes.txt" in err and "--force" in err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"


def test_export_refuses_plan_of_other_instance(
    files: tuple[Path, Path], tmp_path: Path, capsys
) -> None:
    """A plan made for another instance is refused with exit 2."""
    inst, plan = files
    data = json.loads(plan.read_text())
    data["instance"] = "something-else"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data))
    code, _, err = run(
        ["export", "nav2", str(inst), str(other), "--out", str(tmp_path / "n")], capsys
    )
    assert code == 2 and "made for instance 'something-else'" in err


def test_export_needs_a_kind(files: tuple[Path, Path], capsys) -> None:
    """`mrta export` without nav2/rosbag is a usage error."""
    inst, plan = files
    code, _, err = run(["export", str(inst), str(plan)], capsys)
    assert code == 2 and "invalid choice" in err
