"""The ``mrta`` console script: exit codes passed through, Ctrl-C during start-up."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import mrta.cli
from mrta import console

GOOD = Path(__file__).parent / "data" / "good" / "paper5.json"
SRC = Path(__file__).parent.parent / "src"


def test_exit_code_is_the_command_lines(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """main() exits with what mrta.cli.main returns, for sys.argv's command."""
    monkeypatch.setattr(sys, "argv", ["mrta", "solve", str(tmp_path / "nope.json")])
    with pytest.raises(SystemExit) as info:
        console.main()
    assert info.value.code == 2
    assert capsys.readouterr().err.startswith("mrta: error: cannot read instance")
    calls: list[float | None] = []
    monkeypatch.setattr(mrta.cli, "main", lambda *, started: calls.append(started) or 7)
    with pytest.raises(SystemExit) as info:
        console.main()
    assert info.value.code == 7
    assert len(calls) == 1 and calls[0] is not None and calls[0] <= time.perf_counter()


def test_process_start_is_when_python_started() -> None:
    """In a fresh interpreter that slept 0.3 s first, the process is at least that old."""
    code = (
        "import time; time.sleep(0.3)\n"
        "from mrta.console import process_start\n"
        "print(time.perf_counter() - process_start())\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    age = float(out.stdout)
    assert 0.3 <= age < console.STARTUP_MAX_S


def test_process_start_is_now_for_an_old_process_or_without_proc(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """mrta run from a long-lived program, or where /proc cannot be read: the start is now."""
    monkeypatch.setattr(console, "STARTUP_MAX_S", -1.0)
    before = time.perf_counter()
    assert before <= console.process_start() <= time.perf_counter()
    monkeypatch.setattr(console, "STARTUP_MAX_S", 30.0)

    def no_proc(*args: Any, **kwargs: Any) -> Any:
        raise FileNotFoundError("/proc/self/stat")

    monkeypatch.setattr("builtins.open", no_proc)
    before = time.perf_counter()
    assert before <= console.process_start() <= time.perf_counter()


def test_ctrl_c_while_importing_exits_130(monkeypatch: pytest.MonkeyPatch, capsys: Any) -> None:
    """Ctrl-C while the command line is still being imported: one line, exit code 130."""
    from mrta import console

    class Interrupt:
        def find_spec(self, name: str, *args: Any) -> None:
            if name == "mrta.cli":
                raise KeyboardInterrupt

    monkeypatch.delitem(sys.modules, "mrta.cli", raising=False)
    monkeypatch.setattr(sys, "meta_path", [Interrupt(), *sys.meta_path])
    monkeypatch.setattr(sys, "argv", ["mrta", "solve", str(GOOD)])
    with pytest.raises(SystemExit) as info:
        console.main()
    assert info.value.code == 130
    assert capsys.readouterr().err == "mrta: interrupted\n"


def test_real_sigint_during_start_up() -> None:
    """A real SIGINT sent while numpy is being imported ends in exit 130, no traceback."""
    code = (
        "import os, signal, sys\n"
        "class Kill:\n"
        "    def find_spec(self, name, *a):\n"
        "        if name == 'numpy':\n"
        "            os.kill(os.getpid(), signal.SIGINT)\n"
        "sys.meta_path.insert(0, Kill())\n"
        f"sys.argv = ['mrta', 'solve', {str(GOOD)!r}]\n"
        "from mrta.console import main\n"
        "main()\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 130, out.stderr
    assert "Traceback" not in out.stderr and "mrta: interrupted" in out.stderr
