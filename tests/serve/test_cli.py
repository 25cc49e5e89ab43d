"""``mrta serve`` on the command line: options reach the server; errors are one line."""

from __future__ import annotations

import sys
from typing import Any

import pytest
from helpers import run_mrta

from mrta.serve.config import TOKEN_ENV, ServeConfig


@pytest.fixture
def started(monkeypatch: pytest.MonkeyPatch, tmp_path: Any) -> dict[str, Any]:
    """Replace uvicorn.run: record what it would serve instead of serving.

    The solvers' warm-up is replaced too, by a flag that ``warmed`` reports at
    the time the server would start. The working directory is a fresh folder
    (the default store file is made there).
    """
    monkeypatch.chdir(tmp_path)
    import uvicorn

    from mrta.serve import service

    seen: dict[str, Any] = {}
    warmed: list[bool] = []

    def fake_run(app: Any, host: str, port: int, **kwargs: Any) -> None:
        seen.update(app=app, host=host, port=port, warmed=bool(warmed))

    monkeypatch.setattr(uvicorn, "run", fake_run)
    monkeypatch.setattr(service, "warm_up", lambda: warmed.append(True))
    monkeypatch.delenv(TOKEN_ENV, raising=False)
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


def test_the_defaults_are_the_configs(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    """With no option the server runs on ServeConfig's defaults, solvers loaded before it starts."""
    code, out, _ = run_mrta(["serve"], capsys)
    assert code == 0 and started["app"].state.config == ServeConfig()
    assert started["warmed"] and "warning" not in out


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--port", "-1"),
        ("--port", "70000"),
        ("--max-tasks", "0"),
        ("--max-robots", "many"),
        ("--max-body-bytes", "1.5"),
        ("--max-time-limit", "0"),
        ("--max-time-limit", "nan"),
        ("--workers", "0"),
        ("--max-queue", "-1"),
        ("--token", " "),
    ],
)
def test_a_bad_option_is_a_one_line_error(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], option: str, value: str
) -> None:
    """A bad value is exit code 2 with one line naming the option; nothing is served."""
    code, _, err = run_mrta(["serve", option, value], capsys)
    assert code == 2 and "Traceback" not in err and "app" not in started
    line = err.strip().splitlines()[-1]
    assert option.lstrip("-").replace("-", "_") in line.replace("-", "_")


def test_an_empty_token_variable_means_no_token(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """$MRTA_SERVE_TOKEN set but empty is no token, and no queue is a valid choice."""
    monkeypatch.setenv(TOKEN_ENV, "")
    code, _, _ = run_mrta(["serve", "--max-queue", "0"], capsys)
    config = started["app"].state.config
    assert code == 0 and config.token is None and config.max_queue == 0


@pytest.mark.parametrize(
    "args", [["--host", "localhost"], ["--host", "::1"], ["--host", "0.0.0.0", "--token", "t"]]
)
def test_loopback_or_a_token_starts_without_the_warning(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], args: list[str]
) -> None:
    """Only an open address without a token warns; loopback ones, or a token, do not."""
    code, out, _ = run_mrta(["serve", *args], capsys)
    assert code == 0 and started["host"] == args[1] and "warning" not in out


def test_the_start_up_line_names_the_store(
    started: dict[str, Any], capsys: pytest.CaptureFixture[str], tmp_path: Any
) -> None:
    """By default the store is mrta-serve.db in the working directory; :memory: is none."""
    code, out, _ = run_mrta(["serve"], capsys)
    path = tmp_path / "mrta-serve.db"
    assert code == 0 and f"store: {path} (restored 0 fleets, 0 tasks, 0 jobs" in out
    assert path.is_file() and started["app"].state.store.path == path
    code, out, _ = run_mrta(["serve", "--db", ":memory:"], capsys)
    assert code == 0 and "store: none" in out and started["app"].state.store is None


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"\x00garbage" * 300, "not an SQLite database"),
        (b"SQLite format 3\x00" + b"\x10" * 40, "truncated"),
    ],
)
def test_a_bad_store_file_stops_the_start_in_one_line(
    started: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
    tmp_path: Any,
    content: bytes,
    words: str,
) -> None:
    """A file that is no store: exit 2, one line naming it, the file untouched, nothing served."""
    path = tmp_path / "bad.db"
    path.write_bytes(content)
    code, _, err = run_mrta(["serve", "--db", str(path)], capsys)
    assert code == 2 and "app" not in started and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and str(path) in err and words in err
    assert path.read_bytes() == content
