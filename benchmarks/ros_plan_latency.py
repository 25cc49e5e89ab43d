"""Time from task requests to plans over ROS 2: ``mrta ros run`` in its own process.

Each run starts ``python -m mrta.ros run --robots r0,r1,r2`` (default
``replan`` policy, 0.2 s re-plan budget), publishes the three robots' poses
from this process, waits until the node dispatches, then publishes the 5 (or
``--tasks``) task requests of a paper scenario at once and measures the wall
time until every robot that got work has received a ``nav_msgs/Path`` on
``/R/plan`` through all its pickups and drop-offs, as listed in the latest
``/mrta/assignments``.

Usage::

    python benchmarks/ros_plan_latency.py                 # 5 runs, 5 tasks
    python benchmarks/ros_plan_latency.py --runs 3 --tasks 10 --map default

Prints one row per run and the median. Needs the ``mrta[ros]`` extra.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from typing import Any

from mrta.generate import paper_scenario
from mrta.maps import load_map
from mrta.ros.runtime import (
    child_environment,
    init_context,
    latched_qos,
    reliable_qos,
    shutdown_context,
    spin_until,
)


def one_run(num_tasks: int, seed: int, map_spec: str | None, domain: int) -> tuple[float, int]:
    """Seconds from the requests to the last matching path, and the robots used."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from mrta.ros.convert import path_points, pose_stamped

    problem = paper_scenario(num_tasks, seed, load_map(map_spec) if map_spec else None)
    robots = {r.id: r.start for r in problem.robots}
    tasks = {t.id: t for t in problem.tasks}
    cmd = [sys.executable, "-m", "mrta.ros", "run", "--robots", ",".join(robots)]
    cmd += ["--map", map_spec] if map_spec else []
    proc = subprocess.Popen(
        [*cmd, "--ros-args", "--log-level", "warn"], env=child_environment(domain)
    )
    context = init_context(domain_id=domain)
    node = Node("mrta_latency_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    plans: dict[str, list[Any]] = {r: [] for r in robots}
    assignments: list[dict[str, Any]] = []
    for r in robots:
        node.create_subscription(Path, f"/{r}/plan", plans[r].append, latched_qos(1))
    node.create_subscription(
        String,
        "/mrta/assignments",
        lambda m: assignments.append(json.loads(m.data)),
        latched_qos(1),
    )
    poses = {r: node.create_publisher(PoseStamped, f"/{r}/pose", reliable_qos()) for r in robots}
    requests = node.create_publisher(String, "/mrta/task_requests", latched_qos(100))
    try:
        deadline = time.monotonic() + 120
        while not assignments and time.monotonic() < deadline:
            for r, xy in robots.items():
                poses[r].publish(pose_stamped(*xy, 0.0, "map", node.get_clock().now().to_msg()))
            spin_until(executor, lambda: bool(assignments), 0.5)
        if not assignments:
            raise RuntimeError("the node did not start dispatching within 120 s")
        sent = time.monotonic()
        for t in tasks.values():
            request = {"task_id": t.id, "pickup": list(t.pickup), "dropoff": list(t.dropoff)}
            requests.publish(String(data=json.dumps(request)))

        def done() -> bool:
            routes = {e["id"]: e["route"] for e in assignments[-1]["robots"]}
            if {t for r in routes.values() for t in r} != set(tasks):
                return False
            for r, tids in routes.items():
                if not tids:
                    continue
                if not plans[r]:
                    return False
                stops = [
                    p
                    for p in path_points(plans[r][-1])
                    if any(
                        math.dist(p, q) < 1e-6
                        for t in tasks.values()
                        for q in (t.pickup, t.dropoff)
                    )
                ]
                want = [q for tid in tids for q in (tasks[tid].pickup, tasks[tid].dropoff)]
                if len(stops) != len(want) or any(
                    math.dist(a, b) > 1e-6 for a, b in zip(stops, want, strict=True)
                ):
                    return False
            return True

        if not spin_until(executor, done, 60.0, step_s=0.005):
            raise RuntimeError("no complete set of paths within 60 s")
        used = sum(1 for e in assignments[-1]["robots"] if e["route"])
        return time.monotonic() - sent, used
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        node.destroy_node()
        shutdown_context(context)


def main() -> None:
    """Print the latency of each run and the median."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--map", default=None, help="'default' or a map YAML")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "42")))
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"{'run':>3} {'seed':>4} {'robots used':>11} {'requests -> paths (s)':>22}")
    times = []
    for k in range(args.runs):
        latency, used = one_run(args.tasks, k, args.map, args.domain_id)
        times.append(latency)
        print(f"{k:>3} {k:>4} {used:>11} {latency:>22.3f}")
    print(
        f"median {statistics.median(times):.3f} s, max {max(times):.3f} s over {args.runs} runs "
        f"({args.tasks} tasks, map {args.map or 'none'})"
    )


if __name__ == "__main__":
    main()
