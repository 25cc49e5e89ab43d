"""The mrta dispatcher as a ROS 2 node: robots' poses and task requests in, plans out.

``mrta ros run`` (or ``python -m mrta.ros run``) starts it. Topics, for every
robot ``R`` of the ``robots`` parameter (see ``docs/ros.md``):

==========================  =====  =========================================  ==============
topic                       dir    type                                       QoS
==========================  =====  =========================================  ==============
``/R/pose``                 in     ``geometry_msgs/PoseStamped``              any
``/R/amcl_pose``            in     ``geometry_msgs/PoseWithCovarianceStamped`` any
``/R/status``               in     ``std_msgs/String`` (JSON event)           reliable
``/mrta/task_requests``     in     ``std_msgs/String`` (JSON task)            reliable, any
``/R/plan``                 out    ``nav_msgs/Path``                          transient local
``/mrta/assignments``       out    ``std_msgs/String`` (JSON)                 transient local
``/mrta/task_responses``    out    ``std_msgs/String`` (JSON)                 transient local
==========================  =====  =========================================  ==============

The node holds no planning logic: it turns messages into
:class:`mrta.dispatch.Dispatcher` events (the dispatcher decides) and the
dispatcher's plan into messages. With ``nav2_msgs`` importable it also sends
each route to the robot's Nav2 ``NavigateThroughPoses`` server.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from mrta.dispatch import Dispatcher, Update
from mrta.errors import InputError, MrtaError
from mrta.maps import FreeSpace
from mrta.problem import Point, Robot, Task
from mrta.ros import protocol
from mrta.ros.convert import json_message, path_message, pose_point, stamp_of, text_message
from mrta.ros.route import RobotRoute, robot_routes
from mrta.ros.runtime import (
    best_effort_qos,
    latched_qos,
    nav2_available,
    reliable_qos,
    subscribe_any,
)
from mrta.ros.settings import PARAMETERS, NodeSettings, settings_from_parameters
from mrta.store import Store, StoredFleet, StoreError

#: Node name of the dispatcher.
NODE_NAME = "mrta_dispatcher"
#: Topic of task requests (in) and of the answers to them (out).
REQUESTS_TOPIC = "/mrta/task_requests"
RESPONSES_TOPIC = "/mrta/task_responses"
#: Topic of the JSON plan published after every change.
ASSIGNMENTS_TOPIC = "/mrta/assignments"
#: Wall seconds between two releases of the task requests received meanwhile.
RELEASE_PERIOD_S = 0.05
#: Wall seconds between two reports of robots whose pose is still unknown.
POSE_WAIT_REPORT_S = 5.0
#: ``kind`` and id of the node's fleet in its store (one node per store file).
STORE_KIND = "ros"
STORE_FLEET = "ros"
#: Wall seconds between two commits in which nothing but robots' positions changed.
POSITION_COMMIT_S = 1.0


def _parameter(name: str, value: Any) -> Parameter[Any]:
    return Parameter(name, value=value)


class DispatcherNode(Node):
    """A :class:`~mrta.dispatch.Dispatcher` behind ROS 2 topics.

    Parameters
    ----------
    overrides
        Parameter values that win over ``--ros-args`` and the defaults of
        :data:`mrta.ros.settings.PARAMETERS` (the CLI's options).
    use_sim_time
        Follow ``/clock`` (e.g. from ``mrta ros demo``) instead of the system clock.
    context
        The rclpy context to live in.

    Raises
    ------
    InputError
        If a parameter is invalid (named in the message).
    """

    def __init__(
        self,
        overrides: Mapping[str, Any] | None = None,
        *,
        use_sim_time: bool = False,
        context: Any = None,
    ) -> None:
        given = [_parameter(k, v) for k, v in (overrides or {}).items()]
        given.append(Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time))
        super().__init__(NODE_NAME, context=context, parameter_overrides=given)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()  # a refused parameter must not leave a node behind
            raise

    def _setup(self) -> None:
        for name, (default, text) in PARAMETERS.items():
            # dynamic typing: robots:=r0 and robots:="[r0, r1]" both arrive, and are checked below
            descriptor = ParameterDescriptor(description=text, read_only=True, dynamic_typing=True)
            self.declare_parameter(name, default, descriptor)
        self.settings: NodeSettings = settings_from_parameters(
            {name: self.get_parameter(name).value for name in PARAMETERS}
        )
        self.add_on_set_parameters_callback(self._refuse_changes)
        self._setup_planning()
        self._new_dispatcher({r: (0.0, 0.0) for r in self.settings.robots}, None)  # checks options
        self._t0 = self._clock_s()
        self._tasks: dict[str, Task] = {}
        self._store: Store | None = None
        self._stored: StoredFleet | None = None
        self._saved_at = 0.0
        if self.settings.db:
            self._open_store(self.settings.db)
        self._routes: dict[str, RobotRoute] = {}
        self._stamps: dict[str, int] = {}
        self._positions: dict[str, Point] = {}
        self._waiting: list[Task] = []  # checked, not yet handed to the dispatcher
        self.dispatcher: Dispatcher | None = None
        self.num_plans = 0  # plans published, for tests and logs

        latched = latched_qos(1)
        self._plan_pubs = {
            r: self.create_publisher(Path, f"/{r}/plan", latched) for r in self.settings.robots
        }
        self._assign_pub = self.create_publisher(String, ASSIGNMENTS_TOPIC, latched)
        self._resp_pub = self.create_publisher(String, RESPONSES_TOPIC, latched_qos(100))
        requests = (reliable_qos(100), latched_qos(100))
        subscribe_any(self, String, REQUESTS_TOPIC, self._on_request, requests)
        for r in self.settings.robots:
            subscribe_any(
                self,
                PoseStamped,
                f"/{r}/pose",
                self._pose_handler(r),
                (best_effort_qos(10), latched_qos(1)),
            )
            subscribe_any(
                self,
                PoseWithCovarianceStamped,
                f"/{r}/amcl_pose",
                self._pose_handler(r),
                (best_effort_qos(10), latched_qos(1)),
            )
            subscribe_any(
                self,
                String,
                f"/{r}/status",
                self._status_handler(r),
                (reliable_qos(50),),  # volatile: an event from before the node started is stale
            )
        self._nav2 = self._setup_nav2()
        # requests that arrive together (one executor pass) are released together
        self.create_timer(
            RELEASE_PERIOD_S, self._release_waiting, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self._waiting_timer = self.create_timer(
            POSE_WAIT_REPORT_S, self._report_missing, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        st = self.settings
        self.get_logger().info(
            f"dispatching for {', '.join(st.robots)} (objective {st.objective}, "
            f"policy {st.policy}, map {st.map or 'none'}, "
            f"store {self._store.path if self._store else 'none'}); waiting for every robot's pose"
        )

    # --- set-up -------------------------------------------------------------------------
    def _store_spec(self) -> dict[str, Any]:
        st = self.settings
        return {
            "robots": list(st.robots),
            "robot_speed": st.robot_speed,
            "robot_skills": {r: list(s) for r, s in st.robot_skills.items()},
            "objective": st.objective,
            "policy": st.policy,
            "replan_budget": st.replan_budget,
            "map": st.map,
            "seed": st.seed,
        }

    def _open_store(self, path: str) -> None:
        """Open the store; take up the fleet of an earlier run (its tasks wait for the poses).

        Raises
        ------
        StoreError
            If the file is no intact store, another process holds it, or it
            holds a fleet of other robots.
        """
        self._store = Store.open(path)
        try:
            found = [f for f in self._store.fleets(STORE_KIND) if f.id == STORE_FLEET]
            if not found:
                return
            stored = found[0]
            robots = list(stored.spec.get("robots", []))
            if robots != list(self.settings.robots):
                raise StoreError(
                    f"store {self._store.path} holds the tasks of robots {', '.join(robots)}; "
                    f"this node dispatches for {', '.join(self.settings.robots)} "
                    "(give another --db)"
                )
            snap = stored.state["dispatcher"]
            # node time goes on from the stored run: the time since its start if the
            # clock says so (the system clock), else from where it stopped (a reset /clock)
            stored_t0, then = float(stored.state["t0"]), float(snap["time"])
            clock = self._clock_s()
            self._t0 = stored_t0 if clock - stored_t0 >= then else clock - then
            for entry in snap["tasks"]:
                self._tasks[entry["task"]["id"]] = Task(**entry["task"])
            self._stored = stored
        except BaseException:
            self._store.close()
            raise

    def destroy_node(self) -> None:
        """Destroy the node and let go of its store."""
        store = getattr(self, "_store", None)
        if store is not None:
            store.close()
        super().destroy_node()

    def _save(self) -> None:
        """Commit the dispatcher's state to the store (if any); answers wait for this."""
        if self._store is None or self.dispatcher is None:
            return
        self._store.save_fleet(
            STORE_FLEET,
            STORE_KIND,
            self._store_spec(),
            {"dispatcher": self.dispatcher.snapshot(), "t0": self._t0},
        )
        self._saved_at = time.monotonic()

    def _setup_planning(self) -> None:
        """The map's free space (geodesic costs and paths), or None for straight lines."""
        self._space: FreeSpace | None = None
        if self.settings.map:
            from mrta.maps import as_free_space, load_map

            self._space = as_free_space(load_map(self.settings.map))

    def _setup_nav2(self) -> dict[str, Any]:
        mode = self.settings.nav2
        if mode == "off" or (mode == "auto" and not nav2_available()):
            return {}
        if not nav2_available():
            raise InputError("nav2 is 'on' but nav2_msgs cannot be imported (install Nav2)")
        from mrta.ros.navigate import Nav2Link

        links = {r: self._nav2_link(Nav2Link, r) for r in self.settings.robots}
        self.get_logger().info("nav2_msgs found: robots are driven through NavigateThroughPoses")
        return links

    def _nav2_link(self, link: Any, robot: str) -> Any:
        """A Nav2 client of ``robot`` whose feedback becomes dispatcher events."""

        def on_stop(kind: str, task: str) -> None:
            self._on_stop(robot, kind, task)

        def on_pose(x: float, y: float) -> None:
            self._on_position(robot, (x, y))

        def on_abort(why: str) -> None:
            self._event(robot, f"failed ({why})", lambda d, t: d.fail(robot, t))

        return link(self, robot, on_stop=on_stop, on_pose=on_pose, on_abort=on_abort)

    def _refuse_changes(self, params: list[Parameter[Any]]) -> SetParametersResult:
        names = ", ".join(p.name for p in params if p.name in PARAMETERS)
        if names:
            return SetParametersResult(successful=False, reason=f"{names}: set at start-up only")
        return SetParametersResult(successful=True)

    # --- time ---------------------------------------------------------------------------
    def _clock_s(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    def now_s(self) -> float:
        """Dispatcher time: seconds of the node's clock since the node started."""
        return max(0.0, self._clock_s() - self._t0)

    # --- inputs -------------------------------------------------------------------------
    def _on_request(self, msg: Any) -> None:
        """Check a request; a good one waits for the next release (a burst is planned once)."""
        text = str(msg.data)
        tid = protocol.request_task_id(text)
        try:
            task = protocol.parse_task_request(text)
            if task.id in self._tasks:
                raise InputError(f"task {task.id!r} was requested already")
        except MrtaError as exc:
            self._respond(tid, str(exc))
            self.get_logger().warning(f"task request refused: {exc}")
            return
        task = replace(task, release=self.now_s())
        self._tasks[task.id] = task
        self._waiting.append(task)
        if self.dispatcher is None:
            self.get_logger().info(f"task {task.id} waits until every robot has a pose")

    def _release_waiting(self) -> None:
        """Hand the requests received since the last call to the dispatcher, all at once."""
        if self.dispatcher is None or not self._waiting:
            return
        batch, self._waiting = self._waiting, []
        try:
            update = self.dispatcher.release_many(batch, self.now_s())
        except Exception as exc:  # nothing was released: say so to every requester
            error = str(exc) if isinstance(exc, MrtaError) else f"internal error: {exc!r}"
            for task in batch:
                del self._tasks[task.id]
                self._respond(task.id, error)
            self.get_logger().error(f"release of {len(batch)} task(s) failed: {error}")
            return
        self._save()  # a task is answered only once it is stored
        rejected = dict(update.rejected)
        for task in batch:
            why = rejected.get(task.id)
            self._respond(task.id, None if why is None else f"task {task.id!r} rejected: {why}")
            if why is not None:
                self.get_logger().warning(f"task {task.id} rejected: {why}")
        self.get_logger().info(f"released {', '.join(t.id for t in batch)}")
        self._publish(update)

    def _pose_handler(self, robot: str) -> Callable[[Any], None]:
        def handle(msg: Any) -> None:
            try:
                xy = pose_point(msg, f"pose of robot {robot!r}")
            except InputError as exc:
                self.get_logger().warning(str(exc))
                return
            self._on_position(robot, xy)

        return handle

    def _on_position(self, robot: str, xy: Point) -> None:
        self._positions[robot] = xy
        if self.dispatcher is None:
            self._maybe_start()
            return
        self._event(robot, "position", lambda d, t: d.position(robot, xy, t), quiet=True)

    def _status_handler(self, robot: str) -> Callable[[Any], None]:
        def handle(msg: Any) -> None:
            try:
                ev = protocol.parse_status(str(msg.data), robot)
            except InputError as exc:
                self.get_logger().warning(f"ignored: {exc}")
                return
            if ev.position is not None:
                self._positions[robot] = ev.position
            if self.dispatcher is None:
                self.get_logger().warning(
                    f"ignored {ev.event} of {robot}: not every robot has reported a pose yet"
                )
                return
            if ev.event == "reached_pickup":
                self._on_stop(robot, "pickup", str(ev.task))
            elif ev.event == "delivered":
                self._on_stop(robot, "dropoff", str(ev.task))
            elif ev.event == "failed":
                self._event(robot, "failed", lambda d, t: d.fail(robot, t, ev.position))
            else:
                self._event(robot, "recovered", lambda d, t: d.recover(robot, t, ev.position))

        return handle

    def _on_stop(self, robot: str, kind: str, task: str) -> None:
        if kind == "pickup":
            self._event(
                robot, f"reached pickup of {task}", lambda d, t: d.reached_pickup(robot, task, t)
            )
        else:
            self._event(robot, f"delivered {task}", lambda d, t: d.delivered(robot, task, t))

    def _event(
        self,
        robot: str,
        what: str,
        call: Callable[[Dispatcher, float], Update],
        *,
        quiet: bool = False,
    ) -> None:
        """Feed one event to the dispatcher; log a refusal (the state is then unchanged)."""
        if self.dispatcher is None:
            return
        try:
            update = call(self.dispatcher, self.now_s())
        except MrtaError as exc:
            self.get_logger().warning(f"{robot}: {what} refused: {exc}")
            return
        if not quiet or time.monotonic() - self._saved_at >= POSITION_COMMIT_S:
            self._save()
        if not quiet:
            self.get_logger().info(f"{robot}: {what}")
        self._publish(update, changed=not quiet)

    def _report_missing(self) -> None:
        """Until the dispatcher starts, say now and then which robots it waits for."""
        if self.dispatcher is not None:
            self.destroy_timer(self._waiting_timer)
            return
        missing = [r for r in self.settings.robots if r not in self._positions]
        self.get_logger().warning(
            f"no pose yet from {', '.join(missing)} (/R/pose or /R/amcl_pose); "
            f"{len(self._waiting)} task request(s) wait"
        )

    # --- start-up once every robot is located -------------------------------------------
    def _maybe_start(self) -> None:
        missing = [r for r in self.settings.robots if r not in self._positions]
        if missing:
            return
        self.dispatcher = self._new_dispatcher(self._positions, self._space)
        self.get_logger().info("every robot has a pose: dispatching")
        if self._stored is None:
            self._publish(None)
        else:
            self._publish(self._take_up(self._stored))
            self._stored = None
        self._release_waiting()

    def _take_up(self, stored: StoredFleet) -> Update:
        """Restore the stored run on the new dispatcher, from where the robots are now."""
        assert self.dispatcher is not None
        d = self.dispatcher
        d.restore(stored.state["dispatcher"])
        now = max(self.now_s(), d.now)
        for r, xy in self._positions.items():
            d.position(r, xy, now)
        update = d.replan(now)  # re-announce every plan, from the robots' poses
        self._save()
        open_ = [
            t["id"] for t in d.state()["tasks"] if t["status"] in ("open", "assigned", "picked")
        ]
        where = "" if self._store is None else f" from store {self._store.path}"
        listed = f": {', '.join(open_)}" if open_ else ""
        self.get_logger().info(f"restored {len(open_)} open task(s){where}{listed}")
        return update

    def _new_dispatcher(self, starts: Mapping[str, Point], space: FreeSpace | None) -> Dispatcher:
        """A dispatcher for the robots at ``starts`` with the node's settings.

        Raises
        ------
        InputError
            If the objective, policy or re-plan budget is refused by the dispatcher.
        """
        st = self.settings
        robots = [
            Robot(r, starts[r], st.robot_speed, st.robot_skills.get(r, ())) for r in st.robots
        ]
        return Dispatcher(
            robots,
            objective=st.objective,
            policy=st.policy,
            replan_budget=st.replan_budget,
            costs=space,
            seed=st.seed,
        )

    # --- outputs ------------------------------------------------------------------------
    def _respond(self, task_id: str | None, error: str | None) -> None:
        self._resp_pub.publish(text_message(protocol.response_text(task_id, error)))

    def _publish(self, update: Update | None, *, changed: bool = True) -> None:
        """Publish the robots' paths whose route changed, and the assignments.

        ``update`` is the dispatcher's answer to the event (``None`` at start-up).
        """
        if self.dispatcher is None or (update is not None and not (changed or update.replanned)):
            return
        state = self.dispatcher.state()
        routes = robot_routes(
            state, self.dispatcher.task, self.dispatcher.schedule, self._space, self._routes
        )
        now_ns = int(self.get_clock().now().nanoseconds)
        for r, route in routes.items():
            old = self._routes.get(r)
            if old is not None and old.stops == route.stops:
                continue  # the robot keeps its path
            if route.warning:
                self.get_logger().warning(route.warning)
            stamp = max(now_ns, self._stamps.get(r, -1) + 1)
            self._stamps[r] = stamp
            msg = path_message(
                route.points if route.stops else [], self.settings.frame_id, stamp_of(stamp)
            )
            self._plan_pubs[r].publish(msg)
            self.num_plans += 1
            if r in self._nav2:
                self._drive(r, msg, route)
        self._routes = routes
        self._assign_pub.publish(json_message(self._assignments(update, state)))

    def _drive(self, robot: str, msg: Any, route: RobotRoute) -> None:
        """Send ``robot``'s new path to its Nav2 (or cancel its goal when it has no work)."""
        link = self._nav2[robot]
        if not route.stops:
            link.cancel()
        elif not link.send(msg, route.stop_map()):
            self.get_logger().warning(
                f"{robot}: no Nav2 action server /{robot}/navigate_through_poses; "
                f"/{robot}/plan is the hand-off"
            )

    def _assignments(self, update: Update | None, state: Mapping[str, Any]) -> dict[str, Any]:
        robots = []
        for r in self.settings.robots:
            route = self._routes[r]
            entry = route.to_dict()
            entry["path_stamp_ns"] = self._stamps.get(r)
            robots.append(entry)
        return {
            "time_s": round(self.now_s(), 3),
            "replanned": bool(update is not None and update.replanned),
            "latency_s": round(float(update.latency_s), 4) if update is not None else 0.0,
            "reassigned": list(update.reassigned) if update is not None else [],
            "robots": robots,
            "tasks": state.get("tasks", []),
            "metrics": state.get("metrics", {}),
        }
