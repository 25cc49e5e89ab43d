"""The test tree mirrors the package: every module under ``src/mrta`` has a test module."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "mrta"
#: Package markers and entry points, tested through the modules and commands they expose.
NOT_MIRRORED = {"__init__.py", "__main__.py"}


def expected_test_module(module: Path) -> Path:
    """``src/mrta/a/b.py`` -> ``tests/a/test_b.py`` (a leading underscore dropped)."""
    rel = module.relative_to(PACKAGE)
    return ROOT / "tests" / rel.parent / f"test_{rel.name.lstrip('_')}"


def test_expected_test_module_names() -> None:
    assert expected_test_module(PACKAGE / "sim" / "world.py") == ROOT / "tests/sim/test_world.py"
    assert expected_test_module(PACKAGE / "_lazy.py") == ROOT / "tests/test_lazy.py"


def test_every_module_has_a_test_module() -> None:
    modules = [p for p in sorted(PACKAGE.rglob("*.py")) if p.name not in NOT_MIRRORED]
    assert len(modules) > 50
    missing = [
        str(expected_test_module(p).relative_to(ROOT))
        for p in modules
        if not expected_test_module(p).is_file()
    ]
    assert missing == []
