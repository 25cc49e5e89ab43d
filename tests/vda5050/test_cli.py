"""``mrta vda5050 run | fake-agv | demo`` on the command line: options and one-line errors."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

import pytest

from mrta.cli import main
from mrta.vda5050.broker import free_port


def _instance(tmp_path: Path, robots: list[dict[str, Any]], tasks: list[dict[str, Any]]) -> str:
    path = tmp_path / "inst.json"
    path.write_text(json.dumps({"robots": robots, "tasks": tasks}))
    return str(path)


def _error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("mrta: error: ") and err.count("\n") == 1, err
    return err


def test_bad_inputs_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A serial VDA 5050 refuses, a bad broker address, an unreachable broker, a bad start."""
    bad = _instance(tmp_path, [{"id": "r 0", "start": [0, 0]}], [])
    assert "VDA 5050 ids use only the characters" in _error(
        capsys, ["vda5050", "run", bad, "--broker", "mqtt://127.0.0.1:1", "--manufacturer", "acme"]
    )
    good = _instance(tmp_path, [{"id": "r0", "start": [0, 0]}], [])
    assert "expected mqtt://HOST:PORT" in _error(
        capsys, ["vda5050", "run", good, "--broker", "http://x", "--manufacturer", "acme"]
    )
    port = free_port()
    assert f"cannot connect to the MQTT broker at mqtt://127.0.0.1:{port}" in _error(
        capsys,
        ["vda5050", "run", good, "--broker", f"mqtt://127.0.0.1:{port}", "--manufacturer", "acme"],
    )
    assert "manufacturer 'a/b'" in _error(
        capsys,
        [
            "vda5050",
            "fake-agv",
            "--broker",
            "mqtt://h:1",
            "--manufacturer",
            "a/b",
            "--serial",
            "r0",
        ],
    )
    assert "expected X,Y" in _error(
        capsys,
        [
            "vda5050",
            "fake-agv",
            "--broker",
            "mqtt://h:1",
            "--manufacturer",
            "a",
            "--serial",
            "r0",
            "--start",
            "1",
        ],
    )


def test_unknown_objective_is_refused_before_connecting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The dispatcher's own words, before any broker is contacted."""
    good = _instance(tmp_path, [{"id": "r0", "start": [0, 0]}], [])
    err = _error(
        capsys,
        [
            "vda5050",
            "run",
            good,
            "--broker",
            "mqtt://127.0.0.1:1",
            "--manufacturer",
            "acme",
            "--objective",
            "speed",
        ],
    )
    assert "objective" in err and "cannot connect" not in err


def test_run_until_done_writes_the_run(
    tmp_path: Path, broker: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    """``run --until-done --out``: one vehicle, one task, the RUN.json of mrta dispatch."""
    from mrta.vda5050.fake_agv import run_fake_agv

    stop = threading.Event()
    agv = threading.Thread(
        target=run_fake_agv,
        args=(broker.url, "acme", "r0", (0.0, 0.0)),
        kwargs={
            "speed_mps": 5.0,
            "action_s": 0.05,
            "should_stop": stop.is_set,
            "log": lambda s: None,
        },
        daemon=True,
    )
    agv.start()
    inst = _instance(
        tmp_path,
        [{"id": "r0", "start": [0, 0], "speed": 5.0}],
        [{"id": "t0", "pickup": [1, 0], "dropoff": [2, 0]}],
    )
    out = tmp_path / "run.json"
    try:
        code = main(
            [
                "vda5050",
                "run",
                inst,
                "--broker",
                broker.url,
                "--manufacturer",
                "acme",
                "--policy",
                "insertion",
                "--until-done",
                "--duration",
                "60",
                "--out",
                str(out),
            ]
        )
    finally:
        stop.set()
        agv.join(10)
    printed = capsys.readouterr().out
    assert code == 0
    assert "1 delivered of 1 released" in printed and "orders 1" in printed
    run = json.loads(out.read_text())
    assert run["executor"] == "vda5050" and run["tasks"][0]["status"] == "delivered"
    assert run["executor_report"]["messages_sent"]["order"] >= 1
