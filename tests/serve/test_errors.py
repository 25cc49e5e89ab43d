"""The service's errors: each factory's status and code are the documented ones; bodies are JSON."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from mrta.serve.errors import (
    RequestError,
    bad_request,
    invalid,
    not_found,
    queue_full,
    too_large,
    unauthorized,
)

FACTORIES = [bad_request, unauthorized, not_found, too_large, invalid, queue_full]
SERVE_DOC = Path(__file__).parents[2] / "docs" / "serve.md"


def documented_codes() -> dict[int, str]:
    """Status -> ``error`` code, from the table of errors in docs/serve.md."""
    rows = re.findall(r"^\| (\d{3}) \| `([a-z_]+)` \|", SERVE_DOC.read_text(), re.MULTILINE)
    return {int(status): code for status, code in rows}


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.__name__)
def test_each_factory_answers_as_documented(factory: Callable[[str], RequestError]) -> None:
    """The status and code of each factory are a row of the documented error table."""
    err = factory("task 't3': pickup is in a wall")
    assert documented_codes()[err.status] == err.error
    assert err.body() == {"error": err.error, "detail": "task 't3': pickup is in a wall"}
    assert json.loads(json.dumps(err.body())) == err.body()
    assert str(err) == err.detail and isinstance(err, Exception)


@pytest.mark.parametrize(
    ("factory", "headers"),
    [
        (unauthorized, {"WWW-Authenticate": "Bearer"}),
        (queue_full, {"Retry-After": "1"}),
        (bad_request, {}),
        (invalid, {}),
    ],
    ids=["401", "503", "400", "422"],
)
def test_headers_say_how_to_retry(
    factory: Callable[[str], RequestError], headers: dict[str, str]
) -> None:
    """A 401 names the scheme, a 503 when to retry; the others add no header."""
    assert factory("x").headers == headers


def test_headers_are_not_shared() -> None:
    """Each error has its own headers: changing one leaves the next error as it was."""
    first = RequestError(418, "teapot", "short and stout")
    first.headers["X-Extra"] = "1"
    assert RequestError(418, "teapot", "again").headers == {}
    assert queue_full("a").headers is not queue_full("b").headers
