"""The node's JSON messages parsed without ROS: task requests and status events."""

from __future__ import annotations

import json

import pytest

from mrta.errors import InputError
from mrta.ros.protocol import (
    parse_status,
    parse_task_request,
    request_task_id,
    response_text,
    status_text,
)


def test_a_full_request_becomes_a_task() -> None:
    """Every field of a request reaches the Task, skills sorted."""
    text = json.dumps(
        {
            "task_id": "t7",
            "pickup": [3, 4.5],
            "dropoff": [8.0, 1.0],
            "skills": ["lift", "cold"],
            "pickup_service": 5,
            "dropoff_service": 2.5,
        }
    )
    task = parse_task_request(text)
    assert (task.id, task.pickup, task.dropoff) == ("t7", (3.0, 4.5), (8.0, 1.0))
    assert task.skills == ("cold", "lift")
    assert (task.pickup_service, task.dropoff_service) == (5.0, 2.5)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{not json", "task request is not valid JSON"),
        ("[1, 2]", "must be a JSON object, got list"),
        ('{"pickup": [0, 0], "dropoff": [1, 1]}', "'task_id' must be a non-empty string"),
        ('{"task_id": "t1", "pickup": [NaN, 0], "dropoff": [1, 1]}', "is not a finite point"),
        ('{"task_id": "t1", "pickup": [0, 0]}', "missing field 'dropoff'"),
        ('{"task_id": "t1", "pickup": [0], "dropoff": [1, 1]}', "expected 2 coordinates"),
        ('{"task_id": "t1", "pickup": [0, 0], "dropoff": [1, 1], "x": 1}', "unknown key(s) 'x'"),
        ('{"task_id": "t1", "task_id": "t2", "pickup": [0, 0]}', "appears twice"),
        ('{"task_id": "t1", "pickup": [0, 0], "dropoff": [1, 1], "skills": "lift"}', "skills"),
    ],
)
def test_bad_requests_are_named(text: str, words: str) -> None:
    """Each defect gives a one-line InputError that says what is wrong."""
    with pytest.raises(InputError) as info:
        parse_task_request(text)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_task_id_for_the_reply() -> None:
    """The reply names the task where the request names one, even a bad request."""
    assert request_task_id('{"task_id": "t3", "pickup": [NaN, 0]}') == "t3"
    assert request_task_id("{oops") is None
    reply = json.loads(response_text("t3", "bad point"))
    assert reply == {"task_id": "t3", "accepted": False, "error": "bad point"}
    assert json.loads(response_text("t4"))["accepted"] is True


def test_status_round_trip() -> None:
    """What a robot publishes is what the node reads."""
    ev = parse_status(status_text("delivered", "t3", (1.0, 2.0)), "r0")
    assert (ev.robot, ev.event, ev.task, ev.position) == ("r0", "delivered", "t3", (1.0, 2.0))
    assert parse_status(status_text("failed"), "r1").task is None


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('{"event": "exploded"}', "'event' must be one of"),
        ('{"event": "delivered"}', "needs the 'task'"),
        ('{"event": "failed", "task": "t1"}', "takes no 'task'"),
        ('{"event": "failed", "position": [1, "a"]}', "is not a number"),
        ('"failed"', "must be a JSON object"),
    ],
)
def test_bad_status(text: str, words: str) -> None:
    """A malformed status is an InputError naming the robot."""
    with pytest.raises(InputError, match="status of robot 'r0'") as info:
        parse_status(text, "r0")
    assert words in str(info.value)
