"""``mrta ros demo``: the whole loop over ROS 2, in processes that talk only through DDS.

It starts, like a launch file, the dispatcher node (``mrta ros run``) and
one ``mrta ros fake-robot`` per robot of the paper's scenario (3 TurtleBot3s
at (0, 0), (5, 0), (0, 4)), all on simulated time that it publishes on
``/clock`` (``--time-scale`` times faster than the wall clock). Once every
robot has a pose it sends the scenario's tasks one by one on
``/mrta/task_requests``, ``interval`` simulated seconds apart, and watches
``/mrta/assignments`` until the dispatcher reports every task delivered.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from mrta.errors import InputError
from mrta.problem import Problem
from mrta.ros.runtime import (
    ASSIGNMENTS_READER_DEPTH,
    child_environment,
    init_context,
    latched_qos,
    parent_gone,
    shutdown_context,
)


@dataclass(frozen=True)
class FailSpec:
    """Robot ``robot`` fails at ``at_s`` simulated seconds and recovers at ``recover_s``."""

    robot: str
    at_s: float
    recover_s: float | None = None


def parse_fail(text: str) -> FailSpec:
    """``'r1@40'`` or ``'r1@40:120'`` as a :class:`FailSpec`.

    Examples
    --------
    >>> parse_fail("r1@40:120")
    FailSpec(robot='r1', at_s=40.0, recover_s=120.0)
    """
    robot, sep, times = text.partition("@")
    at, _, back = times.partition(":")
    try:
        spec = FailSpec(robot, float(at), float(back) if back else None)
    except ValueError:
        spec = None
    if not sep or not robot or spec is None or not (math.isfinite(spec.at_s) and spec.at_s >= 0):
        raise InputError(f"--fail: expected ROBOT@SECONDS or ROBOT@SECONDS:RECOVER, got {text!r}")
    if spec.recover_s is not None and not (
        math.isfinite(spec.recover_s) and spec.recover_s > spec.at_s
    ):
        raise InputError(f"--fail {text}: the recovery must come after the failure")
    return spec


@dataclass
class DemoResult:
    """What the demo saw: the last state of every task, and when it ended."""

    tasks: dict[str, dict[str, Any]] = field(default_factory=dict)
    refused: list[str] = field(default_factory=list)
    stopped: list[str] = field(default_factory=list)  # nodes that ended before the demo
    interrupted: bool = False  # Ctrl-C or SIGTERM
    sim_s: float = 0.0
    wall_s: float = 0.0
    startup_s: float | None = None  # wall seconds until the dispatcher had every robot's pose
    #: Task id -> the robots that reported it delivered (more than one: a duplicate).
    deliverers: dict[str, set[str]] = field(default_factory=dict)

    @property
    def duplicates(self) -> list[str]:
        """Tasks reported delivered by more than one robot."""
        return sorted(t for t, who in self.deliverers.items() if len(who) > 1)

    @property
    def delivered(self) -> list[str]:
        """Ids of the delivered tasks."""
        return [t for t, d in self.tasks.items() if d.get("status") == "delivered"]

    @property
    def settled(self) -> list[str]:
        """Ids of the tasks that are delivered or that the dispatcher rejected."""
        return [t for t, d in self.tasks.items() if d.get("status") in ("delivered", "rejected")]


def _stop(children: Sequence[subprocess.Popen[bytes]], grace_s: float = 5.0) -> None:
    for p in children:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    end = time.monotonic() + grace_s
    for p in children:
        try:
            p.wait(timeout=max(0.1, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_demo(
    problem: Problem,
    *,
    interval_s: float = 5.0,
    time_scale: float = 20.0,
    map_spec: str | None = None,
    node_options: Sequence[str] = (),
    fail: FailSpec | None = None,
    timeout_s: float = 300.0,
    domain_id: int | None = None,
    verbose: bool = False,
    report: Callable[[str], None] = print,
    decentral: bool = False,
) -> DemoResult:
    """Run the loop for ``problem``'s robots and tasks; return what was delivered.

    ``node_options`` are extra ``mrta ros run`` options (objective, policy, ...);
    every process uses ``domain_id`` (default: ``ROS_DOMAIN_ID`` of the environment).
    With ``decentral`` there is no dispatcher node: one ``mrta ros agent`` per
    robot (``node_options`` go to each) allocates the tasks by CBBA.

    Raises
    ------
    InputError
        If ``fail`` names a robot the problem lacks.
    """
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from mrta.ros.convert import json_message

    ids = [r.id for r in problem.robots]
    if fail is not None and fail.robot not in ids:
        raise InputError(f"--fail: no robot {fail.robot!r} (robots: {', '.join(ids)})")
    log_level = [] if verbose else ["--ros-args", "--log-level", "warn"]
    cmd = [sys.executable, "-m", "mrta.ros"]
    if decentral:
        commands = []
        names = []
        for r in problem.robots:
            agent_cmd = [*cmd, "agent", "--robot", r.id, "--robots", ",".join(ids)]
            agent_cmd += ["--speed", str(r.speed), "--use-sim-time", *node_options]
            commands.append(agent_cmd + log_level)
            names.append(f"agent {r.id}")
    else:
        node_cmd = [*cmd, "run", "--robots", ",".join(ids), "--use-sim-time", *node_options]
        if map_spec:
            node_cmd += ["--map", map_spec]
        commands = [node_cmd + log_level]
        names = ["dispatcher"]
    names += [f"fake-robot {r}" for r in ids]
    for r in problem.robots:
        robot_cmd = [*cmd, "fake-robot", r.id, "--start", f"{r.start[0]},{r.start[1]}"]
        robot_cmd += ["--speed", str(r.speed), "--use-sim-time"]
        if fail is not None and fail.robot == r.id:
            robot_cmd += ["--fail-at", str(fail.at_s)]
            if fail.recover_s is not None:
                robot_cmd += ["--recover-at", str(fail.recover_s)]
        commands.append(robot_cmd + log_level)

    result = DemoResult()
    context = init_context(domain_id=domain_id, ros_signals=False)

    def on_signal(_signum: int, _frame: Any) -> None:
        result.interrupted = True  # the loop ends, and the children are stopped

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = Node("mrta_demo", context=context)
    clock_pub = node.create_publisher(Clock, "/clock", 10)
    requests = node.create_publisher(String, "/mrta/task_requests", latched_qos(100))
    ready = [False]

    heard: set[str] = set()

    def on_assignments(msg: Any) -> None:
        data = json.loads(msg.data)
        heard.update(str(e.get("id")) for e in data.get("robots", []) if isinstance(e, dict))
        # without a dispatcher, time starts once every robot's agent is up
        ready[0] = ready[0] or not decentral or set(ids) <= heard
        for t in data.get("tasks", []):
            result.tasks[str(t["id"])] = t
            if t.get("status") == "delivered" and t.get("robot"):
                result.deliverers.setdefault(str(t["id"]), set()).add(str(t["robot"]))

    def on_response(msg: Any) -> None:
        data = json.loads(msg.data)
        if not data.get("accepted"):
            result.refused.append(f"{data.get('task_id')}: {data.get('error')}")

    node.create_subscription(
        String, "/mrta/assignments", on_assignments, latched_qos(ASSIGNMENTS_READER_DEPTH)
    )
    node.create_subscription(String, "/mrta/task_responses", on_response, latched_qos(100))
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    env = child_environment(domain_id)
    children: list[subprocess.Popen[bytes]] = []
    sim_ns = 0
    start = last = time.monotonic()
    try:
        children = [subprocess.Popen(c, env=env) for c in commands]
        sent = 0
        first_s: float | None = None
        tasks = list(problem.tasks)
        while time.monotonic() - start < timeout_s and not result.interrupted:
            now = time.monotonic()
            if ready[0]:  # simulated time starts once every robot is located
                sim_ns += int((now - last) * time_scale * 1e9)
                if result.startup_s is None:
                    result.startup_s = now - start
            last = now
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(sim_ns, 1_000_000_000)
            clock_pub.publish(clock)
            sim_s = sim_ns * 1e-9
            if ready[0] and sent < len(tasks):
                first_s = sim_s if first_s is None else first_s
                if sim_s >= first_s + sent * interval_s:
                    t = tasks[sent]
                    request = {
                        "task_id": t.id,
                        "pickup": list(t.pickup),
                        "dropoff": list(t.dropoff),
                    }
                    requests.publish(json_message(request))
                    report(f"[{sim_s:7.1f} s] request {t.id}: {t.pickup} -> {t.dropoff}")
                    sys.stdout.flush()  # progress shows as it happens, even through a pipe
                    sent += 1
            if sent == len(tasks) and {t.id for t in tasks} <= set(result.settled):
                break
            ended = [p.poll() is not None for p in children]
            if any(ended):
                result.stopped = [n for n, e in zip(names, ended, strict=True) if e]
                break
            executor.spin_once(timeout_sec=0.02)
            if parent_gone():  # whoever started the demo is gone: stop the children too
                result.interrupted = True
        result.sim_s, result.wall_s = sim_ns * 1e-9, time.monotonic() - start
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        _stop(children)
        executor.shutdown()  # before the context goes: rclpy's own __del__ would complain
        node.destroy_node()
        shutdown_context(context)
    return result


def delivery_table(result: DemoResult) -> list[str]:
    """Lines of the demo's report: one per task, then a summary."""
    lines = [f"{'task':<6} {'robot':<6} {'released':>9} {'picked':>8} {'delivered':>9} {'took':>7}"]
    took = []

    def fmt(v: float | None, w: int) -> str:
        return f"{v:{w}.1f}" if v is not None else f"{'-':>{w}}"

    order = sorted(result.tasks.items(), key=lambda kv: (kv[1].get("release_s") or 0, kv[0]))
    for tid, t in order:
        rel, pick, drop = t.get("release_s"), t.get("pickup_s"), t.get("dropoff_s")
        delivered = t.get("status") == "delivered" and rel is not None and drop is not None
        took_s = drop - rel if delivered and drop is not None and rel is not None else None
        if took_s is not None:
            took.append(took_s)
        lines.append(
            f"{tid:<6} {t.get('robot') or '-':<6} {fmt(rel, 9)} {fmt(pick, 8)} "
            f"{fmt(drop if delivered else None, 9)} {fmt(took_s, 7)}"
        )
    if took:
        lines.append(
            f"delivered {len(took)}/{len(result.tasks)} tasks; delivery time mean "
            f"{sum(took) / len(took):.1f} s, max {max(took):.1f} s (simulated seconds); "
            f"{result.sim_s:.0f} simulated s in "
            f"{result.wall_s - (result.startup_s or 0):.1f} wall s "
            f"after a start-up of {result.startup_s or 0:.1f} s"
        )
    return lines
