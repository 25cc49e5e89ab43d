"""Solver registry: one mapping that both the Python API and the CLI use.

Adding a solver is adding its ``"module:Class"`` to :data:`SOLVERS`; the CLI's
``--solver`` choices and ``--param`` handling follow automatically. A solver's
module (and with it numba, HiGHS or scipy) is imported only when the solver is
first looked up, so listing the names costs nothing.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping, MutableMapping
from typing import TYPE_CHECKING, Any

from mrta._lazy import attach
from mrta.errors import InputError
from mrta.limits import short_repr

if TYPE_CHECKING:
    from mrta.solvers.base import Budget, Solver, SolverOutput, make_params

# ``mrta.solvers.base`` needs numpy (through the objectives); listing names must not.
__getattr__, __dir__ = attach(
    __name__, {"mrta.solvers.base": ["Budget", "Solver", "SolverOutput", "make_params"]}
)


class SolverRegistry(MutableMapping[str, type[Any]]):
    """Name -> solver class, importing each solver's module on first lookup.

    Entries are classes or ``"module:Class"`` strings; iterating, ``len`` and
    ``in`` never import anything.

    Examples
    --------
    >>> registry = SolverRegistry({"greedy": "mrta.solvers.greedy:Greedy"})
    >>> list(registry), registry["greedy"].name
    (['greedy'], 'greedy')
    """

    def __init__(self, entries: Mapping[str, type[Any] | str]) -> None:
        self._entries: dict[str, type[Any] | str] = dict(entries)

    def __getitem__(self, name: str) -> type[Any]:
        entry = self._entries[name]
        if isinstance(entry, str):
            module, _, attr = entry.partition(":")
            entry = getattr(importlib.import_module(module), attr)
            self._entries[name] = entry
        return entry

    def __setitem__(self, name: str, solver: type[Any] | str) -> None:
        self._entries[name] = solver

    def __delitem__(self, name: str) -> None:
        del self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __repr__(self) -> str:
        return f"SolverRegistry({list(self._entries)})"


#: Name -> solver class, in the order shown to users.
SOLVERS = SolverRegistry(
    {
        "aco": "mrta.solvers.aco:ACO",
        "aco-paper": "mrta.solvers.aco_paper:PaperACO",
        "milp": "mrta.solvers.milp:MILP",
        "pso": "mrta.solvers.pso:PSO",
        "greedy": "mrta.solvers.greedy:Greedy",
        "cbba": "mrta.solvers.decentral:CBBA",
        "auction": "mrta.solvers.decentral:Auction",
        "cbba-aco": "mrta.solvers.decentral:CBBAACO",
    }
)

#: The solver used when none is named.
DEFAULT_SOLVER = "aco"


def get_solver(name: str) -> Solver:
    """Instantiate the registered solver ``name``.

    Creating a solver loads its compiled code (see ``warm_up`` in the ACO
    modules), so the CLI calls this before a solve's clock starts.

    Raises
    ------
    InputError
        If no solver has that name (the message lists those that do).
    """
    if name not in SOLVERS:
        raise InputError(f"unknown solver {short_repr(name)}; choose from {', '.join(SOLVERS)}")
    return SOLVERS[name]()  # type: ignore[no-any-return]


__all__ = [
    "DEFAULT_SOLVER",
    "SOLVERS",
    "Budget",
    "Solver",
    "SolverOutput",
    "SolverRegistry",
    "get_solver",
    "make_params",
]
