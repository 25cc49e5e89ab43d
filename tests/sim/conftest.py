"""Small simulation scenarios shared by the simulator tests."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.generate import paper_scenario
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.result import solve
from mrta.sim import SimObstacles


@pytest.fixture(scope="session")
def paper5_solved() -> tuple[Problem, Plan]:
    """The paper's scenario with 5 tasks (seed 1), planned by the paper's ACO."""
    problem = paper_scenario(5, seed=1)
    return problem, solve(problem, "aco-paper", seed=1).plan


@pytest.fixture
def crossing() -> tuple[Problem, Plan]:
    """r0 drives east along y = 0 while r1 drives north along x = 2: they meet at (2, 0)."""
    problem = Problem(
        (Robot("r0", (0, 0)), Robot("r1", (2, -2))),
        (Task("a", (1, 0), (4, 0)), Task("b", (2, -1), (2, 2))),
        "crossing",
    )
    return problem, Plan({"r0": ["a"], "r1": ["b"]})


@pytest.fixture
def head_on() -> tuple[Problem, Plan]:
    """r0 drives east and r1 west on the same line y = 0."""
    problem = Problem(
        (Robot("r0", (0, 0)), Robot("r1", (4, 0))),
        (Task("a", (0.5, 0), (4.5, 0)), Task("b", (3.5, 0), (-0.5, 0))),
        "head-on",
    )
    return problem, Plan({"r0": ["a"], "r1": ["b"]})


@pytest.fixture
def dead_end() -> tuple[Problem, Plan, SimObstacles]:
    """A 0.6 m wide dead-end corridor; r1 (no tasks) parks at its end, on r0's pickup.

    r1 has no room to make way and r0 cannot drive around it: r0 must be
    reported stuck, without any collision.
    """
    res = 0.05
    occ = np.ones((40, 120), dtype=bool)  # 2 m x 6 m, all wall
    occ[14:26, 2:110] = False  # corridor y in [0.7, 1.3), x in [0.1, 5.5)
    obstacles = SimObstacles(occ, res, (0.0, 0.0))
    problem = Problem(
        (Robot("r0", (0.5, 1.0)), Robot("r1", (5.2, 1.0))),
        (Task("a", (5.2, 1.0), (0.5, 1.0)),),
        "dead-end",
    )
    return problem, Plan({"r0": ["a"], "r1": []}), obstacles
