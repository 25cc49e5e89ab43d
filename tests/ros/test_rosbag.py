"""The rosbag2 export: Path messages, bags written and read back, and what is refused."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mrta.errors import InputError, OutputError
from mrta.generate import paper_scenario
from mrta.paths import Waypoint, plan_waypoints
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.ros import bag_info, export_rosbag, read_rosbag, waypoint_poses
from mrta.ros.mission import yaw_to_quaternion
from mrta.ros.rosbag import PATH_MSGTYPE, _latched_qos, _typestore, path_message


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbag_round_trip(planned: tuple[Problem, Plan], tmp_path: Path, storage: str) -> None:
    """The bag holds one nav_msgs/Path per robot with exactly the planned poses."""
    problem, plan = planned
    folder = export_rosbag(
        problem, plan, tmp_path / "bag", storage=storage, stamp_ns=1_700_000_000_5
    )
    info = bag_info(folder)
    assert info["version"] == 8 and info["storage"] == storage
    assert info["topics"] == ["/r0/plan", "/r1/plan", "/r2/plan"]
    paths = read_rosbag(folder)
    wps = plan_waypoints(problem, plan)
    for robot in problem.robots:
        bag = paths[f"/{robot.id}/plan"]
        assert bag.frame_id == "map" and bag.stamp_ns == 1_700_000_000_5
        want = [(p.x, p.y, p.yaw) for p in waypoint_poses(wps[robot.id])]
        assert len(bag.poses) == len(want) == 1 + 2 * len(plan.route(robot.id))
        for got, exp in zip(bag.poses, want, strict=True):
            assert got == pytest.approx(exp)


def test_rosbag_refuses_a_foreign_folder(planned: tuple[Problem, Plan], tmp_path: Path) -> None:
    """A folder with files mrta did not write is kept and refused; force replaces it whole."""
    problem, plan = planned
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "data.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"data\.txt"):
        export_rosbag(problem, plan, tmp_path / "bag")
    assert (tmp_path / "bag" / "data.txt").read_text() == "mine"
    export_rosbag(problem, plan, tmp_path / "bag", force=True)
    assert not (tmp_path / "bag" / "data.txt").exists()
    assert set(read_rosbag(tmp_path / "bag")) == {"/r0/plan", "/r1/plan", "/r2/plan"}


def test_rosbag_full_disk_leaves_no_partial_bag(
    planned: tuple[Problem, Plan], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """sqlite failing half-way (a full disk) is one OutputError, and no partial bag is left."""
    import sqlite3

    from rosbags.rosbag2 import Writer

    problem, plan = planned

    def full(self: object, *args: object, **kwargs: object) -> None:
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(Writer, "write", full)
    with pytest.raises(OutputError, match="database or disk is full"):
        export_rosbag(problem, plan, tmp_path / "bag")
    assert list(tmp_path.iterdir()) == []


def test_rosbag_rejects_a_plan_of_another_instance(tmp_path: Path) -> None:
    """The export validates the plan against the problem."""
    problem = paper_scenario(3, seed=0)
    with pytest.raises(InputError, match="unknown robot 'rx'"):
        export_rosbag(problem, Plan({"rx": ["t0", "t1", "t2"]}), tmp_path / "b")


def test_path_message_fields() -> None:
    """Header and every pose carry the frame and the stamp split into sec and nanosec."""
    pts = [Waypoint(0, 0, "start"), Waypoint(0, 2, "pickup", "a"), Waypoint(-1, 2, "dropoff", "a")]
    msg = path_message(pts, "odom", 3_000_000_007)
    stamps = [msg.header.stamp, *(p.header.stamp for p in msg.poses)]
    assert all((s.sec, s.nanosec) == (3, 7) for s in stamps)
    assert {msg.header.frame_id, *(p.header.frame_id for p in msg.poses)} == {"odom"}
    positions = [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
    assert positions == [(0, 0, 0), (0, 2, 0), (-1, 2, 0)]
    for p, yaw in zip(msg.poses, (math.pi / 2, math.pi, math.pi), strict=True):  # face the next
        o = p.pose.orientation
        assert (o.x, o.y, o.z, o.w) == pytest.approx(yaw_to_quaternion(yaw))


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"storage": "rosbag1"}, "storage must be one of sqlite3, mcap, got 'rosbag1'"),
        ({"waypoints": {"r0": [Waypoint(0, 0, "start")]}}, "no waypoints for robot 'r1'"),
        ({"frame_id": "my map"}, "frame id must be a TF frame name"),
    ],
)
def test_refused_before_anything_is_written(tmp_path: Path, kwargs: dict, words: str) -> None:
    """An unknown storage, a robot without waypoints or a bad frame: InputError, no folder."""
    problem = Problem((Robot("r0", (0, 0)), Robot("r1", (5, 0))), (Task("a", (1, 0), (2, 0)),))
    with pytest.raises(InputError, match=words):
        export_rosbag(problem, Plan({"r0": ["a"]}), tmp_path / "bag", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_read_keeps_the_last_path_per_topic_and_skips_other_types(tmp_path: Path) -> None:
    """Two Paths on one topic: the later one is read; a String topic is not a path."""
    from rosbags.rosbag2 import Writer

    ts = _typestore()
    first = [Waypoint(0, 0, "start"), Waypoint(1, 0, "pickup", "t0")]
    second = [Waypoint(5, 5, "start"), Waypoint(5, 6, "pickup", "a"), Waypoint(5, 8, "via")]
    with Writer(tmp_path / "bag", version=8) as writer:
        plan = writer.add_connection(
            "/r0/plan", PATH_MSGTYPE, typestore=ts, offered_qos_profiles=[_latched_qos()]
        )
        note = writer.add_connection("/note", "std_msgs/msg/String", typestore=ts)
        for stamp, pts in ((10, first), (20, second)):
            raw = ts.serialize_cdr(path_message(pts, "map", stamp, ts), PATH_MSGTYPE)
            writer.write(plan, stamp, raw)
        String = ts.types["std_msgs/msg/String"]
        writer.write(note, 15, ts.serialize_cdr(String(data="hi"), "std_msgs/msg/String"))
    paths = read_rosbag(tmp_path / "bag")
    assert list(paths) == ["/r0/plan"]
    got = paths["/r0/plan"]
    assert (got.topic, got.frame_id, got.stamp_ns) == ("/r0/plan", "map", 20)
    want = [(p.x, p.y, p.yaw) for p in waypoint_poses(second)]
    assert all(g == pytest.approx(w) for g, w in zip(got.poses, want, strict=True))
    info = bag_info(tmp_path / "bag")
    assert info["topics"] == ["/note", "/r0/plan"] and info["message_count"] == 3


@pytest.mark.parametrize("make", ["missing", "empty", "broken"])
def test_reading_what_is_not_a_bag_is_an_input_error(tmp_path: Path, make: str) -> None:
    """A missing folder, one without metadata, or a broken metadata file: one InputError."""
    folder = tmp_path / "bag"
    if make != "missing":
        folder.mkdir()
    if make == "broken":
        (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 8}\n")
    with pytest.raises(InputError, match=r"cannot read bag '.*bag'") as info:
        read_rosbag(folder)
    assert "\n" not in str(info.value)
