"""A real uvicorn server on 127.0.0.1: bad requests get JSON errors and it stays healthy."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import httpx
import pytest


@pytest.fixture(scope="module")
def url(serve: Callable[..., str]) -> str:
    """A server that wants the token ``t0ken``."""
    return serve(token="t0ken", max_body_bytes=1_000_000)


AUTH = {"Authorization": "Bearer t0ken"}


def _post(url: str, content: bytes, headers: dict[str, str] | None = None) -> httpx.Response:
    return httpx.post(
        url + "/solve",
        content=content,
        headers={"Content-Type": "application/json", **(AUTH if headers is None else headers)},
        timeout=30,
    )


@pytest.mark.parametrize(
    ("content", "headers", "status"),
    [
        (b'{"instance": {"robots": [', None, 400),
        (b'{"instance": {"robots": [], "tasks": []}, "seed": NaN}', None, 400),
        (b'{"instance": {"robots": "r0", "tasks": []}}', None, 422),
        (b'{"instance": {}, "time_limit": "soon"}', None, 422),
        (b'{"instance": "' + b"x" * 20_000_000 + b'"}', None, 413),
        (b"{}", {"Authorization": "Bearer wrong"}, 401),
        (b"{}", {}, 401),
    ],
)
def test_bad_requests_leave_the_server_healthy(
    url: str, content: bytes, headers: dict[str, str] | None, status: int, assert_error: Any
) -> None:
    """Malformed JSON, NaN, wrong types, a 20 MB body, a bad token: JSON error, then /health."""
    try:
        r = _post(url, content, headers)
    except httpx.WriteError:  # the server may close the connection before 20 MB are sent
        assert status == 413
    else:
        assert_error(r, status)
    health = httpx.get(url + "/health", headers=AUTH, timeout=10)
    assert health.status_code == 200 and health.json()["status"] == "ok"


def test_unknown_job_and_a_solve(url: str, assert_error: Any) -> None:
    """An unknown job id is 404; a good solve then works on the same server."""
    assert_error(httpx.get(url + "/jobs/123", headers=AUTH), 404, "unknown job")
    inst = {
        "robots": [{"id": "r0", "start": [0, 0]}],
        "tasks": [{"id": "t0", "pickup": [3, 4], "dropoff": [3, 0]}],
    }
    r = _post(url, json.dumps({"instance": inst, "solver": "greedy"}).encode())
    assert r.status_code == 200 and r.json()["total_distance"] == 9.0


def test_event_stream_over_http(url: str) -> None:
    """The SSE stream of a running fleet delivers successive states over a real connection."""
    fleet = httpx.post(url + "/fleets", json={"speed": 50}, headers=AUTH).json()
    httpx.post(url + f"/fleets/{fleet['id']}/start", headers=AUTH)
    versions = []
    with httpx.stream("GET", url + f"/fleets/{fleet['id']}/events", headers=AUTH) as r:
        for line in r.iter_lines():
            if line.startswith("data: "):
                versions.append(json.loads(line[6:])["version"])
            if len(versions) == 3:
                break
    assert versions == sorted(versions) and len(set(versions)) == 3
