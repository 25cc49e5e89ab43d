"""Getting ROS 2 up: import checks, child environments, contexts, QoS and spinning."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from ros_helpers import Ros

import mrta
import mrta.ros.runtime as runtime
from mrta.ros.runtime import RosUnavailableError, child_environment, spin_until


def _imports(missing: str | None) -> SimpleNamespace:
    """An ``importlib`` whose import_module fails for ``missing`` (and its submodules) only."""

    def import_module(name: str) -> object:
        if missing is not None and (name == missing or name.startswith(f"{missing}.")):
            raise ImportError(f"No module named {missing!r}")
        return object()

    return SimpleNamespace(import_module=import_module)


@pytest.mark.parametrize("missing", ["rclpy", "nav_msgs.msg"])
def test_require_ros_names_the_missing_package(
    monkeypatch: pytest.MonkeyPatch, missing: str
) -> None:
    """A package that does not import is one line naming it and the install command."""
    monkeypatch.setattr(runtime, "importlib", _imports(missing))
    with pytest.raises(RosUnavailableError) as info:
        runtime.require_ros()
    message = str(info.value)
    assert f"({missing}: " in message and "pip install 'mrta[ros]'" in message
    assert "\n" not in message


def test_nav2_available_follows_the_import(monkeypatch: pytest.MonkeyPatch) -> None:
    """True exactly when nav2_msgs.action imports."""
    monkeypatch.setattr(runtime, "importlib", _imports(None))
    assert runtime.nav2_available() is True
    monkeypatch.setattr(runtime, "importlib", _imports("nav2_msgs"))
    assert runtime.nav2_available() is False


def test_child_environment_puts_this_mrta_first(monkeypatch: pytest.MonkeyPatch) -> None:
    """PYTHONPATH starts with the folder holding this mrta, once; the rest keeps its order."""
    root = str(Path(mrta.__file__).resolve().parent.parent)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(["/a", root, "", "/b"]))
    monkeypatch.setenv("ROS_DOMAIN_ID", "3")
    before = dict(os.environ)
    env = child_environment(17)
    assert env["PYTHONPATH"].split(os.pathsep) == [root, "/a", "/b"]
    assert (Path(root) / "mrta" / "__init__.py").samefile(mrta.__file__)
    assert env["ROS_DOMAIN_ID"] == "17" and dict(os.environ) == before
    assert child_environment()["ROS_DOMAIN_ID"] == "3"
    monkeypatch.delenv("PYTHONPATH")
    assert child_environment()["PYTHONPATH"] == root


class _Executor:
    """Counts spin_once calls; ``done`` becomes true after ``after`` of them."""

    def __init__(self, after: int | None) -> None:
        self.after = after
        self.timeouts: list[float] = []

    def spin_once(self, timeout_sec: float) -> None:
        self.timeouts.append(timeout_sec)

    def done(self) -> bool:
        return self.after is not None and len(self.timeouts) >= self.after


def test_spin_until_stops_as_soon_as_done() -> None:
    """Done before spinning: no spin; done after 3 spins: exactly 3, each within the step."""
    ex = _Executor(0)
    assert spin_until(ex, ex.done, 5.0) and ex.timeouts == []
    ex = _Executor(3)
    assert spin_until(ex, ex.done, 5.0, step_s=0.01)
    assert len(ex.timeouts) == 3 and all(0 < t <= 0.01 for t in ex.timeouts)


def test_spin_until_gives_up_at_the_deadline() -> None:
    """Never done: False once the time is up, having spun with positive timeouts only."""
    ex = _Executor(None)
    assert not spin_until(ex, ex.done, 0.03, step_s=0.01)
    assert ex.timeouts and all(0 < t <= 0.01 for t in ex.timeouts)


@pytest.mark.parametrize(
    ("error", "first"),
    [(RuntimeError("rmw failed\n  at rcl/init.c:42\n  more"), "rmw failed"), (RuntimeError(), "")],
)
def test_init_failure_is_one_line_naming_the_middleware(
    monkeypatch: pytest.MonkeyPatch, error: Exception, first: str
) -> None:
    """rclpy's multi-line start-up error becomes its first line and the RMW in use."""
    rclpy = pytest.importorskip("rclpy")

    def fail(**_kwargs: Any) -> None:
        raise error

    monkeypatch.setattr(rclpy, "init", fail)
    monkeypatch.setenv("RMW_IMPLEMENTATION", "rmw_example_cpp")
    with pytest.raises(RosUnavailableError) as info:
        runtime.init_context(domain_id=5)
    expected = first or "RuntimeError"
    assert str(info.value) == f"ROS 2 did not start (middleware rmw_example_cpp): {expected}"


def test_context_with_ros_args_shuts_down_once(ros_domain: int) -> None:
    """A context takes --ros-args, runs until shut down, and a second shutdown is harmless."""
    pytest.importorskip("rclpy")
    context = runtime.init_context(["mrta", "--ros-args", "-p", "seed:=3"], ros_domain)
    try:
        assert context.ok()
    finally:
        runtime.shutdown_context(context)
    assert not context.ok()
    runtime.shutdown_context(context)
    assert not context.ok()


def test_latched_qos_hands_a_late_subscriber_the_last_messages(ros: Ros) -> None:
    """Published before anyone listens, the last ``depth`` messages still arrive."""
    from std_msgs.msg import String

    pub = ros.probe.create_publisher(String, "/mrta_test/latched", runtime.latched_qos(2))
    for text in ("a", "b", "c"):
        pub.publish(String(data=text))
    got = ros.listen(String, "/mrta_test/latched", runtime.latched_qos(2))
    assert ros.wait(lambda: len(got) >= 2)
    ros.spin_for(0.2)
    assert [m.data for m in got] == ["b", "c"]


def test_subscribe_any_passes_each_message_on_once(ros: Ros) -> None:
    """Two matching profiles, one latched publisher: the early message and later ones, each once."""
    from std_msgs.msg import String

    pub = ros.probe.create_publisher(String, "/mrta_test/any", runtime.latched_qos(1))
    pub.publish(String(data="early"))  # only a transient-local subscription gets this one
    got: list[str] = []
    profiles = (runtime.reliable_qos(10), runtime.latched_qos(10), runtime.best_effort_qos(10))
    subs = runtime.subscribe_any(
        ros.probe, String, "/mrta_test/any", lambda m: got.append(m.data), profiles
    )
    assert len(subs) == 3
    assert ros.wait(lambda: pub.get_subscription_count() == 3 and got == ["early"])
    for text in ("a", "b"):
        pub.publish(String(data=text))
    assert ros.wait(lambda: len(got) >= 3)
    ros.spin_for(0.2)  # time for the copies over the other two subscriptions to arrive
    assert got == ["early", "a", "b"]


def test_a_child_knows_when_the_process_that_started_it_is_gone(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``child_environment`` names this process; a child whose parent differs stops."""
    from mrta.ros.runtime import PARENT_PID_VARIABLE, child_environment, parent_gone

    assert child_environment()[PARENT_PID_VARIABLE] == str(os.getpid())
    monkeypatch.delenv(PARENT_PID_VARIABLE, raising=False)
    assert not parent_gone()  # started by hand: no parent to watch
    monkeypatch.setenv(PARENT_PID_VARIABLE, str(os.getppid()))
    assert not parent_gone()
    monkeypatch.setenv(PARENT_PID_VARIABLE, str(os.getppid() + 1))
    assert parent_gone()
