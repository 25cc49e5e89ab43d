"""ROS 2: the dispatcher node, a stand-in robot, and the Nav2 / rosbag2 exports of a plan.

- ``mrta ros run`` (:mod:`mrta.ros.node`): the online dispatcher as a ROS 2
  node: robots' poses, status events and JSON task requests in,
  ``nav_msgs/Path`` plans per robot and JSON assignments out; drives Nav2
  where ``nav2_msgs`` is installed. ``mrta ros fake-robot`` and
  ``mrta ros demo`` run the loop without real robots. See ``docs/ros.md``.
- :func:`mrta.ros.nav2.export_nav2`: one YAML file per robot namespace with
  its waypoints as ``geometry_msgs/PoseStamped`` data (``mrta export nav2``).
- :func:`mrta.ros.rosbag.export_rosbag`: a rosbag2 bag with one
  ``nav_msgs/msg/Path`` per robot on ``/<robot>/plan`` (``mrta export rosbag``).

Importing this package does not import ``rclpy``; the node modules do.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.ros.mission import MissionError, RobotMission, load_mission, read_robot_mission
    from mrta.ros.nav2 import export_nav2, robot_mission_dict
    from mrta.ros.poses import PlannedPose, ros_namespace, waypoint_poses
    from mrta.ros.rosbag import BagPath, bag_info, export_rosbag, read_rosbag

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.ros.nav2": ["export_nav2", "robot_mission_dict"],
        "mrta.ros.mission": ["MissionError", "RobotMission", "load_mission", "read_robot_mission"],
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
