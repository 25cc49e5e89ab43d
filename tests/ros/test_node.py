"""The dispatcher node under real rclpy over DDS: poses and requests in, paths out."""

from __future__ import annotations

import itertools
import json
import math
from typing import Any

import pytest
from hostile import raw_json
from ros_helpers import ROBOTS, TASKS, Fleet, Ros, ros_or_skip, visits

ros_or_skip()

from geometry_msgs.msg import PoseWithCovarianceStamped  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from mrta.errors import InputError  # noqa: E402
from mrta.ros.convert import path_points  # noqa: E402
from mrta.ros.node import DispatcherNode  # noqa: E402
from mrta.ros.runtime import latched_qos  # noqa: E402


@pytest.fixture
def node(ros: Ros) -> DispatcherNode:
    """A dispatcher for r0, r1, r2 with a fixed number of solver iterations' worth of time."""
    return ros.add(DispatcherNode({"robots": list(ROBOTS)}, context=ros.context))


def test_start_up_parameters_and_shutdown(ros: Ros) -> None:
    """The node declares its parameters read-only, refuses bad ones, and shuts down cleanly."""
    n = ros.add(
        DispatcherNode({"robots": ["a", "b"], "objective": "makespan"}, context=ros.context)
    )
    assert n.get_parameter("robots").value == ["a", "b"]
    assert n.get_parameter("objective").value == "makespan"
    assert n.settings.robots == ("a", "b") and n.dispatcher is None
    from rclpy.parameter import Parameter

    result = n.set_parameters([Parameter("policy", value="batch")])[0]
    assert not result.successful
    topics = {name for name, _ in n.get_publisher_names_and_types_by_node(n.get_name(), "/")}
    assert {"/a/plan", "/b/plan", "/mrta/assignments", "/mrta/task_responses"} <= topics
    with pytest.raises(InputError, match="replan_budget"):
        DispatcherNode({"replan_budget": -1.0}, context=ros.context)
    with pytest.raises(InputError, match="cannot name a ROS namespace"):
        DispatcherNode({"robots": ["r-0"]}, context=ros.context)
    with pytest.raises(InputError, match="policy 'fastest'"):
        DispatcherNode({"policy": "fastest"}, context=ros.context)
    with pytest.raises(InputError, match="objective"):
        DispatcherNode({"objective": "speed"}, context=ros.context)
    assert n.get_node_names().count("mrta_dispatcher") == 1  # the refused ones are gone


def test_plans_for_poses_and_tasks(ros: Ros, node: DispatcherNode) -> None:
    """Five tasks: every used robot gets a Path that visits each pickup before its drop-off."""
    fleet = Fleet(ros)
    assert fleet.located()
    for tid, (p, d) in TASKS.items():
        fleet.request(tid, p, d)
    assert ros.wait(lambda: fleet.covered(set(TASKS)))
    routes = fleet.routes()

    def paths_follow_routes() -> bool:
        return all(
            bool(fleet.plans[r]) and visits(fleet, r) == [f"{k}:{t}" for t in tids for k in "pd"]
            for r, tids in routes.items()
            if tids
        )

    assert ros.wait(paths_follow_routes)
    seen = [v for r, tids in routes.items() if tids for v in visits(fleet, r)]
    assert sorted(seen) == sorted(f"{k}:{t}" for t in TASKS for k in "pd")
    assert all(fleet.plans[r][-1].header.frame_id == "map" for r in ROBOTS)
    assert ros.wait(lambda: set(TASKS) <= set(fleet.answers()))
    assert all(fleet.answers()[t]["accepted"] for t in TASKS)
    etas = {s["task"]: s["eta_s"] for e in fleet.last()["robots"] for s in e["stops"]}
    assert set(etas) == set(TASKS) and all(v is not None and v > 0 for v in etas.values())


def test_amcl_pose_locates_a_robot(ros: Ros) -> None:
    """A latched PoseWithCovarianceStamped on /R/amcl_pose (as AMCL sends it) counts as a pose."""
    pub = ros.probe.create_publisher(PoseWithCovarianceStamped, "/solo/amcl_pose", latched_qos(1))
    msg = PoseWithCovarianceStamped()
    msg.header.frame_id = "map"
    msg.pose.pose.position.x, msg.pose.pose.position.y = 2.0, 3.0
    msg.pose.pose.orientation.w = 1.0
    pub.publish(msg)  # before the node exists: only a transient-local subscription gets it
    n = ros.add(DispatcherNode({"robots": ["solo"]}, context=ros.context))
    assert ros.wait(lambda: n.dispatcher is not None)
    assert n.dispatcher.state()["robots"][0]["position"] == [2.0, 3.0]


def test_a_new_task_replans(ros: Ros, node: DispatcherNode) -> None:
    """A task arriving later is planned onto some robot's path, and the plan is re-published."""
    fleet = Fleet(ros)
    assert fleet.located()
    fleet.request("t0", *TASKS["t0"])
    assert ros.wait(lambda: fleet.covered({"t0"}))
    before = node.num_plans
    fleet.request("t3", *TASKS["t3"])
    assert ros.wait(lambda: fleet.covered({"t0", "t3"}))
    assert node.num_plans > before
    owner = next(r for r, tids in fleet.routes().items() if "t3" in tids)
    assert ros.wait(lambda: "p:t3" in (visits(fleet, owner) if fleet.plans[owner] else []))


def test_malformed_requests_are_answered_and_the_node_keeps_serving(
    ros: Ros, node: DispatcherNode
) -> None:
    """Bad JSON, a NaN point, an unknown skill, a repeated id: errors on the responses topic."""
    fleet = Fleet(ros)
    assert fleet.located()
    fleet.requests.publish(String(data="{this is not json"))
    fleet.requests.publish(String(data='{"task_id": "nan", "pickup": [NaN, 1], "dropoff": [1, 1]}'))
    fleet.request("weld", (1, 1), (2, 2), skills=["weld"])
    fleet.request("t0", *TASKS["t0"])
    fleet.request("t0", *TASKS["t1"])
    assert ros.wait(lambda: len(fleet.responses) >= 5)
    got = [json.loads(m.data) for m in fleet.responses]
    by_id = {d["task_id"]: d for d in got}
    assert "not valid JSON" in by_id[None]["error"]
    assert "not a finite point" in by_id["nan"]["error"]
    assert "skills ['weld']" in by_id["weld"]["error"]
    t0 = sorted((d["accepted"], d["error"] or "") for d in got if d["task_id"] == "t0")
    assert t0[0][0] is False and "requested already" in t0[0][1] and t0[1] == (True, "")
    assert not any(d["accepted"] for d in got if d["task_id"] != "t0")
    fleet.request("t1", *TASKS["t1"])
    assert ros.wait(lambda: fleet.covered({"t0", "t1"}) and "t1" in fleet.answers())
    assert fleet.answers()["t1"]["accepted"]


def test_a_robot_failure_moves_its_tasks(ros: Ros, node: DispatcherNode) -> None:
    """When a robot reports 'failed', its tasks go to the others and its path is emptied."""
    fleet = Fleet(ros)
    assert fleet.located()
    for tid, (p, d) in TASKS.items():
        fleet.request(tid, p, d)
    assert ros.wait(lambda: fleet.covered(set(TASKS)))
    victim, lost = max(fleet.routes().items(), key=lambda kv: len(kv[1]))
    assert lost
    fleet.status[victim].publish(String(data=json.dumps({"event": "failed"})))
    assert ros.wait(lambda: not fleet.routes()[victim] and fleet.covered(set(TASKS)))
    assert ros.wait(lambda: len(fleet.plans[victim][-1].poses) == 0)
    state = {e["id"]: e["status"] for e in fleet.last()["robots"]}
    assert state[victim] == "failed"
    others = {t for r, tids in fleet.routes().items() if r != victim for t in tids}
    assert set(lost) <= others


def test_status_events_drive_the_dispatcher(ros: Ros, node: DispatcherNode) -> None:
    """reached_pickup then delivered, reported by the robot, complete its task."""
    fleet = Fleet(ros)
    assert fleet.located()
    fleet.request("t0", *TASKS["t0"])
    assert ros.wait(lambda: fleet.covered({"t0"}))
    robot = next(r for r, tids in fleet.routes().items() if "t0" in tids)
    other = next(r for r in ROBOTS if r != robot)
    # a wrong report is refused (logged) and changes nothing
    fleet.status[other].publish(String(data=json.dumps({"event": "delivered", "task": "t0"})))
    fleet.status[robot].publish(String(data='{"event": "reached_pickup", "task": "t0"}'))
    fleet.status[robot].publish(String(data='{"event": "delivered", "task": "t0"}'))

    def delivered() -> bool:
        tasks = {t["id"]: t for t in fleet.last().get("tasks", [])}
        return tasks.get("t0", {}).get("status") == "delivered"

    assert ros.wait(delivered)
    assert {t["id"]: t for t in fleet.last()["tasks"]}["t0"]["robot"] == robot


def test_on_a_map_paths_go_around_obstacles(ros: Ros) -> None:
    """With map 'default' each path leg stays in free space; a pickup in a wall is refused."""
    from mrta.maps import as_free_space, default_map

    n = ros.add(DispatcherNode({"robots": list(ROBOTS), "map": "default"}, context=ros.context))
    fleet = Fleet(ros)
    assert fleet.located()
    fleet.request("across", (1.0, 1.0), (4.0, 12.0))  # around racks, through a doorway
    fleet.request("wall", (2.0, 5.0), (1.0, 8.0))  # (2, 5) lies in a shelf rack
    assert ros.wait(
        lambda: {"across", "wall"} <= set(fleet.answers()) and fleet.covered({"across"})
    )
    assert "lies in an obstacle" in fleet.answers()["wall"]["error"]
    robot = next(r for r, tids in fleet.routes().items() if tids)
    assert ros.wait(lambda: bool(fleet.plans[robot]))
    pts = path_points(fleet.plans[robot][-1])
    assert len(pts) > 3  # start, pickup, drop-off and via points between them
    space = as_free_space(default_map())
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        k = max(2, int(math.dist((x0, y0), (x1, y1)) / 0.02))
        assert all(
            space.is_free(x0 + (x1 - x0) * i / k, y0 + (y1 - y0) * i / k) for i in range(k + 1)
        )
    assert n.settings.map == "default"


#: Hostile values for every field of a task request (issue 25): huge and edge numbers,
#: NaN, lone surrogates, digits of other scripts, long strings.
HOSTILE = [10**400, 1e308, math.nan, "\ud800", "a\udfffb", "١٢", "x" * 300, [10**400]]


def test_hostile_messages_on_every_topic_leave_the_node_planning(
    ros: Ros, node: DispatcherNode
) -> None:
    """Hostile requests, statuses and poses are refused one by one; a valid request is planned.

    Every task request with a hostile field is answered with an error (a valid
    Unicode id such as '١٢' is accepted), statuses and poses are ignored with a
    log line, the node never stops spinning, and a valid request sent after
    them all is planned.
    """
    from geometry_msgs.msg import PoseStamped

    from mrta.ros.convert import pose_stamped

    fleet = Fleet(ros)
    assert fleet.located()
    sent: list[str] = []
    fields = ["task_id", "pickup", "dropoff", "skills", "pickup_service", "dropoff_service"]
    for field in fields:
        for k, value in enumerate(HOSTILE):
            tid = f"h{len(sent)}"
            data: dict[str, Any] = {"task_id": tid, "pickup": [1, 1], "dropoff": [2, 2]}
            data[field] = value
            if field in ("pickup", "dropoff") and k % 2:
                data[field] = [value, 1]  # inside the point as well as instead of it
            fleet.requests.publish(String(data=raw_json(data).decode()))
            sent.append(tid)
    for text in ('{"task_id": "n", "pickup": [1' + "0" * 5000 + ', 1], "dropoff": [2, 2]}',
                 '{"task_id": "\\ud800\\udc00x", "pickup": [1, 1], "dropoff": [2, 2]}',
                 "[" * 5000, '"\\ud800"', "\x00"):  # fmt: skip
        fleet.requests.publish(String(data=text))
    for robot in ROBOTS:
        for value in HOSTILE:
            for status in ({"event": value}, {"event": "delivered", "task": value},
                           {"event": "recovered", "position": [value, 1.0]}):  # fmt: skip
                fleet.status[robot].publish(String(data=raw_json(status).decode()))
    pose_pub = ros.publisher(PoseStamped, "/r1/pose")
    amcl_pub = ros.publisher(PoseWithCovarianceStamped, "/r2/amcl_pose")
    for value in (math.inf, -math.inf, math.nan, 1e308, -1e308, 1e20):
        pose_pub.publish(pose_stamped(value, 1.0, 0.0, "map", ros.probe.get_clock().now().to_msg()))
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"
        msg.pose.pose.position.x, msg.pose.pose.position.y = 1.0, value
        amcl_pub.publish(msg)
    fleet.request("ok1", *TASKS["t1"])
    assert ros.wait(lambda: "ok1" in fleet.answers() and fleet.covered({"ok1"}))
    answers = fleet.answers()
    assert answers["ok1"]["accepted"] and answers["ok1"]["error"] is None
    refused = [t for t in sent if t in answers]
    assert len(refused) >= len(sent) - len(HOSTILE)  # task_id probes answer under that id
    assert not any(answers[t]["accepted"] for t in refused)
    errors = [answers[t]["error"] for t in refused]
    assert all(e and "\n" not in e and len(e) < 600 for e in errors)
    assert answers.get("١٢", {}).get("accepted") is True  # valid Unicode is not refused
    positions = {r["id"]: r["position"] for r in node.dispatcher.state()["robots"]}
    assert all(abs(c) <= 1e7 for xy in positions.values() for c in xy)
