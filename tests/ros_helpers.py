"""ROS 2 test helpers: skip without rclpy, a context with a probe node to publish and listen.

Tests that need rclpy skip (with the reason) where it is not installed. Each
test run takes a ROS domain id no other run on this machine holds (a lock
file per id in the temp folder) and keeps discovery on this host, so
parallel runs do not hear each other.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

#: Domain ids a run may take (ROS 2's portable range is 0..101; 0 is everyone's default).
DOMAIN_IDS = range(1, 102)
#: Wall-clock seconds a test waits for something to arrive before it fails.
WAIT_S = 10.0


def ros_or_skip() -> None:
    """Skip the calling test module when rclpy cannot be imported."""
    try:
        from mrta.ros.runtime import require_ros

        require_ros()
    except Exception as exc:  # RosUnavailableError, or a broken install
        pytest.skip(f"ROS 2 not available ({exc})", allow_module_level=True)


class Ros:
    """One rclpy context with an executor; nodes added to it are spun by :meth:`wait`."""

    def __init__(self, domain: int) -> None:
        from rclpy.executors import SingleThreadedExecutor

        from mrta.ros.runtime import init_context

        self.context = init_context(domain_id=domain)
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
