"""``python -m mrta`` is the ``mrta`` command."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mrta", *args],
        env={"PYTHONPATH": str(SRC)},
        capture_output=True,
        text=True,
        check=False,
    )


def test_help_lists_every_command() -> None:
    """``--help`` exits 0 and names the subcommands."""
    out = _run("--help")
    assert out.returncode == 0
    for command in ("solve", "generate", "demo", "evaluate", "bench", "simulate", "export"):
        assert command in out.stdout


def test_usage_errors_are_one_line_with_exit_code_2(tmp_path: Path) -> None:
    """No command, or a missing file, is one ``mrta: error:`` line and exit code 2."""
    out = _run()
    assert out.returncode == 2 and out.stderr.startswith("mrta: error: ")
    out = _run("solve", str(tmp_path / "missing.json"))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "missing.json" in out.stderr
    assert "Traceback" not in out.stderr
