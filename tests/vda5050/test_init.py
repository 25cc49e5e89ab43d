"""The package's lazy exports."""

from __future__ import annotations

import subprocess
import sys

import mrta.vda5050 as pkg


def test_exports_resolve() -> None:
    """Every name of __all__ resolves to the object of its module."""
    from mrta.vda5050.master import Master

    assert pkg.Master is Master
    for name in pkg.__all__:
        assert getattr(pkg, name) is not None


def test_import_loads_neither_paho_nor_jsonschema() -> None:
    """``import mrta.vda5050`` stays light."""
    code = "import sys, mrta.vda5050; print('paho' in sys.modules, 'jsonschema' in sys.modules)"
    from mrta.vda5050.demo import child_environment

    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=child_environment()
    )
    assert out.stdout.split() == ["False", "False"], out.stderr
