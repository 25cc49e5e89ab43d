"""Solver registry: one dict that both the Python API and the CLI use.

Adding a solver is adding its class to :data:`SOLVERS`; the CLI's
``--solver`` choices and ``--param`` handling follow automatically.
"""

from __future__ import annotations

from typing import Any

from mrta.errors import InputError
from mrta.solvers.aco import ACO
from mrta.solvers.aco_paper import PaperACO
from mrta.solvers.base import Budget, Solver, SolverOutput, make_params
from mrta.solvers.greedy import Greedy
from mrta.solvers.milp import MILP
from mrta.solvers.pso import PSO

#: Name -> solver class, in the order shown to users.
SOLVERS: dict[str, type[Any]] = {
    ACO.name: ACO,
    PaperACO.name: PaperACO,
    MILP.name: MILP,
    PSO.name: PSO,
    Greedy.name: Greedy,
}

#: The solver used when none is named.
DEFAULT_SOLVER = "aco"


def get_solver(name: str) -> Solver:
    """Instantiate the registered solver ``name``.

    Raises
    ------
    InputError
        If no solver has that name (the message lists those that do).
    """
    try:
        return SOLVERS[name]()  # type: ignore[no-any-return]
    except KeyError:
        raise InputError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}") from None


__all__ = [
    "DEFAULT_SOLVER",
    "SOLVERS",
    "Budget",
    "Solver",
    "SolverOutput",
    "get_solver",
    "make_params",
]
