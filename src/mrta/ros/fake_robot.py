"""A stand-in robot for the dispatcher node: follows ``/<R>/plan``, reports its pose and stops.

``mrta ros fake-robot R`` drives a point robot along the latest
``nav_msgs/Path`` on ``/R/plan`` at a constant speed (TurtleBot3 Burger,
0.22 m/s, by default), publishes ``/R/pose`` (``geometry_msgs/PoseStamped``)
and reports on ``/R/status`` when it reaches a pickup and when it has
delivered (after the task's service time at each stop). Which poses of a path
are stops it reads from the robot's entry in ``/mrta/assignments`` whose
``path_stamp`` equals the path's stamp; it waits until that entry arrives.
It can be told to fail (stand still, report ``failed``) and to recover.

Motion follows the node's clock, so with ``use_sim_time`` (a ``/clock``
publisher such as ``mrta ros demo``) it runs as fast as that clock.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from mrta.errors import InputError
from mrta.problem import DEFAULT_SPEED_MPS, Point, Robot
from mrta.ros.convert import path_points, pose_stamped, stamp_ns, text_message
from mrta.ros.protocol import status_text
from mrta.ros.runtime import ASSIGNMENTS_READER_DEPTH, latched_qos, reliable_qos
from mrta.ros.settings import check_robot_ids

#: How often the robot moves and publishes its pose, in wall-clock hertz.
DEFAULT_RATE_HZ = 10.0


@dataclass(frozen=True)
class StopInfo:
    """Pose ``index`` of a path is the ``kind`` stop of ``task``, with ``service_s`` there."""

    kind: str
    task: str
    service_s: float


def stops_from_assignment(data: Any, robot: str) -> tuple[int, dict[int, StopInfo]] | None:
    """``(path_stamp_ns, {pose index: stop})`` of ``robot`` in an assignments message."""
    if not isinstance(data, dict):
        return None
    for entry in data.get("robots", []):
        if isinstance(entry, dict) and entry.get("id") == robot:
            stamp = entry.get("path_stamp_ns")
            if not isinstance(stamp, int):
                return None
            stops = {
                int(s["index"]): StopInfo(s["kind"], s["task"], float(s.get("service_s", 0.0)))
                for s in entry.get("stops", [])
            }
            return stamp, stops
    return None


class FakeRobot(Node):
    """A point robot that drives its ``/<R>/plan`` and reports what it does.

    Parameters
    ----------
    robot
        Robot id; its topics live in ``/<robot>/``.
    start
        Where it stands at start-up, metres.
    speed
        Constant driving speed, m/s.
    fail_at, recover_at
        Node-clock seconds after start-up at which it fails (stops and
        reports ``failed``) and recovers (reports ``recovered``); ``None``: never.
    rate_hz
        Wall-clock rate of motion steps and pose messages.
    use_sim_time
        Follow ``/clock`` instead of the system clock.
    context
        The rclpy context to live in.
    """

    def __init__(
        self,
        robot: str,
        start: Point,
        *,
        speed: float = DEFAULT_SPEED_MPS,
        fail_at: float | None = None,
        recover_at: float | None = None,
        rate_hz: float = DEFAULT_RATE_HZ,
        use_sim_time: bool = False,
        context: Any = None,
    ) -> None:
        check_robot_ids([robot])
        checked = Robot(robot, start, speed)  # the library's checks of id, start and speed
        for name, value in (("fail_at", fail_at), ("recover_at", recover_at)):
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a time >= 0 in seconds, got {value}")
        if recover_at is not None and (fail_at is None or recover_at <= fail_at):
            raise InputError("recover_at needs a fail_at before it")
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise InputError(f"rate_hz must be positive, got {rate_hz}")
        super().__init__(
            f"mrta_fake_robot_{robot}",
            context=context,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time)],
        )
        self.robot = robot
        self.speed = checked.speed
        self.position: Point = checked.start
        self.yaw = 0.0
        self.failed = False
        self.fail_at, self.recover_at = fail_at, recover_at
        self.events: list[tuple[str, str | None]] = []  # what it reported, in order
        self._path: list[Point] = []
        self._path_stamp: int | None = None
        self._next = 1  # index of the pose driven to; 0 is where the plan starts
        self._stops: dict[int, StopInfo] | None = None
        self._assigned: tuple[int, dict[int, StopInfo]] | None = None
        self._dwell_until: float | None = None
        self._after_dwell: tuple[str, str] | None = None
        self._t0 = self._now()
        self._last = self._t0
        ns = f"/{robot}"
        # latched, as AMCL's pose: a dispatcher that starts later still learns where it is
        self._pose_pub = self.create_publisher(PoseStamped, f"{ns}/pose", latched_qos(1))
        self._status_pub = self.create_publisher(String, f"{ns}/status", reliable_qos(50))
        self.create_subscription(Path, f"{ns}/plan", self._on_path, latched_qos(1))
        self.create_subscription(
            String,
            "/mrta/assignments",
            self._on_assignments,
            latched_qos(ASSIGNMENTS_READER_DEPTH),
        )
        self.create_timer(1.0 / rate_hz, self._step, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # --- inputs -------------------------------------------------------------------------
    def _now(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    def _on_path(self, msg: Any) -> None:
        self._path = path_points(msg)
        self._path_stamp = stamp_ns(msg.header.stamp)
        self._next = 1
        self._stops = None
        self._match()

    def _on_assignments(self, msg: Any) -> None:
        try:
            data = json.loads(msg.data)
        except ValueError:
            return
        found = stops_from_assignment(data, self.robot)
        if found is not None:
            self._assigned = found
            self._match()

    def _match(self) -> None:
        """Take the stops of the current path once its assignment entry is known.

        An entry for another (newer) path means the current one is outdated:
        the robot waits for the new path rather than report stops of the old.
        """
        if self._assigned is None:
            return
        self._stops = self._assigned[1] if self._assigned[0] == self._path_stamp else None

    # --- motion -------------------------------------------------------------------------
    def _report(self, event: str, task: str | None = None) -> None:
        self.events.append((event, task))
        self._status_pub.publish(text_message(status_text(event, task, self.position)))
        self.get_logger().info(
            f"{event}{' ' + task if task else ''} at "
            f"({self.position[0]:.2f}, {self.position[1]:.2f})"
        )

    def _arrive(self, index: int, t: float) -> None:
        stop = (self._stops or {}).get(index)
        if stop is None:
            return
        if stop.kind == "pickup":
            self._report("reached_pickup", stop.task)
            after = None
        else:
            after = ("delivered", stop.task)
        if stop.service_s > 0:
            self._dwell_until, self._after_dwell = t + stop.service_s, after
        elif after is not None:
            self._report(*after)

    def _step(self) -> None:
        now = self._now()
        if now < self._last:  # the clock was reset (a new /clock source): start over from now
            self._last = now
        elapsed = now - self._t0
        if not self.failed and self.fail_at is not None and elapsed >= self.fail_at:
            self.failed, self.fail_at = True, None
            self._report("failed")
        if self.failed and self.recover_at is not None and elapsed >= self.recover_at:
            self.failed, self.recover_at = False, None
            self._report("recovered")
        if not self.failed:
            self._drive(self._last, now)
        self._last = now
        self._pose_pub.publish(
            pose_stamped(*self.position, self.yaw, "map", self.get_clock().now().to_msg())
        )

    def _drive(self, t: float, now: float) -> None:
        """Move from time ``t`` to ``now``: dwell at stops, drive towards the next pose."""
        while t < now:
            if self._dwell_until is not None:
                if self._dwell_until > now:
                    return
                t = self._dwell_until
                self._dwell_until, after = None, self._after_dwell
                self._after_dwell = None
                if after is not None:
                    self._report(*after)
                continue
            if self._stops is None or self._next >= len(self._path):
                return
            tx, ty = self._path[self._next]
            x, y = self.position
            dist = math.hypot(tx - x, ty - y)
            if dist > 1e-9:
                self.yaw = math.atan2(ty - y, tx - x)
            need = dist / self.speed
            if t + need <= now:
                self.position, t = (tx, ty), t + need
                index, self._next = self._next, self._next + 1
                self._arrive(index, t)
            else:
                f = (now - t) * self.speed / dist
                self.position = (x + f * (tx - x), y + f * (ty - y))
                return
