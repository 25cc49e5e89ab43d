"""``mrta serve`` on the command line: options reach the server; errors are one line."""

from __future__ import annotations

import sys
from typing import Any

import pytest
from helpers import run_mrta


@pytest.fixture
def started(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Replace uvicorn.run: record what it would serve instead of serving."""
    import uvicorn

    seen: dict[str, Any] = {}

    def fake_run(app: Any, host: str, port: int, **kwargs: Any) -> None:
        seen.update(app=app, host=host, port=port)

    monkeypatch.setattr(uvicorn, "run", fake_run)
    return seen


def test_options_reach_the_server(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Host, port, limits and the token (from the environment) configure the app."""
    monkeypatch.setenv("MRTA_SERVE_TOKEN", "from-env")
    code, out, _ = run_mrta(
        ["serve", "--port", "8123", "--max-tasks", "7", "--max-time-limit", "2", "--workers", "3"],
        capsys,
    )
    assert code == 0 and "http://127.0.0.1:8123/" in out
    config = started["app"].state.config
    assert (started["host"], started["port"]) == ("127.0.0.1", 8123)
    assert (config.max_tasks, config.max_time_limit, config.workers) == (7, 2.0, 3)
    assert config.token == "from-env" and list(started["app"].state.maps) == ["default"]


def test_token_flag_wins_and_open_host_warns(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """--token overrides the environment; listening beyond loopback without one warns."""
    monkeypatch.setenv("MRTA_SERVE_TOKEN", "from-env")
    run_mrta(["serve", "--token", "flag"], capsys)
    assert started["app"].state.config.token == "flag"
    monkeypatch.delenv("MRTA_SERVE_TOKEN")
    code, out, _ = run_mrta(["serve", "--host", "0.0.0.0"], capsys)
    assert code == 0 and "without a token" in out


def test_maps_by_name(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], data_dir: Any
) -> None:
    """Each --map is offered under its file's stem; a missing one is a one-line error."""
    small = str(data_dir / "good" / "map_small.yaml")
    code, _, _ = run_mrta(["serve", "--map", "default", "--map", small], capsys)
    assert code == 0 and list(started["app"].state.maps) == ["default", "map_small"]
    code, _, err = run_mrta(["serve", "--map", "nope.yaml"], capsys)
    assert code == 2 and "nope.yaml" in err and "Traceback" not in err


def test_without_the_extra_says_how_to_install(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without FastAPI/uvicorn, `mrta serve` names the extra to install."""
    monkeypatch.setitem(sys.modules, "uvicorn", None)
    code, _, err = run_mrta(["serve"], capsys)
    assert code == 2 and 'pip install "mrta[serve]"' in err
