"""Defaults of the paper's experiment follow the solver registry."""

from __future__ import annotations

import pytest

from mrta.bench.defaults import PREFERRED_SOLVERS, default_solvers
from mrta.solvers import SOLVERS


def test_default_solvers_are_the_preferred_ones_that_are_registered(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A preferred solver missing from the registry is left out; the order is kept."""
    assert default_solvers() == [s for s in PREFERRED_SOLVERS if s in SOLVERS]
    monkeypatch.delitem(SOLVERS, "pso")
    assert "pso" not in default_solvers()
    assert default_solvers() == [s for s in PREFERRED_SOLVERS if s != "pso"]
