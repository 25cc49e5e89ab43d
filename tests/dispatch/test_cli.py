"""``mrta dispatch`` and ``mrta generate --scenario stream``; the table and Ctrl-C handling."""

from __future__ import annotations

import json
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from helpers import read_csv
from helpers import run_mrta as run

import mrta.dispatch.cli as dispatch_cli
from mrta.dispatch.cli import _ctrl_c_flag, format_metrics


@pytest.fixture
def stream_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    """A small stream with one failure, written by the CLI."""
    path = tmp_path / "stream.json"
    code, out, _ = run(
        [
            "generate",
            "--scenario",
            "stream",
            "--rate",
            "0.04",
            "--duration",
            "400",
            "--failures",
            "1",
            "--downtime",
            "100",
            "--seed",
            "2",
            "--out",
            str(path),
        ],
        capsys,
    )
    assert code == 0 and "2 fleet events" in out
    return path


def test_dispatch_writes_run_and_csv(
    stream_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The run is printed, written as RUN.json and as one CSV row per task."""
    out_json, out_csv = tmp_path / "run.json", tmp_path / "tasks.csv"
    code, out, err = run(
        [
            "dispatch",
            str(stream_file),
            "--replan-iterations",
            "10",
            "--out",
            str(out_json),
            "--csv",
            str(out_csv),
        ],
        capsys,
    )
    assert code == 0, err
    assert "0 lost" in out and "policy replan" in out
    data = json.loads(out_json.read_text())
    n = len(json.loads(stream_file.read_text())["tasks"])
    assert data["metrics"]["num_delivered"] == n
    assert data["settings"]["replan_iterations"] == 10
    assert len(read_csv(out_csv)) == n


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--policy", "psychic"], "invalid choice: 'psychic'"),
        (["--replan-budget", "0"], "must be a positive number"),
        (["--replan-iterations", "0"], "must be >= 1"),
        (["--objective", "fun"], "objective 'fun'"),
        (["--simulate"], "--simulate needs --map"),
        (["--out", "/no/such/dir/run.json"], "does not exist"),
        (["--gif", "run.png"], "must end in .gif"),
    ],
)
def test_dispatch_bad_options(
    stream_file: Path, args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad options: one line, exit code 2, no traceback."""
    code, _, err = run(["dispatch", str(stream_file), *args], capsys)
    assert code == 2
    assert message in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_dispatch_bad_instance(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bad event in the file is named."""
    path = tmp_path / "bad.json"
    path.write_text(
        json.dumps(
            {
                "robots": [{"id": "r0", "start": [0, 0]}],
                "tasks": [],
                "events": [{"time": 1, "robot": "r9", "type": "fail"}],
            }
        )
    )
    code, _, err = run(["dispatch", str(path)], capsys)
    assert code == 2 and "events[0]: unknown robot 'r9'" in err


def test_generate_stream_needs_rate_and_duration(capsys: pytest.CaptureFixture[str]) -> None:
    """--scenario stream without --rate is refused; --rate without stream too."""
    code, _, err = run(["generate", "--scenario", "stream", "--duration", "10"], capsys)
    assert code == 2 and "needs --rate" in err
    code, _, err = run(["generate", "--rate", "0.1"], capsys)
    assert code == 2 and "apply to --scenario stream only" in err


def test_dispatch_on_the_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """On the warehouse map robots drive around obstacles; the run still delivers everything."""
    path = tmp_path / "m.json"
    code, _, err = run(
        [
            "generate",
            "--scenario",
            "stream",
            "--rate",
            "0.03",
            "--duration",
            "200",
            "--map",
            "default",
            "--seed",
            "1",
            "--out",
            str(path),
        ],
        capsys,
    )
    assert code == 0, err
    out_json = tmp_path / "run.json"
    code, _, err = run(
        [
            "dispatch",
            str(path),
            "--map",
            "default",
            "--policy",
            "insertion",
            "--out",
            str(out_json),
        ],
        capsys,
    )
    assert code == 0, err
    data = json.loads(out_json.read_text())
    assert data["metrics"]["lost_tasks"] == 0
    assert data["metrics"]["num_delivered"] == len(json.loads(path.read_text())["tasks"])


def test_dispatch_simulated_with_gif(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--simulate drives in ir-sim on the map; a robot that is down makes no stop; a GIF is made."""
    path = tmp_path / "tiny.json"
    path.write_text(
        json.dumps(
            {
                "robots": [{"id": "r0", "start": [1.0, 1.0]}, {"id": "r1", "start": [2.0, 1.0]}],
                "tasks": [
                    {"id": "t0", "pickup": [1.0, 2.0], "dropoff": [0.5, 3.0]},
                    {"id": "t1", "pickup": [2.0, 0.5], "dropoff": [3.0, 0.5], "release": 5},
                    {"id": "t2", "pickup": [1.5, 1.5], "dropoff": [0.5, 0.5], "release": 12},
                ],
                "events": [
                    {"time": 4, "robot": "r0", "type": "fail"},
                    {"time": 30, "robot": "r0", "type": "recover"},
                ],
            }
        )
    )
    out_json, gif = tmp_path / "run.json", tmp_path / "run.gif"
    code, out, err = run(
        [
            "dispatch",
            str(path),
            "--map",
            "default",
            "--simulate",
            "--out",
            str(out_json),
            "--gif",
            str(gif),
        ],
        capsys,
    )
    assert code == 0, err
    assert "ir-sim execution" in out
    data = json.loads(out_json.read_text())
    assert data["metrics"]["num_delivered"] == 3 and data["metrics"]["lost_tasks"] == 0
    assert "collisions" in data["executor_report"]
    assert not [
        s
        for s in data["stops"]
        if s["robot"] == "r0" and s["type"] in ("pickup", "dropoff") and 4 < s["time"] < 30
    ]
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_metrics_table_by_hand() -> None:
    """Labels aligned; None as '-', floats below 10 with 3 decimals, from 10 on with 1."""
    metrics = {
        "num_delivered": 3,
        "num_released": 4,
        "num_rejected": 1,
        "num_undelivered": 0,
        "lost_tasks": 0,
        "mean_delivery_s": 12.345,
        "p95_delivery_s": None,
        "mean_wait_s": 3.14159,
        "makespan_s": 0.0,
        "total_distance_m": 100,
        "num_replans": 7,
        "replan_latency_s": {"p50": 0.0123, "p95": 0.5, "max": 10.25},
        "num_reassignments": 2,
    }
    assert format_metrics(metrics).splitlines() == [
        "tasks            3 delivered of 4 released (1 rejected, 0 undelivered, 0 lost)",
        "delivery time    mean 12.3 s, p95 -",
        "wait for pickup  mean 3.142 s",
        "makespan         0.000 s",
        "total distance   100 m",
        "re-plans         7, latency p50 0.012 s, p95 0.500 s, max 10.2 s",
        "reassignments    2",
    ]


def test_first_ctrl_c_asks_to_stop_and_the_second_aborts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The first SIGINT sets the flag and says so; the second raises; the old handler returns."""
    before = signal.getsignal(signal.SIGINT)
    with _ctrl_c_flag() as stop:
        assert not stop()
        signal.raise_signal(signal.SIGINT)
        assert stop()
        assert "stopping, writing the run so far" in capsys.readouterr().err
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def test_ctrl_c_flag_outside_the_main_thread_never_stops() -> None:
    """Off the main thread no handler can be set: the flag stays False and nothing changes."""
    before = signal.getsignal(signal.SIGINT)
    seen: list[bool] = []

    def body() -> None:
        with _ctrl_c_flag() as stop:
            seen.append(stop())

    worker = threading.Thread(target=body)
    worker.start()
    worker.join()
    assert seen == [False] and signal.getsignal(signal.SIGINT) is before


def test_interrupted_dispatch_writes_the_run_and_exits_130(
    stream_file: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A Ctrl-C before the first event: exit 130, the run written, every task with a reason."""

    @contextmanager
    def pressed() -> Iterator[Callable[[], bool]]:
        yield lambda: True

    monkeypatch.setattr(dispatch_cli, "_ctrl_c_flag", pressed)
    out_json = tmp_path / "run.json"
    code, out, err = run(["dispatch", str(stream_file), "--out", str(out_json)], capsys)
    assert code == 130, err
    assert "execution (interrupted)" in out
    data = json.loads(out_json.read_text())
    assert data["interrupted"] is True and data["metrics"]["lost_tasks"] == 0
    n = len(json.loads(stream_file.read_text())["tasks"])
    assert data["metrics"]["num_unreleased"] == n and data["metrics"]["num_delivered"] == 0
