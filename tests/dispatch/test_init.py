"""``import mrta.dispatch`` is light; its names load their modules when used."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"


def test_import_loads_no_numpy() -> None:
    """The package and its policy names import without numpy; Dispatcher then loads it."""
    probe = (
        "import sys\nimport mrta.dispatch as d\nprint('numpy' in sys.modules, d.POLICIES[0])\n"
        "d.Dispatcher\nprint('numpy' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        env={"PYTHONPATH": str(SRC)},
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.split() == ["False", "replan", "True"]
