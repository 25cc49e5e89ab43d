"""Running one node until it is stopped: ``mrta ros run`` and ``mrta ros fake-robot``."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from mrta.ros.runtime import init_context, parent_gone, shutdown_context


def spin_node(
    make: Callable[[Any], Any], ros_args: Sequence[str] = (), duration_s: float | None = None
) -> int:
    """Create a node with ``make(context)`` and spin it until Ctrl-C, SIGTERM or ``duration_s``.

    Returns 0 (a stop on request is the normal end of a node).
    """
    from rclpy.executors import SingleThreadedExecutor

    context = init_context(
        ["mrta", "--ros-args", *ros_args] if ros_args else None, ros_signals=False
    )
    node = None
    executor = None
    stop = [False]

    def on_signal(_signum: int, _frame: Any) -> None:
        stop[0] = True  # the loop ends within one spin step; then the node is destroyed

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        node = make(context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        end = None if duration_s is None else time.monotonic() + duration_s
        while context.ok() and not stop[0] and (end is None or time.monotonic() < end):
            executor.spin_once(timeout_sec=0.1)
            if parent_gone():  # the process that started this one is gone: so is its purpose
                break
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if executor is not None:
            executor.shutdown()  # before the context goes: rclpy's own __del__ would complain
        if node is not None:
            node.destroy_node()
        shutdown_context(context)
    return 0


def run_dispatcher(
    overrides: Mapping[str, Any],
    *,
    use_sim_time: bool = False,
    ros_args: Sequence[str] = (),
    duration_s: float | None = None,
) -> int:
    """``mrta ros run``: the dispatcher node with ``overrides`` over its parameters."""
    from mrta.ros.node import DispatcherNode

    return spin_node(
        lambda ctx: DispatcherNode(overrides, use_sim_time=use_sim_time, context=ctx),
        ros_args,
        duration_s,
    )


def run_fake_robot(
    robot: str,
    start: tuple[float, float],
    *,
    ros_args: Sequence[str] = (),
    duration_s: float | None = None,
    **options: Any,
) -> int:
    """``mrta ros fake-robot``: one stand-in robot (see :class:`~mrta.ros.fake_robot.FakeRobot`)."""
    from mrta.ros.fake_robot import FakeRobot

    return spin_node(
        lambda ctx: FakeRobot(robot, start, context=ctx, **options), ros_args, duration_s
    )
