"""The bi-layer ACO of the paper, transcribed literally (solver ``aco-paper``).

Each ant (Algorithm 1):

1. *assignment layer* (eq. 10): every task ``j`` picks a robot ``i`` with
   probability proportional to ``tau_assign[j, i]**alpha * eta_assign[j, i]**beta``,
   ``eta_assign[j, i] = 1 / (S[i, j] + epsilon)`` (eq. 9);
2. *sequencing layer*: each robot starts with its assigned task whose pickup
   is nearest its start (eq. 11), then samples the next unvisited task ``k``
   after ``j`` with probability proportional to
   ``tau_seq[j, k]**alpha * eta_seq[j, k]**beta``,
   ``eta_seq[j, k] = 1 / (T[j, k] + epsilon)`` (eq. 12);
3. *evaluation*: total distance (eq. 4), best-so-far kept.

After all ants of an iteration, both matrices evaporate by ``(1 - rho)`` and
every ant ``a`` deposits ``Q / C(a)`` on each of its (task, robot) pairs and
each consecutive (task, task) pair (eqs. 13-14).

The paper gives no parameter values; the defaults here are the usual ACO
choices (alpha 1, beta 2, rho 0.1, Q 1, initial pheromone 1) with 30 ants x
100 iterations. The hot loops are compiled with numba; random numbers come
from one ``numpy.random.default_rng(seed)`` drawn in Python, so the same seed
gives the same plan.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numba
import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers import route_search as rs
from mrta.solvers.base import (
    ALL_OBJECTIVES,
    Budget,
    SolverOutput,
    check_fraction,
    check_positive,
    default_evaluator,
)


@dataclass(frozen=True)
class PaperACOParams:
    """Parameters of the paper's bi-layer ACO.

    Parameters
    ----------
    ants
        Ants per iteration (``N_ants``).
    iterations
        Iterations (``N_iter``); the time limit may stop the colony earlier.
    alpha
        Pheromone exponent.
    beta
        Heuristic exponent.
    rho
        Evaporation rate in (0, 1).
    q
        Deposit factor ``Q``: each ant adds ``q / C(a)``.
    tau0
        Initial pheromone on both layers.
    epsilon
        Added to distances in the heuristics to avoid division by zero.
    """

    ants: int = 30
    iterations: int = 100
    alpha: float = 1.0
    beta: float = 2.0
    rho: float = 0.1
    q: float = 1.0
    tau0: float = 1.0
    epsilon: float = 1e-6

    def __post_init__(self) -> None:
        check_positive("ants", self.ants)
        check_positive("iterations", self.iterations)
        check_positive("alpha", self.alpha, allow_zero=True)
        check_positive("beta", self.beta, allow_zero=True)
        check_fraction("rho", self.rho)
        check_positive("q", self.q)
        check_positive("tau0", self.tau0)
        check_positive("epsilon", self.epsilon)


@numba.njit(cache=True)
def _sample(weights: np.ndarray, candidates: np.ndarray, num: int, u: float) -> int:
    """Index into ``candidates[:num]`` drawn proportionally to ``weights[cand]``.

    Falls back to a uniform draw when every weight is zero.
    """
    total = 0.0
    for c in range(num):
        total += weights[candidates[c]]
    if total <= 0.0:
        return min(int(u * num), num - 1)
    target = u * total
    acc = 0.0
    for c in range(num):
        acc += weights[candidates[c]]
        if acc >= target:
            return c
    return num - 1


@numba.njit(cache=True)
def _construct(
    w_assign: np.ndarray,
    w_seq: np.ndarray,
    S: np.ndarray,
    T: np.ndarray,
    L_sum: float,
    u_assign: np.ndarray,
    u_seq: np.ndarray,
    robot_of: np.ndarray,
    order: np.ndarray,
    counts: np.ndarray,
    cost: np.ndarray,
) -> None:
    """Build one solution per ant (Algorithm 1, lines 5-22).

    Outputs, per ant ``a``: ``robot_of[a, j]`` the robot of task ``j``;
    ``order[a]`` the tasks robot by robot in driving order; ``counts[a, i]``
    the number of tasks of robot ``i``; ``cost[a]`` the total distance.
    """
    num_ants, m = u_assign.shape
    n = S.shape[0]
    robots = np.arange(n)
    pool = np.empty(m, dtype=np.int64)
    weights = np.empty(m)
    for a in range(num_ants):
        # Assignment layer (eq. 10).
        for i in range(n):
            counts[a, i] = 0
        for j in range(m):
            i = _sample(w_assign[j], robots, n, u_assign[a, j])
            robot_of[a, j] = i
            counts[a, i] += 1
        # Sequencing layer (eqs. 11-12), robot by robot.
        pos = 0
        draw = 0
        total = L_sum
        for i in range(n):
            num = 0
            for j in range(m):
                if robot_of[a, j] == i:
                    pool[num] = j
                    num += 1
            if num == 0:
                continue
            best = 0
            for c in range(1, num):
                if S[i, pool[c]] < S[i, pool[best]]:
                    best = c
            cur = pool[best]
            pool[best] = pool[num - 1]
            num -= 1
            order[a, pos] = cur
            pos += 1
            total += S[i, cur]
            while num > 0:
                for c in range(num):
                    weights[pool[c]] = w_seq[cur, pool[c]]
                c = _sample(weights, pool, num, u_seq[a, draw])
                draw += 1
                nxt = pool[c]
                pool[c] = pool[num - 1]
                num -= 1
                total += T[cur, nxt]
                order[a, pos] = nxt
                pos += 1
                cur = nxt
        cost[a] = total


@numba.njit(cache=True)
def _update(
    tau_assign: np.ndarray,
    tau_seq: np.ndarray,
    robot_of: np.ndarray,
    order: np.ndarray,
    counts: np.ndarray,
    cost: np.ndarray,
    rho: float,
    q: float,
) -> None:
    """Evaporate both layers, then deposit ``q / C(a)`` from every ant (eqs. 13-14)."""
    keep = 1.0 - rho
    tau_assign *= keep
    tau_seq *= keep
    num_ants, m = robot_of.shape
    n = counts.shape[1]
    for a in range(num_ants):
        if not np.isfinite(cost[a]) or cost[a] <= 0.0:
            continue
        d = q / cost[a]
        for j in range(m):
            tau_assign[j, robot_of[a, j]] += d
        pos = 0
        for i in range(n):
            for k in range(counts[a, i] - 1):
                tau_seq[order[a, pos + k], order[a, pos + k + 1]] += d
            pos += counts[a, i]


def _routes(order: np.ndarray, counts: np.ndarray) -> list[list[int]]:
    routes, pos = [], 0
    for c in counts:
        routes.append([int(j) for j in order[pos : pos + c]])
        pos += int(c)
    return routes


def _powered(a: np.ndarray, exponent: float) -> np.ndarray:
    # Skipping the power when it is 0 or 1 is exact and saves most of the time.
    if exponent == 1.0:
        return a
    if exponent == 0.0:
        return np.ones_like(a)
    return np.asarray(np.power(a, exponent))


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the kernels, once per process.

    Called when the solver is created, so that a solve's clock and time limit
    measure the colony and not the loading of compiled code.
    """
    global _warm
    if _warm:
        return
    one = np.ones((1, 1))
    fixed = np.ones((1, 1))
    fixed.setflags(write=False)  # S and T come read-only from CostMatrices
    idx = np.zeros((1, 1), dtype=np.int64)
    _construct(
        one, one, fixed, fixed, 0.0, one * 0.5, one * 0.5, idx, idx.copy(), idx.copy(), np.zeros(1)
    )
    _update(one.copy(), one.copy(), idx, idx, np.ones((1, 1), dtype=np.int64), np.ones(1), 0.1, 1.0)
    _warm = True


_warm = False


class PaperACO:
    """The paper's bi-layer ACO (eqs. 8-14, Algorithm 1), read literally."""

    name: ClassVar[str] = "aco-paper"
    Params: ClassVar[type[PaperACOParams]] = PaperACOParams
    is_stochastic: ClassVar[bool] = True
    objectives: ClassVar[frozenset[str]] = ALL_OBJECTIVES

    def __init__(self) -> None:
        warm_up()

    def solve(
        self,
        costs: CostMatrices,
        params: PaperACOParams,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator | None = None,
        initial: list[list[int]] | None = None,
    ) -> SolverOutput:
        """Run the colony until ``params.iterations`` or the budget ends.

        For an objective other than distance, the cost ``C(a)`` of an ant in
        eq. (14) is that objective's value; a robot never draws a task it
        lacks the skills for. ``initial`` is not used (the paper has no warm start).
        """
        evaluator = default_evaluator(costs, evaluator)
        n, m = costs.num_robots, costs.num_tasks
        if m == 0:
            return SolverOutput([[] for _ in range(n)], 0.0, status="optimal")
        timed = not evaluator.is_distance
        if timed:
            times = rs.time_arrays(evaluator)
        rng = np.random.default_rng(seed)
        S, T = costs.S, costs.T
        L_sum = float(costs.L.sum())
        with np.errstate(divide="ignore"):
            eta_assign_b = _powered(1.0 / (S.T + params.epsilon), params.beta)
            eta_seq_b = _powered(1.0 / (T + params.epsilon), params.beta)
        # An impossible move keeps weight 0 whatever beta is (0**0 would be 1).
        eta_assign_b = np.where(np.isinf(S.T) | ~evaluator.allowed.T, 0.0, eta_assign_b)
        eta_seq_b = np.where(np.isinf(T), 0.0, eta_seq_b)
        tau_assign = np.full((m, n), params.tau0)
        tau_seq = np.full((m, m), params.tau0)
        A = params.ants
        robot_of = np.empty((A, m), dtype=np.int64)
        order = np.empty((A, m), dtype=np.int64)
        counts = np.empty((A, n), dtype=np.int64)
        cost = np.empty(A)
        best_cost = np.inf
        best_routes: list[list[int]] = []
        history: list[float] = []
        status = "feasible"
        for _ in range(params.iterations):
            if budget.exhausted() and best_routes:
                status = "interrupted" if budget.stop_requested else "time_limit"
                break
            w_assign = _powered(tau_assign, params.alpha) * eta_assign_b
            w_seq = _powered(tau_seq, params.alpha) * eta_seq_b
            u_assign = rng.random((A, m))
            u_seq = rng.random((A, m))
            _construct(w_assign, w_seq, S, T, L_sum, u_assign, u_seq, robot_of, order, counts, cost)
            if timed:
                robot = np.array([np.repeat(np.arange(n), c) for c in counts], dtype=np.int64)
                cost[:] = rs.sequence_values(order, robot, S, T, *times)
            a = int(np.argmin(cost))
            if cost[a] < best_cost:
                best_cost = float(cost[a])
                best_routes = _routes(order[a], counts[a])
            history.append(best_cost)
            budget.report(len(history), best_cost)
            _update(tau_assign, tau_seq, robot_of, order, counts, cost, params.rho, params.q)
        if not np.isfinite(best_cost):
            raise NoSolutionError(
                "aco-paper found no plan of finite cost (some moves are impossible); "
                "try more iterations or the milp solver"
            )
        return SolverOutput(
            best_routes,
            evaluator.value(best_routes),
            num_iterations=len(history),
            history=history,
            status=status,
        )
