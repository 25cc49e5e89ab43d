"""Particle swarm optimisation with random keys, the paper's second baseline (solver ``pso``).

Encoding (random keys)
----------------------
A particle is a vector ``x`` of ``m`` real keys, one per task, each in
``[0, n)`` for ``n`` robots. It decodes to a plan as follows:

- the **integer part** ``floor(x[j])`` is the robot that does task ``j``;
- the **fractional part** orders the tasks of one robot: a smaller fraction
  comes earlier.

Because the integer part leads, sorting all tasks by key sorts them robot by
robot and, within a robot, by fraction; so decoding is one ``argsort`` per
particle, done for the whole swarm at once. Example, 2 robots, 3 tasks:
keys ``(1.7, 0.2, 1.1)`` decode to robot 0: ``[1]``, robot 1: ``[2, 0]``.

Search
------
The canonical PSO update with constriction-equivalent coefficients
(``w = 0.729``, ``c1 = c2 = 1.494``, Clerc and Kennedy 2002)::

    v <- w v + c1 r1 (pbest - x) + c2 r2 (gbest - x),   r1, r2 ~ U(0, 1) per key
    v <- clip(v, -vmax, vmax),   vmax = velocity_clamp * n
    x <- x + v, clipped to [0, n) (a key that hits a wall stops there: v = 0)

Keys start uniform in ``[0, n)``, velocities uniform in ``[-vmax, vmax]``. A
decoding that uses an impossible (infinite-cost) move costs ``inf`` and never
becomes a personal or global best. If no initial particle decodes to a finite
plan (or ``greedy_start`` is set) one particle starts from the cheapest
insertion plan (``greedy``), encoded as keys, so the result is finite
whenever that plan exists.

All random numbers come from one ``numpy.random.default_rng(seed)``: the same
seed gives the same plan when the run stops by iterations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers import route_search as rs
from mrta.solvers.base import (
    ALL_OBJECTIVES,
    Budget,
    SolverOutput,
    check_positive,
    default_evaluator,
    usable_initial,
)
from mrta.solvers.greedy import cheapest_insertion, exact_insertion


@dataclass(frozen=True)
class PSOParams:
    """Parameters of the random-key PSO.

    Parameters
    ----------
    particles
        Swarm size.
    iterations
        Iterations; the time limit may stop the swarm earlier.
    w
        Inertia weight.
    c1
        Cognitive coefficient (pull towards the particle's own best).
    c2
        Social coefficient (pull towards the swarm's best).
    velocity_clamp
        Largest velocity per key, as a fraction of the key range ``n``.
    greedy_start
        Always start one particle from the cheapest-insertion plan (otherwise
        only when no random particle is feasible).
    """

    particles: int = 40
    iterations: int = 200
    w: float = 0.729
    c1: float = 1.494
    c2: float = 1.494
    velocity_clamp: float = 0.2
    greedy_start: bool = False

    def __post_init__(self) -> None:
        check_positive("particles", self.particles)
        check_positive("iterations", self.iterations)
        check_positive("w", self.w, allow_zero=True)
        check_positive("c1", self.c1, allow_zero=True)
        check_positive("c2", self.c2, allow_zero=True)
        check_positive("velocity_clamp", self.velocity_clamp)


def decode(keys: np.ndarray, num_robots: int) -> tuple[np.ndarray, np.ndarray]:
    """Task order and robot per position of every particle.

    Parameters
    ----------
    keys
        ``(P, m)`` keys in ``[0, n)``.
    num_robots
        ``n``.

    Returns
    -------
    order, robot
        ``(P, m)`` arrays: ``order[p]`` lists the tasks robot by robot in
        driving order, ``robot[p, k]`` is the robot of task ``order[p, k]``.

    Examples
    --------
    >>> order, robot = decode(np.array([[1.7, 0.2, 1.1]]), 2)
    >>> order.tolist(), robot.tolist()
    ([[1, 2, 0]], [[0, 1, 1]])
    """
    order = np.argsort(keys, axis=1, kind="stable")
    robot = np.floor(np.take_along_axis(keys, order, axis=1)).astype(np.int64)
    return order, np.clip(robot, 0, num_robots - 1)


def swarm_costs(costs: CostMatrices, order: np.ndarray, robot: np.ndarray) -> np.ndarray:
    """Total distance of every decoded particle (``inf`` if it uses an impossible move)."""
    first = np.ones(order.shape, dtype=bool)
    first[:, 1:] = robot[:, 1:] != robot[:, :-1]
    prev = np.empty_like(order)
    prev[:, 0] = 0
    prev[:, 1:] = order[:, :-1]
    legs = np.where(first, costs.S[robot, order], costs.T[prev, order])
    return np.asarray(legs.sum(axis=1) + costs.L.sum())


def swarm_values(
    evaluator: CostEvaluator, costs: CostMatrices, order: np.ndarray, robot: np.ndarray
) -> np.ndarray:
    """Objective value of every decoded particle (``inf``: impossible move or missing skill)."""
    if evaluator.is_distance:
        return swarm_costs(costs, order, robot)
    times = rs.time_arrays(evaluator)  # no copy of a matrix: cheap on every iteration
    return np.asarray(rs.sequence_values(order, robot, costs.S, costs.T, *times))


def routes_of(order: np.ndarray, robot: np.ndarray, num_robots: int) -> list[list[int]]:
    """One particle's plan as task-index routes."""
    routes: list[list[int]] = [[] for _ in range(num_robots)]
    for j, i in zip(order.tolist(), robot.tolist(), strict=True):
        routes[i].append(j)
    return routes


def encode(routes: list[list[int]], num_tasks: int) -> np.ndarray:
    """Keys that decode to ``routes``: robot index plus evenly spaced fractions."""
    keys = np.zeros(num_tasks)
    for i, route in enumerate(routes):
        for k, j in enumerate(route):
            keys[j] = i + (k + 1) / (len(route) + 1)
    return keys


class PSO:
    """Random-key particle swarm optimisation (the paper's PSO baseline)."""

    name: ClassVar[str] = "pso"
    Params: ClassVar[type[PSOParams]] = PSOParams
    is_stochastic: ClassVar[bool] = True
    objectives: ClassVar[frozenset[str]] = ALL_OBJECTIVES

    def solve(
        self,
        costs: CostMatrices,
        params: PSOParams,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator | None = None,
        initial: list[list[int]] | None = None,
    ) -> SolverOutput:
        """Run the swarm until ``params.iterations`` or the budget ends.

        A particle's cost is the objective's value; a task decoded to a robot
        without its skills makes the particle infeasible (``inf``). With
        ``initial``, particle 0 starts from that plan.

        Raises
        ------
        NoSolutionError
            If no particle, nor the greedy plan, uses only finite-cost moves.
        """
        evaluator = default_evaluator(costs, evaluator)
        n, m = costs.num_robots, costs.num_tasks
        if m == 0:
            return SolverOutput([[] for _ in range(n)], 0.0, status="optimal", lower_bound=0.0)
        rng = np.random.default_rng(seed)
        P = params.particles
        top = np.nextafter(float(n), 0.0)
        vmax = params.velocity_clamp * n
        x = rng.random((P, m)) * n
        v = rng.uniform(-vmax, vmax, (P, m))
        cost = swarm_values(evaluator, costs, *decode(x, n))
        start = usable_initial(initial, evaluator)
        if start is None and (params.greedy_start or not np.isfinite(cost).any()):
            start = (
                cheapest_insertion(costs)
                if evaluator.is_distance
                else exact_insertion(evaluator, budget)[0]
            )
        if start is not None:
            x[0] = encode(start, m)
            cost[0] = swarm_values(evaluator, costs, *decode(x[:1], n))[0]
        pbest, pbest_cost = x.copy(), cost.copy()
        g = int(np.argmin(pbest_cost))
        history: list[float] = []
        status = "feasible"
        for it in range(params.iterations):
            if budget.exhausted():
                status = "interrupted" if budget.stop_requested else "time_limit"
                break
            r1 = rng.random((P, m))
            r2 = rng.random((P, m))
            v = params.w * v + params.c1 * r1 * (pbest - x) + params.c2 * r2 * (pbest[g] - x)
            np.clip(v, -vmax, vmax, out=v)
            x += v
            wall = (x < 0.0) | (x > top)
            v[wall] = 0.0
            np.clip(x, 0.0, top, out=x)
            cost = swarm_values(evaluator, costs, *decode(x, n))
            better = cost < pbest_cost
            pbest[better] = x[better]
            pbest_cost[better] = cost[better]
            g = int(np.argmin(pbest_cost))
            history.append(float(pbest_cost[g]))
            budget.report(it + 1, history[-1])
        if not np.isfinite(pbest_cost[g]):
            raise NoSolutionError(
                "pso: no particle found a plan with finite-cost moves, nor did greedy insertion"
            )
        order, robot = decode(pbest[g : g + 1], n)
        routes = routes_of(order[0], robot[0], n)
        return SolverOutput(
            routes,
            evaluator.value(routes),
            num_iterations=len(history),
            history=history,
            status=status,
        )
