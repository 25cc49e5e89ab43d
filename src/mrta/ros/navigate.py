"""Driving robots through Nav2's ``NavigateThroughPoses`` and reading its feedback as events.

Used by the dispatcher node when ``nav2_msgs`` can be imported (a full ROS 2
install with Nav2); without it the ``/<R>/plan`` topics are the hand-off and
this module's action part is never loaded. :class:`Nav2Progress` (no ROS)
turns the feedback's ``number_of_poses_remaining`` into the stops passed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: Name of Nav2's action server, inside each robot's namespace.
NAV2_ACTION = "navigate_through_poses"


@dataclass
class Nav2Progress:
    """Which stops of a goal Nav2 has passed, from its remaining-pose counts.

    The goal holds the path's poses ``1..num_poses`` (pose 0 is where the
    robot stood when it was planned); ``stops`` maps a path index to
    ``(kind, task)``.

    Examples
    --------
    >>> p = Nav2Progress(4, {2: ("pickup", "t0"), 4: ("dropoff", "t0")})
    >>> p.remaining(3), p.remaining(2), p.finished()
    ([], [('pickup', 't0')], [('dropoff', 't0')])
    """

    num_poses: int
    stops: Mapping[int, tuple[str, str]]
    passed: int = field(default=0)

    def remaining(self, count: int) -> list[tuple[str, str]]:
        """Stops passed now that ``count`` poses are left (in path order)."""
        return self._upto(self.num_poses - max(0, min(int(count), self.num_poses)))

    def finished(self) -> list[tuple[str, str]]:
        """Stops not reported yet when the goal succeeded."""
        return self._upto(self.num_poses)

    def _upto(self, passed: int) -> list[tuple[str, str]]:
        out = [self.stops[k] for k in sorted(self.stops) if self.passed < k <= passed]
        self.passed = max(self.passed, passed)
        return out


class Nav2Link:
    """One robot's ``NavigateThroughPoses`` client: send a route, report what Nav2 says.

    ``on_stop(kind, task)`` is called when a stop is passed, ``on_pose(x, y)``
    with the feedback's pose, ``on_abort(reason)`` when Nav2 gives up.
    """

    def __init__(
        self,
        node: Any,
        robot: str,
        *,
        on_stop: Callable[[str, str], None],
        on_pose: Callable[[float, float], None],
        on_abort: Callable[[str], None],
    ) -> None:
        from nav2_msgs.action import NavigateThroughPoses
        from rclpy.action.client import ActionClient

        self._action = NavigateThroughPoses
        self.robot = robot
        self.client: Any = ActionClient(node, NavigateThroughPoses, f"/{robot}/{NAV2_ACTION}")
        self._node = node
        self._on_stop, self._on_pose, self._on_abort = on_stop, on_pose, on_abort
        self._goal: Any = None
        self._progress: Nav2Progress | None = None
        self._serial = 0

    def available(self) -> bool:
        """True if the robot's Nav2 action server is up."""
        return bool(self.client.server_is_ready())

    def send(self, path_msg: Any, stops: Mapping[int, tuple[str, str]]) -> bool:
        """Send the poses of ``path_msg`` after its first as a new goal; False if no server."""
        self.cancel()
        poses = list(path_msg.poses[1:])
        if not poses or not self.available():
            return False
        goal = self._action.Goal()
        if isinstance(goal.poses, list):  # Humble, Jazzy: geometry_msgs/PoseStamped[]
            goal.poses = poses
        else:  # Kilted on: nav_msgs/Goals
            goal.poses.header = path_msg.header
            goal.poses.goals = poses
        self._serial += 1
        serial = self._serial
        self._progress = Nav2Progress(len(poses), dict(stops))
        future = self.client.send_goal_async(
            goal, feedback_callback=lambda fb: self._feedback(serial, fb)
        )
        future.add_done_callback(lambda f: self._accepted(serial, f))
        return True

    def cancel(self) -> None:
        """Cancel the goal in flight, if any."""
        self._serial += 1
        if self._goal is not None:
            self._goal.cancel_goal_async()
            self._goal = None

    def _accepted(self, serial: int, future: Any) -> None:
        handle = future.result()
        if serial != self._serial:
            if handle.accepted:
                handle.cancel_goal_async()
            return
        if not handle.accepted:
            self._on_abort("Nav2 rejected the goal")
            return
        self._goal = handle
        handle.get_result_async().add_done_callback(lambda f: self._result(serial, f))

    def _feedback(self, serial: int, feedback_msg: Any) -> None:
        if serial != self._serial or self._progress is None:
            return
        fb = feedback_msg.feedback
        self._on_pose(
            float(fb.current_pose.pose.position.x), float(fb.current_pose.pose.position.y)
        )
        for kind, task in self._progress.remaining(int(fb.number_of_poses_remaining)):
            self._on_stop(kind, task)

    def _result(self, serial: int, future: Any) -> None:
        from action_msgs.msg import GoalStatus

        if serial != self._serial or self._progress is None:
            return
        status = future.result().status
        self._goal = None
        if status == GoalStatus.STATUS_SUCCEEDED:
            for kind, task in self._progress.finished():
                self._on_stop(kind, task)
        elif status == GoalStatus.STATUS_ABORTED:
            self._on_abort("Nav2 aborted the goal")
