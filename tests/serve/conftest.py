"""Fixtures of the HTTP service tests: an app on small limits, its test client, real servers.

They need the ``serve`` extra (FastAPI, uvicorn), which the ``test`` extra includes.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import uvicorn
from fastapi.testclient import TestClient

from mrta.generate import paper_scenario
from mrta.problem import problem_to_dict
from mrta.serve.app import create_app
from mrta.serve.config import ServeConfig
from mrta.serve.service import load_maps


@pytest.fixture(scope="session")
def server_maps() -> Any:
    """The embedded warehouse map, loaded once for every test app."""
    return load_maps(["default"])


@pytest.fixture(scope="session")
def make_client(server_maps: Any) -> Callable[..., TestClient]:
    """Factory: a test client of an app with ``settings`` (small caps by default)."""

    def make(**settings: Any) -> TestClient:
        base: dict[str, Any] = {"max_tasks": 50, "max_body_bytes": 200_000, "max_time_limit": 10.0}
        base.update(settings)
        return TestClient(create_app(ServeConfig(**base), server_maps))

    return make


@pytest.fixture
def client(make_client: Callable[..., TestClient]) -> Iterator[TestClient]:
    """A client of an app with two workers and small caps."""
    with make_client() as c:
        yield c


@pytest.fixture(scope="session")
def paper10() -> dict[str, Any]:
    """Instance JSON of the paper's scenario with 10 tasks (seed 1)."""
    return problem_to_dict(paper_scenario(10, 1))


def check_error(response: Any, status: int, *words: str) -> dict[str, Any]:
    """The response is a one-line JSON error with ``status`` whose detail holds ``words``."""
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) == {"error", "detail"}
    assert "\n" not in body["detail"] and "Traceback" not in body["detail"]
    for w in words:
        assert w in body["detail"]
    return dict(body)


@pytest.fixture(scope="session")
def assert_error() -> Callable[..., dict[str, Any]]:
    """:func:`check_error`, for the test modules (which cannot import this conftest)."""
    return check_error


@pytest.fixture(scope="session")
def serve(server_maps: Any) -> Iterator[Callable[..., str]]:
    """Factory: a real uvicorn server of an app with ``settings`` on 127.0.0.1; its URL."""
    servers: list[tuple[uvicorn.Server, threading.Thread]] = []

    def start(**settings: Any) -> str:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = int(s.getsockname()[1])
        config = ServeConfig(port=port, max_time_limit=10.0, **settings)
        app = create_app(config, None if "maps" in settings else server_maps)
        srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="error"))
        thread = threading.Thread(target=srv.run, daemon=True)
        thread.start()
        deadline = time.monotonic() + 20
        while not srv.started:
            if time.monotonic() > deadline:
                raise AssertionError("the test server did not start")
            time.sleep(0.05)
        servers.append((srv, thread))
        return f"http://127.0.0.1:{port}"

    yield start
    for srv, thread in servers:
        srv.should_exit = True
        thread.join(timeout=10)
