"""Running one node until it is stopped: signals, durations, clean-up, and what reaches the node."""

from __future__ import annotations

import os
import signal
from typing import Any

import pytest
from ros_helpers import ros_or_skip

ros_or_skip()

from rclpy._rclpy_pybind11 import InvalidHandle  # noqa: E402
from rclpy.node import Node  # noqa: E402

import mrta.ros.app as app  # noqa: E402
from mrta.errors import InputError  # noqa: E402


@pytest.fixture
def contexts(monkeypatch: pytest.MonkeyPatch, ros_domain: int) -> list[Any]:
    """Every context spin_node makes, on this run's domain (set in the environment)."""
    made: list[Any] = []
    real = app.init_context

    def init(*args: Any, **kwargs: Any) -> Any:
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(app, "init_context", init)
    return made


def _handlers() -> dict[int, Any]:
    return {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}


def test_sigterm_stops_the_node_within_one_step(contexts: list[Any]) -> None:
    """SIGTERM from a callback ends the loop after it; handlers, node and context are cleaned up."""
    before = _handlers()
    ticks: list[int] = []
    nodes: list[Node] = []

    def make(context: Any) -> Node:
        node = Node("mrta_test_app", context=context)

        def tick() -> None:
            ticks.append(1)
            os.kill(os.getpid(), signal.SIGTERM)

        node.create_timer(0.01, tick)
        nodes.append(node)
        return node

    assert app.spin_node(make, duration_s=60.0) == 0
    assert len(ticks) == 1
    assert _handlers() == before
    assert not contexts[0].ok()
    with pytest.raises(InvalidHandle):  # the node was destroyed
        nodes[0].get_name()


def test_the_duration_ends_the_spin(contexts: list[Any]) -> None:
    """Without a signal the node spins its timer until the duration is over, then returns 0."""
    ticks: list[int] = []

    def make(context: Any) -> Node:
        node = Node("mrta_test_app", context=context)
        node.create_timer(0.01, lambda: ticks.append(1))
        return node

    assert app.spin_node(make, duration_s=0.1) == 0
    assert ticks and not contexts[0].ok()


def test_a_refused_node_leaves_nothing_running(contexts: list[Any]) -> None:
    """A node that refuses its options raises; the signal handlers and the context are restored."""
    before = _handlers()
    with pytest.raises(InputError, match="fail_at must be a time >= 0"):
        app.run_fake_robot("r0", (0.0, 0.0), fail_at=-1.0, duration_s=5.0)
    assert _handlers() == before and not contexts[0].ok()


def test_run_dispatcher_hands_options_and_ros_args_to_the_node(
    contexts: list[Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Overrides win over --ros-args -p; other --ros-args parameters and sim time reach the node."""
    import mrta.ros.node as node_module

    seen: list[Any] = []

    class Recording(node_module.DispatcherNode):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            seen.append((self.settings, self.get_parameter("use_sim_time").value))

    monkeypatch.setattr(node_module, "DispatcherNode", Recording)
    code = app.run_dispatcher(
        {"robots": ["a", "b"], "objective": "distance"},
        use_sim_time=True,
        ros_args=["-p", "objective:=makespan", "-p", "policy:=batch"],
        duration_s=0.01,
    )
    assert code == 0 and len(seen) == 1
    settings, sim_time = seen[0]
    assert settings.robots == ("a", "b") and sim_time is True
    assert (settings.objective, settings.policy) == ("distance", "batch")


def test_run_fake_robot_hands_its_options_to_the_robot(
    contexts: list[Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Robot id, start and options arrive at the FakeRobot unchanged."""
    import mrta.ros.fake_robot as fake_module

    seen: list[tuple[Any, ...]] = []

    class Recording(fake_module.FakeRobot):
        def __init__(self, robot: str, start: Any, **kwargs: Any) -> None:
            super().__init__(robot, start, **kwargs)
            seen.append((robot, start, kwargs))

    monkeypatch.setattr(fake_module, "FakeRobot", Recording)
    code = app.run_fake_robot(
        "tb3", (1.0, 2.0), speed=0.5, fail_at=3.0, recover_at=4.0, rate_hz=5.0, duration_s=0.01
    )
    assert code == 0 and len(seen) == 1
    robot, start, kwargs = seen[0]
    assert (robot, start) == ("tb3", (1.0, 2.0))
    assert kwargs["context"] is contexts[0]
    del kwargs["context"]
    assert kwargs == {"speed": 0.5, "fail_at": 3.0, "recover_at": 4.0, "rate_hz": 5.0}
