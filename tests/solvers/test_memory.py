"""Tests of mrta.solvers.memory: solves too large for memory are refused before they allocate."""

from __future__ import annotations

import pytest

from mrta.errors import InputError
from mrta.generate import paper_scenario, random_scenario
from mrta.result import solve
from mrta.solvers.memory import MILP_BYTES_PER_VARIABLE, setup_bytes


@pytest.mark.parametrize(
    ("solver", "param", "words"),
    [
        ("aco", {"ants": "1000000000"}, "ants=1000000000 x 10 tasks"),
        ("aco-paper", {"ants": "1000000000"}, "ants=1000000000"),
        ("pso", {"particles": "1000000000"}, "particles=1000000000"),
        ("milp", {"threads": "100000"}, "threads=100000"),
    ],
)
def test_parameters_that_exhaust_memory_are_refused(
    solver: str, param: dict[str, str], words: str
) -> None:
    """A parameter whose arrays would not fit is refused with the estimate, before any work."""
    with pytest.raises(InputError) as info:
        solve(paper_scenario(10, 0), solver, params=param)
    message = str(info.value)
    assert words in message and "needs about" in message and "GB" in message


def test_milp_estimate_refuses_a_large_model(monkeypatch: pytest.MonkeyPatch) -> None:
    """milp counts its move variables before it builds the model and suggests another solver."""
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "0.01")
    problem = random_scenario(3, 400, 10.0, 10.0, 0)  # ~160 000 variables
    assert 160_000 * MILP_BYTES_PER_VARIABLE > 0.01e9
    with pytest.raises(InputError, match=r"solver 'milp' with a model of .* --solver aco"):
        solve(problem, "milp")


def test_matrices_too_large_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """The cost matrices of a huge instance are estimated before they are built."""
    problem = random_scenario(3, 2000, 10.0, 10.0, 0)
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "0.001")
    assert setup_bytes(3, 2000) > 1e6
    with pytest.raises(InputError, match="cost matrices of 2000 tasks x 3 robots"):
        solve(problem, "greedy")
