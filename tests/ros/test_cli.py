"""``mrta export nav2|rosbag`` and ``mrta ros run|fake-robot|demo`` in-process.

The ``mrta ros`` commands are run with their node runners replaced by
recorders: what the options turn into, without starting ROS 2 nodes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from helpers import run_mrta as run

from mrta.cli import build_parser
from mrta.ros import bag_info, load_mission, read_rosbag
from mrta.ros.cli import _node_overrides, _point_arg, _robots_arg
from mrta.ros.demo import DemoResult, FailSpec
from mrta.ros.settings import PARAMETERS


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


def test_export_nav2_on_a_map_with_via_points(tmp_path: Path, capsys) -> None:
    """--map routes around walls (via points only with --with-via); --frame-id reaches the files."""
    inst, plan = tmp_path / "inst.json", tmp_path / "plan.json"
    run(["generate", "--tasks", "3", "--seed", "1", "--map", "default", "--out", str(inst)], capsys)
    run(["solve", str(inst), "--solver", "greedy", "--out", str(plan)], capsys)
    base = ["export", "nav2", str(inst), str(plan), "--map", "default", "--frame-id", "odom"]
    assert run([*base, "--out", str(tmp_path / "stops")], capsys)[0] == 0
    assert run([*base, "--with-via", "--out", str(tmp_path / "via")], capsys)[0] == 0
    stops, via = load_mission(tmp_path / "stops"), load_mission(tmp_path / "via")
    assert sum(len(m.waypoints) for m in via.values()) > sum(
        len(m.waypoints) for m in stops.values()
    )
    for robot, m in stops.items():
        assert m.frame_id == "odom" and len(m.waypoints) == len(m.stops)
        assert [(s.kind, s.task) for s in m.stops] == [(s.kind, s.task) for s in via[robot].stops]
    assert yaml.safe_load((tmp_path / "via" / "mission.yaml").read_text())["map"] == "default"


def test_export_rosbag_storage_and_a_bad_frame(
    files: tuple[Path, Path], tmp_path: Path, capsys
) -> None:
    """--storage mcap writes an mcap bag; a frame id with a space is one line, exit 2, no bag."""
    inst, plan = files
    code, out, err = run(
        [
            "export",
            "rosbag",
            str(inst),
            str(plan),
            "--out",
            str(tmp_path / "b"),
            "--storage",
            "mcap",
        ],
        capsys,
    )
    assert code == 0, err
    assert bag_info(tmp_path / "b")["storage"] == "mcap" and "mcap storage" in out
    code, _, err = run(
        [
            "export",
            "rosbag",
            str(inst),
            str(plan),
            "--out",
            str(tmp_path / "c"),
            "--frame-id",
            "a b",
        ],
        capsys,
    )
    assert code == 2 and "frame id" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


def test_point_and_robots_arguments() -> None:
    """X,Y parses to floats; a wrong count, words or a non-finite point are refused."""
    assert _point_arg("1, -2.5") == (1.0, -2.5)
    for bad, words in [
        ("1", "expected X,Y"),
        ("1,2,3", "expected X,Y"),
        ("a,b", "expected X,Y"),
        ("nan,1", "is not a finite point"),
        ("0,inf", "is not a finite point"),
    ]:
        with pytest.raises(argparse.ArgumentTypeError, match=words):
            _point_arg(bad)
    assert _robots_arg("r0, r1,r2") == ["r0", "r1", "r2"]


def test_node_overrides_are_the_options_given() -> None:
    """No option gives no override; every parameter of the node has an option of its own."""
    parse = build_parser().parse_args
    assert _node_overrides(parse(["ros", "run"])) == {}
    options = ["--robots", "a,b", "--map", "default", "--objective", "makespan"]
    options += ["--policy", "batch", "--replan-budget", "0.5", "--robot-speed", "1", "--skills"]
    options += ["a=lift", "--skills", "b=arm", "--frame-id", "odom", "--nav2", "off", "--seed", "4"]
    options += ["--db", "node.db"]
    every = parse(["ros", "run", *options])
    assert _node_overrides(every) == {
        "robots": ["a", "b"],
        "map": "default",
        "objective": "makespan",
        "policy": "batch",
        "replan_budget": 0.5,
        "robot_speed": 1.0,
        "robot_skills": ["a=lift", "b=arm"],
        "frame_id": "odom",
        "nav2": "off",
        "seed": 4,
        "db": "node.db",
    }
    assert set(_node_overrides(every)) == set(PARAMETERS)


class _Recorder:
    """Stands in for a node runner: records each call and returns ``result``."""

    def __init__(self, result: Any) -> None:
        self.calls: list[tuple[tuple[Any, ...], dict[str, Any]]] = []
        self.result = result

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        self.calls.append((args, kwargs))
        return self.result


def _replace(monkeypatch: pytest.MonkeyPatch, runner: str, result: Any = 0) -> _Recorder:
    """A recorder in the place of ``runner`` (the command imports it when it runs)."""
    import importlib

    module, _, name = runner.rpartition(".")
    rec = _Recorder(result)
    monkeypatch.setattr(importlib.import_module(module), name, rec)
    return rec


@pytest.fixture
def ros_installed() -> None:
    """Skip where rclpy is missing: the ros commands check for it before they start a node."""
    from ros_helpers import ros_or_skip

    ros_or_skip()


def test_ros_run_hands_its_options_to_the_dispatcher(
    ros_installed: None, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """Given options, sim time, duration and --ros-args reach run_dispatcher; it gives the exit."""
    rec = _replace(monkeypatch, "mrta.ros.app.run_dispatcher")
    args = ["ros", "run", "--robots", "a,b", "--policy", "batch", "--use-sim-time"]
    args += ["--duration", "2", "--ros-args", "-p", "seed:=4"]
    assert run(args, capsys)[0] == 0
    assert rec.calls == [
        (
            ({"robots": ["a", "b"], "policy": "batch"},),
            {"use_sim_time": True, "ros_args": ["-p", "seed:=4"], "duration_s": 2.0},
        )
    ]


def test_ros_fake_robot_hands_its_options_to_the_robot(
    ros_installed: None, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """Id, start, speed, failure times and rate arrive as run_fake_robot's arguments."""
    rec = _replace(monkeypatch, "mrta.ros.app.run_fake_robot")
    args = ["ros", "fake-robot", "tb3", "--start", "1,2", "--speed", "0.5"]
    args += ["--fail-at", "3", "--recover-at", "9", "--rate", "20"]
    assert run(args, capsys)[0] == 0
    assert rec.calls == [
        (
            ("tb3", (1.0, 2.0)),
            {
                "speed": 0.5,
                "fail_at": 3.0,
                "recover_at": 9.0,
                "rate_hz": 20.0,
                "use_sim_time": False,
                "ros_args": (),
                "duration_s": None,
            },
        )
    ]


def _demo_result(delivered: list[str], **fields: Any) -> DemoResult:
    tasks = {t: {"status": "delivered", "release_s": 0.0, "dropoff_s": 4.0} for t in delivered}
    return DemoResult(tasks=tasks, sim_s=10.0, wall_s=2.0, startup_s=1.0, **fields)


def test_ros_demo_runs_the_scenario_with_its_options(
    ros_installed: None, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """The paper scenario and every option reach run_demo; all delivered: the table and exit 0."""
    result = _demo_result(["t0", "t1", "t2"], refused=["tx: bad point"])
    rec = _replace(monkeypatch, "mrta.ros.demo.run_demo", result)
    args = ["ros", "demo", "--tasks", "3", "--seed", "2", "--interval", "4", "--time-scale", "8"]
    node_options = ["--objective", "makespan", "--policy", "batch", "--replan-budget", "0.5"]
    args += node_options
    args += ["--fail", "r1@5:9", "--timeout", "60", "--domain-id", "7"]
    code, out, err = run(args, capsys)
    assert code == 0, err
    ((problem,), kwargs) = rec.calls[0]
    assert [t.id for t in problem.tasks] == ["t0", "t1", "t2"]
    assert kwargs == {
        "interval_s": 4.0,
        "time_scale": 8.0,
        "map_spec": None,
        "node_options": [
            *("--objective", "makespan", "--policy", "batch"),
            "--replan-budget",
            "0.5",
        ],
        "fail": FailSpec("r1", 5.0, 9.0),
        "timeout_s": 60.0,
        "domain_id": 7,
        "verbose": False,
    }
    assert "3 tasks for 3 fake robots, one every 4 s, time x8" in out
    assert "delivered 3/3 tasks" in out and "refused: tx: bad point" in out


@pytest.mark.parametrize(
    ("result", "code", "words"),
    [
        (_demo_result(["t0"]), 1, "not delivered within 300 s: t1"),
        (_demo_result(["t0"], stopped=["fake-robot r1"]), 1, "stopped early: fake-robot r1"),
        (_demo_result([], interrupted=True), 130, "demo interrupted"),
    ],
    ids=["timeout", "node-stopped", "interrupted"],
)
def test_ros_demo_exit_codes(
    ros_installed: None,
    monkeypatch: pytest.MonkeyPatch,
    capsys,
    result: DemoResult,
    code: int,
    words: str,
) -> None:
    """Undelivered tasks exit 1 naming them; a stopped node is named; Ctrl-C exits 130."""
    _replace(monkeypatch, "mrta.ros.demo.run_demo", result)
    got, _, err = run(["ros", "demo", "--tasks", "2"], capsys)
    assert got == code and words in err
    if result.stopped:
        assert "not delivered: t1" in err  # no timeout blamed when a node ended early
