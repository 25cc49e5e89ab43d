"""ROS 2 test helpers: skip without rclpy, a context with a probe node, a fleet's topics.

Tests that need rclpy skip (with the reason) where it is not installed. The
domain id each test run holds is taken in ``tests/ros/conftest.py``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from typing import Any

import pytest

#: Domain ids a run may take (ROS 2's portable range is 0..101; 0 is everyone's default).
DOMAIN_IDS = range(1, 102)
#: Wall-clock seconds a test waits for something to arrive before it fails (generous: a
#: first plan on a clean machine compiles the numba kernels while the test waits).
WAIT_S = 60.0


def ros_or_skip() -> None:
    """Skip the calling test module when rclpy cannot be imported."""
    try:
        from mrta.ros.runtime import require_ros

        require_ros()
    except Exception as exc:  # RosUnavailableError, or a broken install
        pytest.skip(str(exc), allow_module_level=True)


class Ros:
    """One rclpy context with an executor; nodes added to it are spun by :meth:`wait`."""

    def __init__(self, domain: int) -> None:
        from rclpy.executors import SingleThreadedExecutor

        from mrta.ros.runtime import init_context

        self.context = init_context(domain_id=domain, ros_signals=False)  # pytest keeps Ctrl-C
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Any] = []
        self.probe = self.add(self._node("mrta_test_probe"))

    def _node(self, name: str) -> Any:
        from rclpy.node import Node

        return Node(name, context=self.context)

    def add(self, node: Any) -> Any:
        """Spin ``node`` in :meth:`wait` from now on; return it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def wait(self, done: Callable[[], bool], timeout_s: float = WAIT_S) -> bool:
        """Spin every node until ``done()`` (True) or ``timeout_s`` wall seconds (False)."""
        from mrta.ros.runtime import spin_until

        return spin_until(self.executor, done, timeout_s)

    def spin_for(self, seconds: float) -> None:
        """Spin every node for ``seconds`` wall seconds."""
        self.wait(lambda: False, seconds)

    def listen(self, msg_type: Any, topic: str, qos: Any = None) -> list[Any]:
        """Every message the probe receives on ``topic`` from now on, in a list.

        The default QoS (reliable, volatile) matches volatile and latched publishers.
        """
        from mrta.ros.runtime import reliable_qos

        got: list[Any] = []
        self.probe.create_subscription(msg_type, topic, got.append, qos or reliable_qos(100))
        return got

    def publisher(self, msg_type: Any, topic: str, qos: Any = None) -> Any:
        """A publisher of the probe node, once some subscriber has matched it (or timed out)."""
        from mrta.ros.runtime import reliable_qos

        pub = self.probe.create_publisher(msg_type, topic, qos or reliable_qos(100))
        self.wait(lambda: pub.get_subscription_count() > 0, WAIT_S)
        return pub

    def close(self) -> None:
        """Destroy the nodes and shut the context down."""
        from mrta.ros.runtime import shutdown_context

        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        shutdown_context(self.context)


ROBOTS = {"r0": (0.0, 0.0), "r1": (5.0, 0.0), "r2": (0.0, 4.0)}
TASKS = {
    "t0": ((1.0, 1.0), (2.0, 5.0)),
    "t1": ((6.0, 1.0), (8.0, 3.0)),
    "t2": ((0.5, 5.0), (1.0, 8.0)),
    "t3": ((4.0, 4.0), (7.0, 7.0)),
    "t4": ((9.0, 2.0), (9.0, 9.0)),
}


class Fleet:
    """The probe's side of a dispatcher node: pose and request publishers, what came back."""

    def __init__(self, ros: Ros, robots: dict[str, tuple[float, float]] = ROBOTS) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path
        from std_msgs.msg import String

        from mrta.ros.runtime import latched_qos

        self.ros = ros
        self.plans = {r: ros.listen(Path, f"/{r}/plan", latched_qos(1)) for r in robots}
        self.assignments = ros.listen(String, "/mrta/assignments", latched_qos(1))
        self.responses = ros.listen(String, "/mrta/task_responses", latched_qos(100))
        self.requests = ros.publisher(String, "/mrta/task_requests")
        self.status = {r: ros.publisher(String, f"/{r}/status") for r in robots}
        self.robots = robots
        self.poses = {r: ros.publisher(PoseStamped, f"/{r}/pose") for r in robots}
        self.publish_poses()

    def publish_poses(self) -> None:
        """Every robot's pose, once."""
        from mrta.ros.convert import pose_stamped

        now = self.ros.probe.get_clock().now().to_msg()
        for r, xy in self.robots.items():
            self.poses[r].publish(pose_stamped(*xy, 0.0, "map", now))

    def located(self, timeout_s: float = WAIT_S) -> bool:
        """Publish the poses every half second until the node dispatches (assignments come)."""
        deadline = time.monotonic() + timeout_s
        while not self.assignments and time.monotonic() < deadline:
            self.publish_poses()
            self.ros.wait(lambda: bool(self.assignments), 0.5)
        return bool(self.assignments)

    def request(self, task_id: str, pickup: Any, dropoff: Any, **extra: Any) -> None:
        """Publish one JSON task request."""
        from std_msgs.msg import String

        data = {"task_id": task_id, "pickup": list(pickup), "dropoff": list(dropoff), **extra}
        self.requests.publish(String(data=json.dumps(data)))

    def answers(self) -> dict[str | None, dict[str, Any]]:
        """The latest answer per task id."""
        out = {}
        for m in self.responses:
            d = json.loads(m.data)
            out[d["task_id"]] = d
        return out

    def last(self) -> dict[str, Any]:
        """The latest assignments message."""
        return dict(json.loads(self.assignments[-1].data)) if self.assignments else {}

    def routes(self) -> dict[str, list[str]]:
        """Task ids per robot in the latest assignments."""
        return {e["id"]: e["route"] for e in self.last().get("robots", [])}

    def covered(self, task_ids: set[str]) -> bool:
        """True once the latest assignments route every one of ``task_ids``."""
        routed = {t for route in self.routes().values() for t in route}
        return task_ids <= routed


def visits(fleet: Fleet, robot: str) -> list[str]:
    """Which pickups ('p:t0') and drop-offs ('d:t0') the robot's latest path passes through."""
    from mrta.ros.convert import path_points

    pts = path_points(fleet.plans[robot][-1])
    out = []
    for x, y in pts[1:]:
        for tid, (p, d) in TASKS.items():
            if math.dist((x, y), p) < 1e-6:
                out.append(f"p:{tid}")
            elif math.dist((x, y), d) < 1e-6:
                out.append(f"d:{tid}")
    return out
