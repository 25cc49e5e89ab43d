"""Getting ROS 2 up: importing rclpy, one context per run, QoS, spinning with a deadline.

The ``mrta[ros]`` extra installs rclpy and the Fast DDS middleware as PyPI
wheels (the Kilted line). Those wheels need their shared libraries on
``LD_LIBRARY_PATH``; their ``ros-wheels-bootstrapper`` sets it and re-starts
the interpreter once when Python starts, so nothing has to be sourced.
:func:`require_ros` turns a missing or broken install into one line; a
sourced ROS 2 distribution (``/opt/ros/...``) works the same way.
"""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mrta.errors import MrtaError

#: ROS 2 middleware the ``mrta[ros]`` wheels provide (the ROS 2 default).
DEFAULT_RMW = "rmw_fastrtps_cpp"
#: Sequence numbers remembered per publisher to pass a message on once.
_SEEN_PER_PUBLISHER = 4096


class RosUnavailableError(MrtaError):
    """rclpy or a message package cannot be imported, or the middleware does not start."""


def require_ros() -> None:
    """Import rclpy and the message packages the nodes use, or raise one line saying why.

    Raises
    ------
    RosUnavailableError
        If a package is missing or its libraries do not load.
    """
    for module in ("rclpy", "std_msgs.msg", "geometry_msgs.msg", "nav_msgs.msg"):
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise RosUnavailableError(
                f"ROS 2 is not available ({module}: {exc}); install it with "
                "pip install 'mrta[ros]' or source a ROS 2 setup.bash"
            ) from None


def nav2_available() -> bool:
    """True if ``nav2_msgs`` (part of a full ROS 2 + Nav2 install) can be imported."""
    try:
        importlib.import_module("nav2_msgs.action")
    except ImportError:
        return False
    return True


def child_environment(domain_id: int | None = None) -> dict[str, str]:
    """The environment for a child ``python -m mrta.ros`` process.

    A copy of this one, on ``domain_id`` if given, with the folder that holds
    this ``mrta`` first on ``PYTHONPATH`` so the child runs the same code, and
    this process's id in ``MRTA_PARENT_PID`` (see :func:`parent_gone`).
    """
    env = dict(os.environ)
    env[PARENT_PID_VARIABLE] = str(os.getpid())
    root = str(Path(__file__).resolve().parents[2])  # src/mrta/ros/runtime.py -> src
    env["PYTHONPATH"] = os.pathsep.join(
        [root, *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]]
    )
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


#: Environment variable naming the process that started this one (``child_environment``).
PARENT_PID_VARIABLE = "MRTA_PARENT_PID"


def parent_gone() -> bool:
    """True if this process was started by :func:`child_environment`'s caller, now gone.

    A child whose parent was killed (a test's timeout, ``kill -9`` of ``mrta ros
    demo``) is re-parented; without this check it would spin for ever, holding
    the parent's output pipes open (a reader of them then waits for ever too).
    """
    value = os.environ.get(PARENT_PID_VARIABLE, "")
    return value.isdigit() and os.getppid() != int(value)


def init_context(
    args: Sequence[str] | None = None,
    domain_id: int | None = None,
    *,
    ros_signals: bool = True,
) -> Any:
    """A fresh, initialised :class:`rclpy.Context` (``args`` may carry ``--ros-args``).

    With ``ros_signals=False`` rclpy installs no SIGINT/SIGTERM handlers: the
    caller stops its own loop (see :func:`mrta.ros.app.spin_node`), so the
    context is never shut down under a callback that is taking a message.

    Raises
    ------
    RosUnavailableError
        If the middleware does not start (e.g. ``RMW_IMPLEMENTATION`` names
        one that is not installed).
    """
    require_ros()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    options = SignalHandlerOptions.ALL if ros_signals else SignalHandlerOptions.NO
    try:
        rclpy.init(
            args=list(args) if args is not None else None,
            context=context,
            domain_id=domain_id,
            signal_handler_options=options,
        )
    except Exception as exc:  # rclpy raises RCLError / RuntimeError with multi-line text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        rmw = os.environ.get("RMW_IMPLEMENTATION", DEFAULT_RMW)
        raise RosUnavailableError(f"ROS 2 did not start (middleware {rmw}): {first}") from None
    return context


def shutdown_context(context: Any) -> None:
    """Shut ``context`` down if it still runs (idempotent)."""
    if context.ok():
        context.try_shutdown()


#: History of a reader of ``/mrta/assignments``. Without a dispatcher node each robot's
#: agent writes that topic, and a reader that keeps only the last sample of the topic
#: (depth 1: one history for all writers) loses one agent's entry whenever another's
#: arrives before the callback ran, which under load left a robot waiting for the
#: stops of its path for ever (and the demo waiting for a delivery).
ASSIGNMENTS_READER_DEPTH = 100


def latched_qos(depth: int = 1) -> Any:
    """Reliable, transient-local QoS: a late subscriber still gets the last ``depth`` messages."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def reliable_qos(depth: int = 10) -> Any:
    """Reliable, volatile QoS (the ROS 2 default profile)."""
    from rclpy.qos import QoSProfile

    return QoSProfile(depth=depth)


def best_effort_qos(depth: int = 10) -> Any:
    """Best-effort, volatile QoS: matches every publisher (sensor-style streams)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


def subscribe_any(
    node: Any,
    msg_type: Any,
    topic: str,
    callback: Callable[[Any], None],
    profiles: Sequence[Any],
) -> list[Any]:
    """Subscribe ``topic`` once per QoS profile and hand each message to ``callback`` once.

    Publishers differ (AMCL latches its pose, a script publishes volatile,
    Open-RMF latches requests); one subscription per profile matches each of
    them, and a message that arrives over two of them (same publisher, same
    sequence number) is passed on once only.
    """
    from rclpy.event_handler import SubscriptionEventCallbacks

    seen: dict[bytes, set[int]] = {}

    def deliver(msg: Any, info: Any) -> None:
        gid = info.get("publisher_gid") if isinstance(info, dict) else None
        seq = info.get("publication_sequence_number") if isinstance(info, dict) else None
        if gid is not None and seq is not None and len(profiles) > 1:
            done = seen.setdefault(bytes(gid.get("data", b"")), set())
            if seq in done:
                return
            done.add(seq)
            if len(done) > _SEEN_PER_PUBLISHER:  # the oldest can no longer come twice
                done.discard(min(done))
        callback(msg)

    # a profile that does not match some publisher is expected here: keep the log quiet
    quiet = SubscriptionEventCallbacks(incompatible_qos=lambda _e: None)
    return [
        node.create_subscription(msg_type, topic, deliver, qos, event_callbacks=quiet)
        for qos in profiles
    ]


def spin_until(
    executor: Any, done: Callable[[], bool], timeout_s: float, step_s: float = 0.05
) -> bool:
    """Spin ``executor`` until ``done()`` or ``timeout_s`` wall seconds; return ``done()``."""
    deadline = time.monotonic() + timeout_s
    while not done():
        left = deadline - time.monotonic()
        if left <= 0:
            return done()
        executor.spin_once(timeout_sec=min(step_s, left))
    return True
