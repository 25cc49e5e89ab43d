"""``mrta vda5050 demo``: a Mosquitto, one fake AGV process per robot, and the master.

The AGVs are separate processes (``mrta vda5050 fake-agv``) that share
nothing with the master but MQTT messages, as real vehicles would.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from mrta.dispatch.scenario import DynamicInstance
from mrta.problem import Point, Problem

if TYPE_CHECKING:
    from mrta.dispatch.run import RunResult


def demo_instance(
    num_robots: int, num_tasks: int, seed: int, speed_mps: float, interval_s: float
) -> DynamicInstance:
    """The paper's scenario (3 robots) or a random one in 10 x 15 m, tasks ``interval_s`` apart.

    Examples
    --------
    >>> inst = demo_instance(3, 4, 0, 2.0, 1.5)
    >>> [r.start for r in inst.problem.robots], [t.release for t in inst.problem.tasks]
    ([(0.0, 0.0), (5.0, 0.0), (0.0, 4.0)], [0.0, 1.5, 3.0, 4.5])
    """
    from mrta.generate import paper_scenario, random_scenario

    if num_robots == 3:
        problem = paper_scenario(num_tasks, seed)
    else:
        problem = random_scenario(num_robots, num_tasks, 10.0, 15.0, seed)
    robots = tuple(replace(r, speed=speed_mps) for r in problem.robots)
    tasks = tuple(replace(t, release=k * interval_s) for k, t in enumerate(problem.tasks))
    return DynamicInstance(Problem(robots, tasks, f"vda5050-demo-{problem.name}"))


def fake_agv_command(
    broker_url: str,
    manufacturer: str,
    serial: str,
    start: Point,
    *,
    speed_mps: float,
    action_s: float,
    interface: str = "uagv",
) -> list[str]:
    """The ``mrta vda5050 fake-agv`` command line of one vehicle."""
    return [
        sys.executable,
        "-m",
        "mrta",
        "vda5050",
        "fake-agv",
        "--broker",
        broker_url,
        "--manufacturer",
        manufacturer,
        "--serial",
        serial,
        f"--start={start[0]:.6g},{start[1]:.6g}",
        "--speed",
        f"{speed_mps:g}",
        "--action-time",
        f"{action_s:g}",
        "--interface",
        interface,
    ]


def child_environment() -> dict[str, str]:
    """The environment of a child process that imports the same ``mrta`` as this one."""
    env = dict(os.environ)
    here = str(Path(__file__).resolve().parents[2])  # src/mrta/vda5050/demo.py -> src
    env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH", "")) if p)
    return env


def spawn_fake_agv(command: list[str], *, quiet: bool = True) -> subprocess.Popen[bytes]:
    """Start a fake AGV process (its own session, stopped by :func:`stop_process`)."""
    return subprocess.Popen(
        command,
        env=child_environment(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL if quiet else None,
        start_new_session=True,
    )


def stop_process(p: subprocess.Popen[bytes], grace_s: float = 5.0) -> None:
    """SIGTERM (a graceful OFFLINE), then SIGKILL after ``grace_s``; by PID."""
    if p.poll() is None:
        os.kill(p.pid, signal.SIGTERM)
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()


def run_demo(
    instance: DynamicInstance,
    *,
    broker_url: str | None = None,
    manufacturer: str = "mrta",
    speed_mps: float = 2.0,
    action_s: float = 0.5,
    objective: str = "delivery",
    policy: str = "replan",
    timeout_s: float = 300.0,
    should_stop: Callable[[], bool] | None = None,
    wait_s: float = 60.0,
) -> RunResult:
    """Run the master with one fake AGV process per robot until every task is delivered.

    Raises
    ------
    MrtaError
        If no broker is given and Mosquitto cannot be started, or the broker
        cannot be reached.
    """
    from tqdm import tqdm

    from mrta.vda5050.broker import Mosquitto
    from mrta.vda5050.master import Master

    broker = None
    if broker_url is None:
        broker = Mosquitto().start()
        broker_url = broker.url
    children = []
    total = instance.problem.num_tasks
    bar = tqdm(total=total, desc="vda5050 demo", unit="task", file=sys.stderr, leave=False)

    def progress(t: float, settled: int, num: int) -> None:
        if settled != bar.n:
            bar.n = settled
            bar.refresh()

    def log(text: str) -> None:  # above the progress bar
        bar.write(f"{time.strftime('%H:%M:%S')} {text}", file=sys.stderr)

    try:
        master = Master(
            instance,
            broker_url,
            manufacturer=manufacturer,
            objective=objective,
            policy=policy,
            wait_s=wait_s,
            log=log,
        )
        print(
            f"mrta vda5050 demo: broker {broker_url}, {instance.problem.num_robots} fake AGVs "
            f"({speed_mps:g} m/s), {total} tasks",
            file=sys.stderr,
        )
        for robot in instance.problem.robots:
            cmd = fake_agv_command(
                broker_url,
                manufacturer,
                robot.id,
                robot.start,
                speed_mps=speed_mps,
                action_s=action_s,
            )
            children.append(spawn_fake_agv(cmd))
        return master.run(
            until_done=True, duration_s=timeout_s, should_stop=should_stop, on_progress=progress
        )
    finally:
        bar.close()
        for p in children:
            stop_process(p)
        if broker is not None:
            broker.stop()
