"""mrta: plan fleets of mobile robots for pickup-and-delivery work.

The main entry point is :func:`solve`::

    >>> import mrta
    >>> problem = mrta.paper_scenario(5, seed=1)
    >>> result = mrta.solve(problem, "aco-paper", seed=1)
    >>> sorted(t for r in result.plan.routes.values() for t in r)
    ['t0', 't1', 't2', 't3', 't4']
"""

from typing import TYPE_CHECKING

# The names below are loaded on first use (PEP 562), so that ``import mrta``
# and the ``mrta`` command start fast and Ctrl-C during start-up can be
# handled (mrta.console) instead of interrupting a long chain of imports.
if TYPE_CHECKING:
    from mrta.costs import CostMatrices, euclidean_costs
    from mrta.errors import InputError, MrtaError, MrtaWarning, NoSolutionError, UnreachableError
    from mrta.generate import paper_scenario, random_scenario
    from mrta.geodesic import geodesic_costs
    from mrta.maps import OccupancyGrid, default_map, read_map, write_map
    from mrta.plan import Evaluation, Plan, RobotStats, check_plan, evaluate, read_plan
    from mrta.problem import (
        Problem,
        Robot,
        Task,
        problem_from_dict,
        problem_to_dict,
        read_instance,
        write_instance,
    )
    from mrta.result import Result, solve
    from mrta.solvers import DEFAULT_SOLVER, SOLVERS, Budget

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_SOLVER",
    "SOLVERS",
    "Budget",
    "CostMatrices",
    "Evaluation",
    "InputError",
    "MrtaError",
    "MrtaWarning",
    "NoSolutionError",
    "OccupancyGrid",
    "Plan",
    "Problem",
    "Result",
    "Robot",
    "RobotStats",
    "Task",
    "UnreachableError",
    "check_plan",
    "default_map",
    "euclidean_costs",
    "evaluate",
    "geodesic_costs",
    "paper_scenario",
    "problem_from_dict",
    "problem_to_dict",
    "random_scenario",
    "read_instance",
    "read_map",
    "read_plan",
    "solve",
    "write_instance",
    "write_map",
]

_HOMES = {
    "CostMatrices": "mrta.costs",
    "euclidean_costs": "mrta.costs",
    "InputError": "mrta.errors",
    "MrtaError": "mrta.errors",
    "MrtaWarning": "mrta.errors",
    "NoSolutionError": "mrta.errors",
    "UnreachableError": "mrta.errors",
    "paper_scenario": "mrta.generate",
    "random_scenario": "mrta.generate",
    "geodesic_costs": "mrta.geodesic",
    "OccupancyGrid": "mrta.maps",
    "default_map": "mrta.maps",
    "read_map": "mrta.maps",
    "write_map": "mrta.maps",
    "Evaluation": "mrta.plan",
    "Plan": "mrta.plan",
    "RobotStats": "mrta.plan",
    "check_plan": "mrta.plan",
    "evaluate": "mrta.plan",
    "read_plan": "mrta.plan",
    "Problem": "mrta.problem",
    "Robot": "mrta.problem",
    "Task": "mrta.problem",
    "problem_from_dict": "mrta.problem",
    "problem_to_dict": "mrta.problem",
    "read_instance": "mrta.problem",
    "write_instance": "mrta.problem",
    "Result": "mrta.result",
    "solve": "mrta.result",
    "DEFAULT_SOLVER": "mrta.solvers",
    "SOLVERS": "mrta.solvers",
    "Budget": "mrta.solvers",
}


def __getattr__(name: str) -> object:
    """Load a public name from its module on first use."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'mrta' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
