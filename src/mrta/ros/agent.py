"""``mrta ros agent --robot R``: one robot's allocation agent over DDS, with no dispatcher.

Each robot runs its own agent. The agents hear the task requests on
``/mrta/task_requests``, each robot's pose on ``/<R>/pose`` and their own
robot's events on ``/<R>/status``, and talk to each other only on
``/mrta/cbba`` (JSON ``std_msgs/String``): a message from a robot farther
than ``range`` metres (by the poses) is dropped, as out of radio range.

What one agent does (:class:`RobotAllocator`, pure Python, tested without
ROS): it keeps the tasks it knows of and those it knows are taken (picked
by some robot), and passes both on with every message (gossip). Over the
tasks still open it runs CBBA (:class:`~mrta.agents.cbba.CBBAAgent`) with
the agents that know the same open tasks; whenever its set of open tasks
changes it starts a fresh CBBA run over the new set. Once the run has
converged it publishes its robot's path on ``/<R>/plan`` and the stops of
the path on ``/mrta/assignments`` (the entry of its own robot, and the
tasks it picked or delivered), which is what :mod:`mrta.ros.fake_robot`
(or a Nav2 robot) follows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mrta.agents.cbba import CBBAAgent
from mrta.agents.protocol import digest
from mrta.agents.routing import RobotModel
from mrta.costs import CostMatrices, pairwise_distances
from mrta.errors import InputError
from mrta.objectives import CostEvaluator

Point = tuple[float, float]

#: Rounds (ticks of this agent) within which a peer counts as heard lately: its open tasks
#: must match before this agent settles. Long enough that a peer starved of CPU for a few
#: seconds is not taken for one out of range (the agent would then settle alone and claim
#: the peer's work); a robot that really hears no one plans alone after it.
PEER_WINDOW = 40


class RobotAllocator:
    """The state of one robot's agent; every input is a message, every output too.

    Parameters
    ----------
    robot
        This robot's id.
    robots
        Every robot's id (the fleet's order gives the agent indices).
    speed
        This robot's speed (m/s).
    objective
        What the bids price (``distance``, ``makespan``, ``delivery``).
    range_m
        Radio range in metres (``None``: hear everyone).
    """

    def __init__(
        self,
        robot: str,
        robots: Sequence[str],
        *,
        speed: float = 0.22,
        objective: str = "delivery",
        range_m: float | None = None,
    ) -> None:
        if robot not in robots:
            raise InputError(f"robot {robot!r} is not in the fleet {', '.join(robots)}")
        if range_m is not None and not (math.isfinite(range_m) and range_m > 0):
            raise InputError(f"range must be a positive number of metres, got {range_m}")
        self.robot = robot
        self.robots = list(robots)
        self.me = self.robots.index(robot)
        self.speed = float(speed)
        self.objective = objective
        self.range_m = range_m
        self.poses: dict[str, Point] = {}
        #: Task id -> (pickup, drop-off, time first heard).
        self.tasks: dict[str, tuple[Point, Point, float]] = {}
        self.taken: set[str] = set()
        self.carrying: str | None = None
        self.delivered: dict[str, tuple[float | None, float]] = {}  # id -> (picked, delivered)
        self.picked_at: dict[str, float] = {}
        self.route: list[str] = []
        self.round = 0
        self._open: tuple[str, ...] = ()
        self._agent: CBBAAgent | None = None
        self._inbox: list[dict[str, Any]] = []
        self._published: list[str] | None = None
        self._force = False
        self._key: Any = None
        self._peer_keys: dict[str, tuple[Any, int]] = {}  # robot -> (its open-set key, round)
        #: Pickups this robot reached after another robot had taken the item.
        self.duplicate_trips: list[str] = []

    # -- inputs -----------------------------------------------------------------

    def on_request(self, task_id: str, pickup: Point, dropoff: Point, time_s: float) -> None:
        """A task request (heard on ``/mrta/task_requests``)."""
        if task_id not in self.tasks:
            self.tasks[task_id] = (tuple(pickup), tuple(dropoff), time_s)  # type: ignore[assignment]

    def on_pose(self, robot: str, point: Point) -> None:
        """A robot's pose (``/<R>/pose``)."""
        self.poses[robot] = (float(point[0]), float(point[1]))

    def on_status(self, event: str, task: str | None, time_s: float) -> None:
        """An event of this robot (``/<R>/status``)."""
        if event == "reached_pickup" and task is not None:
            if task in self.route:
                self.route.remove(task)
            if task in self.taken or self.carrying is not None or self._won_by_other(task):
                # another robot took it out of this one's hearing, or is about to (the
                # running allocation gives it to that robot): a wasted trip, not a second pick
                self.duplicate_trips.append(task)
                self._force = True
                return
            self.carrying = task
            self.taken.add(task)
            self.picked_at[task] = time_s
            self._force = True
        elif event == "delivered" and task is not None and task == self.carrying:
            self.carrying = None
            self.delivered[task] = (self.picked_at.get(task), time_s)
            self._force = True

    def hears(self, other: str) -> bool:
        """True if ``other`` is within radio range (by the latest poses)."""
        if self.range_m is None:
            return True
        a, b = self.poses.get(self.robot), self.poses.get(other)
        return a is not None and b is not None and math.dist(a, b) <= self.range_m

    def on_message(self, msg: Mapping[str, Any]) -> None:
        """A message on ``/mrta/cbba``: dropped if its sender is out of range."""
        sender = msg.get("robot")
        if sender == self.robot or sender not in self.robots or not self.hears(str(sender)):
            return
        for tid, (p, d, t) in msg.get("tasks", {}).items():
            if tid not in self.tasks:
                self.tasks[tid] = ((float(p[0]), float(p[1])), (float(d[0]), float(d[1])), float(t))
        self.taken |= set(msg.get("taken", []))
        self._peer_keys[str(sender)] = (msg.get("key"), self.round)
        self._inbox.append(dict(msg))

    def warm_up(self) -> None:
        """Price one tiny route, so that the compiled route search is loaded."""
        ev = CostEvaluator(CostMatrices(np.array([[1.0, 2.0, 3.0]]), np.ones((3, 3)), np.ones(3)))
        RobotModel.of(ev, 0).improve([2, 1, 0])

    # -- one round --------------------------------------------------------------

    def _start(self) -> Point:
        if self.carrying is not None and self.carrying in self.tasks:
            return self.tasks[self.carrying][1]
        return self.poses.get(self.robot, (0.0, 0.0))

    def _rebuild(self, open_ids: tuple[str, ...]) -> None:
        """A fresh CBBA run over ``open_ids`` (this robot's own matrices)."""
        self._open = open_ids
        self.route = [t for t in self.route if t in open_ids]
        if not open_ids:
            self._agent = None
            return
        pick = np.array([self.tasks[t][0] for t in open_ids], float)
        drop = np.array([self.tasks[t][1] for t in open_ids], float)
        S = pairwise_distances(np.array([self._start()]), pick)
        costs = CostMatrices(S, pairwise_distances(drop, pick), np.linalg.norm(pick - drop, axis=1))
        ev = CostEvaluator(costs, self.objective, speed=[self.speed])
        model = replace(RobotModel.of(ev, 0), index=self.me)
        self._agent = CBBAAgent(model, len(self.robots), patience=3)

    def step(self) -> dict[str, Any]:
        """One round: rebuild on new open tasks, run CBBA on the inbox; the message to send."""
        open_ids = tuple(sorted(t for t in self.tasks if t not in self.taken))
        if open_ids != self._open:
            self._rebuild(open_ids)
        key = digest(list(open_ids))
        self._key = key
        inbox = [m["cbba"] for m in self._inbox if m.get("key") == key and m.get("cbba")]
        self._inbox = []
        out: dict[str, Any] | None = None
        if self._agent is not None:
            out = self._agent.step(self.round, inbox)[0]
            if self._agent.converged:
                self.route = [open_ids[j] for j in self._agent.route]
        self.round += 1
        return {
            "robot": self.robot,
            "key": key,
            "cbba": out,
            "tasks": {t: [list(p), list(d), r] for t, (p, d, r) in self.tasks.items()},
            "taken": sorted(self.taken),
        }

    @property
    def converged(self) -> bool:
        """The CBBA run has converged and every robot heard lately plans the same open tasks.

        (An agent ignores the CBBA tables of robots that know other open tasks,
        so without the second condition it could settle alone and claim their work.)
        """
        recent = [k for k, r in self._peer_keys.values() if self.round - r <= PEER_WINDOW]
        if any(k != self._key for k in recent):
            return False
        return self._agent is None or self._agent.converged

    def _won_by_other(self, task: str) -> bool:
        """True if the running CBBA table names another robot the winner of ``task``."""
        agent = self._agent
        if agent is None or task not in self._open:
            return False
        z = agent.z[self._open.index(task)]
        return z is not None and z != self.me

    def ceded(self) -> set[str]:
        """Tasks of the published route that the running CBBA table gives to another robot.

        While the agents re-allocate after a change, a robot must not keep
        driving to a task that its table already names another winner of:
        that winner may publish it as soon as it has settled, and two robots
        would head for one pickup.
        """
        agent = self._agent
        if agent is None or not self._published:
            return set()
        col = {t: j for j, t in enumerate(self._open)}
        return {
            t
            for t in self._published
            if t in col and agent.z[col[t]] is not None and agent.z[col[t]] != self.me
        }

    def new_route(self) -> list[str] | None:
        """The route to publish: a settled new one, or at once the old one less taken tasks.

        Tasks that the running allocation gives to another robot (:meth:`ceded`)
        leave the published route at once too.
        """
        stale = self._published is not None and any(t in self.taken for t in self._published)
        ceded = self.ceded()
        if ceded and not self.converged:
            self.route = [t for t in (self._published or []) if t not in ceded]
            stale = True
        if stale or self._force:
            self.route = [t for t in self.route if t not in self.taken]
        elif not self.converged or self._published == self.route:
            return None
        self._force = False
        self._published = list(self.route)
        return list(self.route)

    def stops(self) -> list[tuple[Point, str, str]]:
        """``(point, kind, task)`` of the robot's path after its current position."""
        out: list[tuple[Point, str, str]] = []
        if self.carrying is not None and self.carrying in self.tasks:
            out.append((self.tasks[self.carrying][1], "dropoff", self.carrying))
        for t in self.route:
            p, d, _ = self.tasks[t]
            out += [(p, "pickup", t), (d, "dropoff", t)]
        return out

    def task_states(self) -> list[dict[str, Any]]:
        """The tasks this robot picked or delivered, as the dispatcher node reports them."""
        rows = []
        for t, (picked, done) in self.delivered.items():
            rows.append(
                {
                    "id": t,
                    "status": "delivered",
                    "robot": self.robot,
                    "release_s": self.tasks[t][2] if t in self.tasks else None,
                    "pickup_s": picked,
                    "dropoff_s": done,
                }
            )
        if self.carrying is not None:
            t = self.carrying
            rows.append(
                {
                    "id": t,
                    "status": "picked",
                    "robot": self.robot,
                    "release_s": self.tasks[t][2] if t in self.tasks else None,
                    "pickup_s": self.picked_at.get(t),
                    "dropoff_s": None,
                }
            )
        return rows


def run_agent_node(
    robot: str,
    robots: Sequence[str],
    *,
    speed: float,
    objective: str,
    range_m: float | None,
    use_sim_time: bool,
    ros_args: Sequence[str] = (),
    duration_s: float | None = None,
    rate_hz: float = 10.0,
) -> int:
    """Spin one robot's agent node until Ctrl-C (``mrta ros agent``)."""
    from mrta.ros.app import spin_node

    allocator = RobotAllocator(robot, robots, speed=speed, objective=objective, range_m=range_m)
    allocator.warm_up()  # load the route search before the node joins, not during its first round
    return spin_node(
        lambda ctx: _make_node(allocator, use_sim_time, rate_hz, ctx), ros_args, duration_s
    )


def _make_node(allocator: RobotAllocator, use_sim_time: bool, rate_hz: float, context: Any) -> Any:
    """The rclpy node around ``allocator``."""
    import json

    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from rclpy.clock import Clock
    from rclpy.clock_type import ClockType
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from mrta.paths import Waypoint
    from mrta.ros.convert import json_message, path_message, pose_point, stamp_of
    from mrta.ros.protocol import parse_status, parse_task_request
    from mrta.ros.runtime import latched_qos, reliable_qos

    robot = allocator.robot
    node = Node(
        f"mrta_agent_{robot}",
        context=context,
        parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time)],
    )

    def now_s() -> float:
        return float(node.get_clock().now().nanoseconds) * 1e-9

    def on_request(msg: Any) -> None:
        try:
            task = parse_task_request(msg.data)
        except InputError as exc:
            node.get_logger().warning(str(exc))
            return
        allocator.on_request(task.id, task.pickup, task.dropoff, now_s())

    def on_pose(rid: str) -> Any:
        def handle(msg: Any) -> None:
            try:
                allocator.on_pose(rid, pose_point(msg, f"/{rid}/pose"))
            except InputError:
                return

        return handle

    def on_status(msg: Any) -> None:
        try:
            ev = parse_status(msg.data, robot)
        except InputError as exc:
            node.get_logger().warning(str(exc))
            return
        allocator.on_status(ev.event, ev.task, now_s())
        publish_assignment()

    def on_cbba(msg: Any) -> None:
        try:
            data = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(data, dict):
            allocator.on_message(data)

    node.create_subscription(String, "/mrta/task_requests", on_request, latched_qos(100))
    for rid in allocator.robots:
        node.create_subscription(PoseStamped, f"/{rid}/pose", on_pose(rid), latched_qos(1))
    node.create_subscription(String, f"/{robot}/status", on_status, reliable_qos(50))
    node.create_subscription(String, "/mrta/cbba", on_cbba, reliable_qos(100))
    cbba_pub = node.create_publisher(String, "/mrta/cbba", reliable_qos(100))
    plan_pub = node.create_publisher(Path, f"/{robot}/plan", latched_qos(1))
    assign_pub = node.create_publisher(String, "/mrta/assignments", latched_qos(1))
    stamp = [0]

    def publish_assignment() -> None:
        """The robot's path from where it is, and its stops, when its route changed."""
        if allocator.new_route() is None:
            return
        here = allocator.poses.get(robot, (0.0, 0.0))
        stops = allocator.stops()
        stamp[0] = max(int(node.get_clock().now().nanoseconds), stamp[0] + 1)
        points = [Waypoint(here[0], here[1], "start")] + [
            Waypoint(p[0], p[1], kind, task) for p, kind, task in stops
        ]
        plan_pub.publish(path_message(points if stops else [], "map", stamp_of(stamp[0])))
        entry = {
            "id": robot,
            "path_stamp_ns": stamp[0],
            "stops": [
                {"index": k + 1, "kind": kind, "task": task, "service_s": 0.0}
                for k, (_, kind, task) in enumerate(stops)
            ],
        }
        assign_pub.publish(
            json_message(
                {"time_s": round(now_s(), 3), "robots": [entry], "tasks": allocator.task_states()}
            )
        )

    def tick() -> None:
        cbba_pub.publish(json_message(allocator.step()))
        publish_assignment()

    node.create_timer(1.0 / rate_hz, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return node


__all__ = ["RobotAllocator", "run_agent_node"]
