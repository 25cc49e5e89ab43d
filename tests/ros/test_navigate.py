"""Nav2 hand-off: stops passed from remaining-pose counts, and the action client's bookkeeping.

``nav2_msgs`` is not installed here, so :class:`Nav2Link` is driven through a
stand-in action class and client that record what it sends and let each test
decide what Nav2 answers.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import pytest

from mrta.ros.navigate import NAV2_ACTION, Nav2Link, Nav2Progress


def test_nav2_progress_reports_each_stop_once() -> None:
    """Remaining-pose counts that go down (or repeat) report the stops passed, in order."""
    p = Nav2Progress(5, {1: ("pickup", "t0"), 3: ("dropoff", "t0"), 5: ("pickup", "t1")})
    assert p.remaining(5) == []
    assert p.remaining(2) == [("pickup", "t0"), ("dropoff", "t0")]
    assert p.remaining(2) == [] and p.remaining(9) == []
    assert p.finished() == [("pickup", "t1")] and p.finished() == []


def test_nav2_progress_clamps_counts_and_ignores_stops_past_the_goal() -> None:
    """A negative count means all passed; a stop index beyond the goal's poses is never reported."""
    p = Nav2Progress(2, {2: ("dropoff", "t0"), 7: ("pickup", "t9")})
    assert p.remaining(-3) == [("dropoff", "t0")]
    assert p.finished() == [] and p.passed == 2


class _Future:
    """A future resolved by the test: done callbacks run on :meth:`resolve`."""

    def __init__(self) -> None:
        self.value: Any = None
        self.callbacks: list[Callable[[Any], None]] = []

    def add_done_callback(self, cb: Callable[[Any], None]) -> None:
        self.callbacks.append(cb)

    def result(self) -> Any:
        return self.value

    def resolve(self, value: Any) -> None:
        self.value = value
        for cb in self.callbacks:
            cb(self)


class _Handle:
    """A goal handle: accepted or not, cancellable, with a result future."""

    def __init__(self, accepted: bool) -> None:
        self.accepted = accepted
        self.cancelled = 0
        self.result_future = _Future()

    def cancel_goal_async(self) -> None:
        self.cancelled += 1

    def get_result_async(self) -> _Future:
        return self.result_future


class _Client:
    """Stands in for rclpy's ActionClient: records the goals and their feedback callbacks."""

    ready = True

    def __init__(self, node: Any, action: Any, name: str) -> None:
        self.name = name
        self.sent: list[tuple[Any, Callable[[Any], None], _Future]] = []

    def server_is_ready(self) -> bool:
        return self.ready

    def send_goal_async(self, goal: Any, feedback_callback: Callable[[Any], None]) -> _Future:
        future = _Future()
        self.sent.append((goal, feedback_callback, future))
        return future


class _HumbleGoal:
    """NavigateThroughPoses.Goal up to Jazzy: ``poses`` is a list of PoseStamped."""

    def __init__(self) -> None:
        self.poses: Any = []


class _KiltedGoal:
    """NavigateThroughPoses.Goal from Kilted on: ``poses`` is a nav_msgs/Goals."""

    def __init__(self) -> None:
        self.poses = SimpleNamespace(header=None, goals=[])


class _Recorder:
    """What the link reported through its callbacks, in order."""

    def __init__(self) -> None:
        self.events: list[tuple[Any, ...]] = []

    def link(self, robot: str = "r0") -> Nav2Link:
        return Nav2Link(
            object(),
            robot,
            on_stop=lambda kind, task: self.events.append(("stop", kind, task)),
            on_pose=lambda x, y: self.events.append(("pose", x, y)),
            on_abort=lambda why: self.events.append(("abort", why)),
        )


@pytest.fixture(params=[_HumbleGoal, _KiltedGoal], ids=["humble-goal", "kilted-goal"])
def recorder(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> _Recorder:
    """Nav2Link on the stand-in client and a NavigateThroughPoses of either message layout."""
    action_client = pytest.importorskip("rclpy.action.client")
    pytest.importorskip("action_msgs.msg")
    nav2 = types.ModuleType("nav2_msgs.action")
    nav2.NavigateThroughPoses = SimpleNamespace(Goal=request.param)  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "nav2_msgs", types.ModuleType("nav2_msgs"))
    monkeypatch.setitem(sys.modules, "nav2_msgs.action", nav2)
    monkeypatch.setattr(action_client, "ActionClient", _Client)
    return _Recorder()


def _path(n: int) -> SimpleNamespace:
    """A Path-like message with ``n`` poses named p0..p{n-1}."""
    return SimpleNamespace(header="hdr", poses=[f"p{k}" for k in range(n)])


def _feedback(remaining: int, x: float, y: float) -> SimpleNamespace:
    pose = SimpleNamespace(pose=SimpleNamespace(position=SimpleNamespace(x=x, y=y)))
    return SimpleNamespace(
        feedback=SimpleNamespace(current_pose=pose, number_of_poses_remaining=remaining)
    )


def _status(code: int) -> SimpleNamespace:
    return SimpleNamespace(status=code)


def _goal_poses(goal: Any) -> list[str]:
    return list(goal.poses) if isinstance(goal.poses, list) else list(goal.poses.goals)


def test_send_makes_a_goal_of_the_poses_after_the_first(recorder: _Recorder) -> None:
    """Pose 0 is where the robot stood: the goal holds the rest, in the robot's action namespace."""
    link = recorder.link("tb3")
    assert link.client.name == f"/tb3/{NAV2_ACTION}"
    assert link.send(_path(4), {2: ("pickup", "t0")})
    goal = link.client.sent[0][0]
    assert _goal_poses(goal) == ["p1", "p2", "p3"]
    if not isinstance(goal.poses, list):
        assert goal.poses.header == "hdr"


def test_nothing_is_sent_without_a_server_or_a_pose_to_go_to(recorder: _Recorder) -> None:
    """A path of only the start, or no action server, is refused and sends no goal."""
    link = recorder.link()
    assert not link.send(_path(1), {})
    link.client.ready = False
    assert not link.available() and not link.send(_path(3), {1: ("pickup", "t0")})
    assert link.client.sent == [] and recorder.events == []


def test_feedback_and_success_report_each_stop_once_in_order(recorder: _Recorder) -> None:
    """Stops are reported as Nav2 passes them; the rest when the goal succeeds."""
    from action_msgs.msg import GoalStatus

    link = recorder.link()
    link.send(_path(4), {2: ("pickup", "t0"), 3: ("dropoff", "t0")})
    _, feedback, accepted = link.client.sent[0]
    handle = _Handle(accepted=True)
    accepted.resolve(handle)
    feedback(_feedback(2, 1.0, 2.0))  # 1 of 3 passed: path index 1 is no stop
    feedback(_feedback(1, 3.0, 4.0))  # 2 of 3: the pickup
    feedback(_feedback(1, 3.5, 4.0))
    handle.result_future.resolve(_status(GoalStatus.STATUS_SUCCEEDED))
    assert recorder.events == [
        ("pose", 1.0, 2.0),
        ("pose", 3.0, 4.0),
        ("stop", "pickup", "t0"),
        ("pose", 3.5, 4.0),
        ("stop", "dropoff", "t0"),
    ]


def test_a_rejected_or_aborted_goal_is_reported(recorder: _Recorder) -> None:
    """Rejection and abortion each reach on_abort; an aborted goal reports no further stops."""
    from action_msgs.msg import GoalStatus

    link = recorder.link()
    link.send(_path(2), {1: ("pickup", "t0")})
    link.client.sent[0][2].resolve(_Handle(accepted=False))
    assert recorder.events == [("abort", "Nav2 rejected the goal")]
    recorder.events.clear()
    link.send(_path(2), {1: ("pickup", "t0")})
    handle = _Handle(accepted=True)
    link.client.sent[1][2].resolve(handle)
    handle.result_future.resolve(_status(GoalStatus.STATUS_ABORTED))
    assert recorder.events == [("abort", "Nav2 aborted the goal")]


def test_a_replaced_goal_is_cancelled_and_its_news_ignored(recorder: _Recorder) -> None:
    """A goal accepted after a newer one was sent is cancelled; its feedback and result dropped."""
    from action_msgs.msg import GoalStatus

    link = recorder.link()
    link.send(_path(3), {1: ("pickup", "old")})
    link.send(_path(3), {1: ("pickup", "new")})
    (_, old_feedback, old_accepted), (_, new_feedback, new_accepted) = link.client.sent
    old = _Handle(accepted=True)
    old_accepted.resolve(old)
    assert old.cancelled == 1
    old_feedback(_feedback(0, 9.0, 9.0))
    assert recorder.events == []
    new = _Handle(accepted=True)
    new_accepted.resolve(new)
    new_feedback(_feedback(1, 1.0, 1.0))
    assert recorder.events == [("pose", 1.0, 1.0), ("stop", "pickup", "new")]
    link.cancel()
    assert new.cancelled == 1
    new.result_future.resolve(_status(GoalStatus.STATUS_SUCCEEDED))  # too late: it was cancelled
    assert recorder.events == [("pose", 1.0, 1.0), ("stop", "pickup", "new")]
