"""ROS 2 / Nav2 hand-off: Nav2 waypoint files, rosbag2 export, and a Nav2 commander node.

- :func:`mrta.ros.nav2.export_nav2`: one YAML file per robot namespace with
  its waypoints as ``geometry_msgs/PoseStamped`` data (``mrta export nav2``).
- :func:`mrta.ros.rosbag.export_rosbag`: a rosbag2 bag with one
  ``nav_msgs/msg/Path`` per robot on ``/<robot>/plan`` (``mrta export rosbag``).
- :mod:`mrta.ros.node`: sends an exported mission to Nav2 through
  ``nav2_simple_commander.BasicNavigator(namespace=...)``; ROS is imported
  only when it runs.

Nothing here imports ``rclpy``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.ros.nav2 import export_nav2, robot_mission_dict
    from mrta.ros.node import MissionError, RobotMission, load_mission, read_robot_mission
    from mrta.ros.poses import PlannedPose, ros_namespace, waypoint_poses
    from mrta.ros.rosbag import BagPath, bag_info, export_rosbag, read_rosbag

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.ros.nav2": ["export_nav2", "robot_mission_dict"],
        "mrta.ros.node": ["MissionError", "RobotMission", "load_mission", "read_robot_mission"],
        "mrta.ros.poses": ["PlannedPose", "ros_namespace", "waypoint_poses"],
        "mrta.ros.rosbag": ["BagPath", "bag_info", "export_rosbag", "read_rosbag"],
    },
)

__all__ = [
    "BagPath",
    "MissionError",
    "PlannedPose",
    "RobotMission",
    "bag_info",
    "export_nav2",
    "export_rosbag",
    "load_mission",
    "read_robot_mission",
    "read_rosbag",
    "robot_mission_dict",
    "ros_namespace",
    "waypoint_poses",
]
