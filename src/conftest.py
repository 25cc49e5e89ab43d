"""Doctest collection of ``src``: the ROS node modules import rclpy, so skip them without it."""

import importlib.util

# modules that import rclpy or ROS messages when loaded (see mrta.ros.runtime.require_ros)
ROS_MODULES = ["convert.py", "fake_robot.py", "node.py"]

collect_ignore = (
    []
    if importlib.util.find_spec("rclpy") is not None
    else [f"mrta/ros/{name}" for name in ROS_MODULES]
)
