"""Lazy re-exports: ``import mrta`` and ``mrta --help`` load no heavy dependency."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from mrta._lazy import attach

SRC = Path(__file__).resolve().parents[1] / "src"
HEAVY = ("numpy", "numba", "scipy", "matplotlib", "irsim", "highspy", "rosbags", "PIL", "yaml")
PACKAGES = ("mrta", "mrta.sim", "mrta.ros", "mrta.bench")


def _modules_after(code: str) -> set[str]:
    """Modules imported by running ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport sys\nprint(sorted(sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", probe],
        env={"PYTHONPATH": str(SRC)},
        capture_output=True,
        text=True,
        check=True,
    )
    return set(eval(out.stdout.strip().splitlines()[-1]))


def _heavy_modules_after(code: str) -> list[str]:
    """Top-level heavy packages imported by running ``code`` in a fresh interpreter."""
    loaded = {m.split(".")[0] for m in _modules_after(code)}
    return [m for m in HEAVY if m in loaded]


@pytest.mark.parametrize(
    "code",
    [
        "import mrta",
        "import mrta.sim, mrta.ros, mrta.bench",
        "from mrta.cli import build_parser; build_parser().format_help()",
        "import contextlib\nfrom mrta.cli import main\n"
        "with contextlib.suppress(SystemExit):\n    main(['solve', '--help'])",
    ],
)
def test_start_up_imports_no_heavy_dependency(code: str) -> None:
    """The package and the whole CLI parser load without numpy, numba, scipy and the rest."""
    assert _heavy_modules_after(code) == []


def test_solver_registry_imports_a_solver_only_when_used() -> None:
    """Listing the solvers imports no solver module; looking one up imports only its own."""
    listed = _modules_after("from mrta.solvers import SOLVERS\nnames = list(SOLVERS)")
    assert not {m for m in listed if m.startswith("mrta.solvers.")}
    used = _modules_after("from mrta.solvers import SOLVERS\nSOLVERS['milp']")
    assert "mrta.solvers.milp" in used and "highspy" in used
    assert "mrta.solvers.aco" not in used and "mrta.solvers.pso" not in used


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_to_its_module_object(package: str) -> None:
    """Each name in ``__all__`` resolves, and ``dir()`` lists it."""
    module = importlib.import_module(package)
    for name in module.__all__:
        value = getattr(module, name)
        assert value is not None
        assert name in dir(module)


def test_unknown_name_is_an_attribute_error() -> None:
    """A name the package does not export raises AttributeError naming it."""
    import mrta

    with pytest.raises(AttributeError, match="'mrta' has no attribute 'nope'"):
        _ = mrta.nope  # type: ignore[attr-defined]


def test_attach_caches_the_value_on_the_package() -> None:
    """After the first lookup the name is a plain module attribute."""
    getattr_, dir_ = attach(__name__, {"mrta.errors": ["InputError"]})
    from mrta.errors import InputError

    assert getattr_("InputError") is InputError
    assert globals()["InputError"] is InputError
    assert "InputError" in dir_()
