"""mrta: plan fleets of mobile robots for pickup-and-delivery work.

The main entry point is :func:`solve`::

    >>> import mrta
    >>> problem = mrta.paper_scenario(5, seed=1)
    >>> result = mrta.solve(problem, "aco-paper", seed=1)
    >>> sorted(t for r in result.plan.routes.values() for t in r)
    ['t0', 't1', 't2', 't3', 't4']

Public names are imported from their modules on first use, so ``import
mrta`` (and ``mrta --help``) does not load numpy, numba, scipy or HiGHS.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.costs import CostMatrices, euclidean_costs
    from mrta.errors import InputError, MrtaError, MrtaWarning, NoSolutionError, UnreachableError
    from mrta.generate import paper_scenario, random_scenario
    from mrta.geodesic import geodesic_costs
    from mrta.lilim import check_solution, read_lilim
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

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.costs": ["CostMatrices", "euclidean_costs"],
        "mrta.errors": [
            "InputError",
            "MrtaError",
            "MrtaWarning",
            "NoSolutionError",
            "UnreachableError",
        ],
        "mrta.generate": ["paper_scenario", "random_scenario"],
        "mrta.geodesic": ["geodesic_costs"],
        "mrta.lilim": ["check_solution", "read_lilim"],
        "mrta.maps": ["OccupancyGrid", "default_map", "read_map", "write_map"],
        "mrta.plan": ["Evaluation", "Plan", "RobotStats", "check_plan", "evaluate", "read_plan"],
        "mrta.problem": [
            "Problem",
            "Robot",
            "Task",
            "problem_from_dict",
            "problem_to_dict",
            "read_instance",
            "write_instance",
        ],
        "mrta.result": ["Result", "solve"],
        "mrta.solvers": ["DEFAULT_SOLVER", "SOLVERS", "Budget"],
    },
)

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
    "check_solution",
    "default_map",
    "euclidean_costs",
    "evaluate",
    "geodesic_costs",
    "paper_scenario",
    "problem_from_dict",
    "problem_to_dict",
    "random_scenario",
    "read_instance",
    "read_lilim",
    "read_map",
    "read_plan",
    "solve",
    "write_instance",
    "write_map",
]
