"""What travels on the dispatcher node's JSON topics, parsed and checked without ROS.

Every ``std_msgs/String`` the node reads or writes carries one JSON object:

``/mrta/task_requests`` (in), in the manner of Open-RMF's JSON task requests::

    {"task_id": "t7", "pickup": [3.0, 4.5], "dropoff": [8.0, 1.0], "skills": ["lift"],
     "pickup_service": 5.0, "dropoff_service": 5.0}

``/<robot>/status`` (in): ``{"event": E}`` with ``E`` one of :data:`STATUS_EVENTS`;
``reached_pickup`` and ``delivered`` name the ``"task"``; any event may add the
robot's ``"position": [x, y]``.

``/mrta/task_responses`` (out): ``{"task_id": ..., "accepted": bool, "error": str | null}``.

A request or status that is not valid raises :class:`~mrta.errors.InputError`
with the same words the library uses for instance files.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from mrta.errors import InputError
from mrta.io import no_duplicate_keys
from mrta.limits import MAX_NAME_CHARS, check_name, check_nesting, short_repr
from mrta.problem import Point, Task, _point

#: Keys of a task request; ``task_id``, ``pickup`` and ``dropoff`` are required.
REQUEST_KEYS = ("task_id", "pickup", "dropoff", "skills", "pickup_service", "dropoff_service")
#: Events a robot reports on ``/<robot>/status``.
STATUS_EVENTS = ("reached_pickup", "delivered", "failed", "recovered")
#: Events that name a task.
TASK_EVENTS = ("reached_pickup", "delivered")
_STATUS_KEYS = ("event", "task", "position")
#: Longest request text echoed back in an error (longer ones are cut).
_ECHO_CHARS = 80


def _json_object(text: str, what: str) -> dict[str, Any]:
    """``text`` parsed as one JSON object, or a one-line InputError naming ``what``."""
    try:
        data = json.loads(text, object_pairs_hook=no_duplicate_keys)
    except InputError as exc:  # a duplicate key
        raise InputError(f"{what}: {exc}") from None
    except RecursionError:
        raise InputError(f"{what}: nested too deeply to be read") from None
    except json.JSONDecodeError as exc:
        shown = text if len(text) <= _ECHO_CHARS else text[:_ECHO_CHARS] + "..."
        raise InputError(
            f"{what} is not valid JSON ({exc.msg} at column {exc.colno}): {shown!r}"
        ) from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise InputError(f"{what} is not valid JSON: {exc}") from None
    check_nesting(data, what)  # as for files: depth, integers too large for a float
    if not isinstance(data, dict):
        raise InputError(f"{what} must be a JSON object, got {type(data).__name__}")
    return data


def _check_keys(data: dict[str, Any], allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise InputError(
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))} "
            f"(expected {', '.join(allowed)})"
        )


def request_task_id(text: str) -> str | None:
    """The ``task_id`` of a request if one can be read from it, for the error reply."""
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        return None
    tid = data.get("task_id") if isinstance(data, dict) else None
    return tid if isinstance(tid, str) and len(tid) <= MAX_NAME_CHARS else None


def parse_task_request(text: str) -> Task:
    """The :class:`~mrta.problem.Task` a ``/mrta/task_requests`` message asks for.

    Raises
    ------
    InputError
        If the text is not one JSON object, lacks ``task_id``, ``pickup`` or
        ``dropoff``, has an unknown key, or a field the library rejects (a
        point that is not finite, a skill list that is not strings, ...).

    Examples
    --------
    >>> parse_task_request('{"task_id": "t1", "pickup": [1, 2], "dropoff": [3, 4]}').pickup
    (1.0, 2.0)
    >>> try:
    ...     parse_task_request('{"task_id": "t1", "pickup": [NaN, 2], "dropoff": [3, 4]}')
    ... except InputError as exc:
    ...     print(exc)
    task 't1': pickup: (nan, 2.0) is not a finite point
    """
    data = _json_object(text, "task request")
    tid = check_name(data.get("task_id"), "task request: 'task_id'")
    where = f"task {tid!r}"
    _check_keys(data, REQUEST_KEYS, where)
    for key in ("pickup", "dropoff"):
        if key not in data:
            raise InputError(f"{where}: missing field {key!r}")
    extra = {k: data[k] for k in ("skills", "pickup_service", "dropoff_service") if k in data}
    return Task(tid, data["pickup"], data["dropoff"], **extra)


@dataclass(frozen=True)
class StatusEvent:
    """One report of a robot on ``/<robot>/status``."""

    robot: str
    event: str
    task: str | None = None
    position: Point | None = None


def parse_status(text: str, robot: str) -> StatusEvent:
    """The event a ``/<robot>/status`` message reports.

    Raises
    ------
    InputError
        If it is not a JSON object with a known ``event``, or a task event
        lacks its ``task``.

    Examples
    --------
    >>> parse_status('{"event": "delivered", "task": "t3"}', "r0")
    StatusEvent(robot='r0', event='delivered', task='t3', position=None)
    """
    where = f"status of robot {robot!r}"
    data = _json_object(text, where)
    _check_keys(data, _STATUS_KEYS, where)
    event = data.get("event")
    if not isinstance(event, str) or event not in STATUS_EVENTS:
        known = ", ".join(STATUS_EVENTS)
        raise InputError(f"{where}: 'event' must be one of {known}, got {short_repr(event)}")
    task = data.get("task")
    if event in TASK_EVENTS:
        if not isinstance(task, str) or not task:
            raise InputError(f"{where}: event {event!r} needs the 'task' it is about")
        check_name(task, f"{where}: 'task'")
    elif task is not None:
        raise InputError(f"{where}: event {event!r} takes no 'task'")
    position = _point(data["position"], f"{where}: position") if "position" in data else None
    return StatusEvent(robot, event, task, position)


def status_text(event: str, task: str | None = None, position: Point | None = None) -> str:
    """The JSON a robot publishes on ``/<robot>/status`` for ``event``."""
    data: dict[str, Any] = {"event": event}
    if task is not None:
        data["task"] = task
    if position is not None:
        data["position"] = [round(float(position[0]), 4), round(float(position[1]), 4)]
    return json.dumps(data)


def response_text(task_id: str | None, error: str | None = None) -> str:
    """The JSON answer to a task request on ``/mrta/task_responses``."""
    return json.dumps({"task_id": task_id, "accepted": error is None, "error": error})


def finite_or_none(value: float) -> float | None:
    """``value`` rounded to milliseconds, or ``None`` if it is not finite (for JSON)."""
    return round(float(value), 3) if math.isfinite(value) else None
