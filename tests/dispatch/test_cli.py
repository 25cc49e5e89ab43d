"""``mrta dispatch`` and ``mrta generate --scenario stream``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import read_csv
from helpers import run_mrta as run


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
