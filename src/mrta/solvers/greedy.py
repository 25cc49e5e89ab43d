"""Cheapest feasible insertion, a cheap deterministic baseline (solver ``greedy``).

Start with every robot idle. At each step, over every unassigned task ``u``
and every gap of every route (after the robot's start or after one of its
tasks), compute the increase in empty travel of inserting ``u`` there (its
loaded leg ``L[u]`` is the same wherever it goes, so it is left out):

- after node ``p`` with successor ``q``: ``c(p, u) + T[u, q] - c(p, q)``;
- after the last node ``p`` of a route: ``c(p, u)``,

where ``c(p, u)`` is ``S[i, u]`` when ``p`` is the start of robot ``i`` and
``T[p, u]`` when ``p`` is a task. Insert the cheapest (task, gap) pair, ties
going to the lowest task and then the lowest gap index. Moves of infinite cost
are never used; with many of them the construction can get stuck (no
remaining task fits anywhere) even though a plan exists, which raises
:class:`~mrta.errors.NoSolutionError` (the ``milp`` solver finds such plans).

Every node (robot start or task) owns exactly one gap, the one after it, so
the insertion costs are kept in a ``tasks x nodes`` matrix; an insertion
changes two of its columns, and only tasks whose best gap was the changed one
are rescanned. 1000 tasks and 50 robots take well under a second.

For the time objectives (``makespan``, ``delivery``, weighted sums) and
fleets with skills the same rule runs on the exact objective instead of
the distance (:func:`mrta.solvers.route_search.insert_tasks`): each step
inserts the task whose best insertion raises the objective least, on a robot
allowed to do it. That costs O(tasks x plan) per step; the clock is checked
every few steps, and when it runs out the remaining tasks are inserted in
index order, each at its best place, so a plan always comes back.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers import engine
from mrta.solvers import route_search as rs
from mrta.solvers.base import ALL_OBJECTIVES, Budget, SolverOutput, default_evaluator

#: Insertions between two looks at the clock.
CHECK_EVERY = 16


@dataclass(frozen=True)
class GreedyParams:
    """The greedy insertion has no parameters."""


def cheapest_insertion(costs: CostMatrices, budget: Budget | None = None) -> list[list[int]] | None:
    """Routes built by cheapest feasible insertion, or ``None`` if it gets stuck.

    It gets stuck when no remaining task can be inserted anywhere with
    finite-cost moves. With a ``budget``, the clock is checked every
    :data:`CHECK_EVERY` insertions; once it is exhausted, the tasks left are
    appended one by one where that is cheapest (:func:`append_rest`).
    """
    built = _insert(costs, budget)
    return None if built is None else built[0]


def _insert(costs: CostMatrices, budget: Budget | None) -> tuple[list[list[int]], bool] | None:
    """:func:`cheapest_insertion`, and whether the budget cut it short."""
    S, T = costs.S, costs.T
    n, m = S.shape
    if m == 0:
        return [[] for _ in range(n)], False
    if budget is not None and (
        budget.exhausted() or budget.remaining() < _table_seconds(m, n)
    ):  # no time for the tasks x nodes tables
        routes: list[list[int]] = [[] for _ in range(n)]
        return (routes, True) if append_rest(costs, routes, np.ones(m, dtype=bool)) else None
    # Nodes 0..n-1 are robot starts, n..n+m-1 tasks; succ is -1 at a route's end.
    succ = np.full(n + m, -1, dtype=np.int64)
    robot_of = np.full(n + m, -1, dtype=np.int64)
    robot_of[:n] = np.arange(n)
    # enter[p, u]: cost from node p to task u (rows: robots, then tasks).
    enter = np.vstack([S, T])
    np.fill_diagonal(enter[n:], np.inf)
    # delta[u, p]: cost of inserting task u in the gap after node p (inf: inactive).
    delta = np.full((m, n + m), np.inf)
    delta[:, :n] = S.T
    unassigned = np.ones(m, dtype=bool)
    best_gap = np.argmin(delta, axis=1)
    best = delta[np.arange(m), best_gap]

    def gap_column(p: int) -> np.ndarray:
        q = int(succ[p])
        col: np.ndarray = enter[p].copy()
        if q >= 0:
            col += T[:, q - n] - enter[p, q - n]
        return col

    for step in range(m):
        if budget is not None and step % CHECK_EVERY == 0 and budget.exhausted():
            routes = _routes(succ, n)
            return (routes, True) if append_rest(costs, routes, unassigned) else None
        cand = np.where(unassigned, best, np.inf)
        u = int(np.argmin(cand))
        if not np.isfinite(cand[u]):
            return None
        p = int(best_gap[u])
        node = n + u
        unassigned[u] = False
        succ[node] = succ[p]
        succ[p] = node
        robot_of[node] = robot_of[p]
        delta[u, :] = np.inf
        rest = unassigned
        delta[rest, p] = gap_column(p)[rest]
        delta[rest, node] = gap_column(node)[rest]
        stale = rest & (best_gap == p)
        improved = rest & ~stale
        for col in (p, node):
            better = improved & (delta[:, col] < best)
            best[better] = delta[better, col]
            best_gap[better] = col
        if stale.any():
            rows = np.flatnonzero(stale)
            best_gap[rows] = np.argmin(delta[rows], axis=1)
            best[rows] = delta[rows, best_gap[rows]]
    return _routes(succ, n), False


def _routes(succ: np.ndarray, n: int) -> list[list[int]]:
    """The routes of the successor links (task ``j`` is node ``n + j``)."""
    routes: list[list[int]] = []
    for i in range(n):
        route, j = [], int(succ[i])
        while j >= 0:
            route.append(j - n)
            j = int(succ[j])
        routes.append(route)
    return routes


#: Seconds per cell to build the two ``(m, n + m)`` tables of :func:`_insert`:
#: filling fresh memory dominates (4.6 s for 10 000 tasks x 100 robots on the
#: development machine, 1.0e8 cells).
TABLE_SECONDS_PER_CELL = 4.6e-8


def _table_seconds(m: int, n: int) -> float:
    """Estimated seconds to build the tables of :func:`_insert` for ``m`` tasks, ``n`` robots."""
    return TABLE_SECONDS_PER_CELL * m * (n + m)


def append_rest(costs: CostMatrices, routes: list[list[int]], todo: np.ndarray) -> bool:
    """Append the tasks marked in ``todo`` to ``routes``, each where that is cheapest.

    Tasks go in index order, each to the end of the route whose last stop
    (or robot start) is nearest to its pickup: ``O(n)`` per task, so it
    finishes quickly when the time is up. False if some task cannot be
    appended with a finite-cost move.
    """
    S, T = costs.S, costs.T
    last = np.array([route[-1] if route else -1 for route in routes], dtype=np.int64)
    at_start = last < 0
    for u in np.flatnonzero(todo).tolist():
        enter = np.where(at_start, S[:, u], T[np.maximum(last, 0), u])
        i = int(np.argmin(enter))
        if not np.isfinite(enter[i]):
            return False
        routes[i].append(u)
        last[i] = u
        at_start[i] = False
    return True


class Greedy:
    """Cheapest feasible insertion over all robots and positions."""

    name: ClassVar[str] = "greedy"
    Params: ClassVar[type[GreedyParams]] = GreedyParams
    is_stochastic: ClassVar[bool] = False
    objectives: ClassVar[frozenset[str]] = ALL_OBJECTIVES | {"robots"}
    #: Solves the full model (loads, windows, ends) by cheapest feasible pair insertion.
    full_model: ClassVar[bool] = True

    def solve(
        self,
        costs: CostMatrices,
        params: GreedyParams,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator | None = None,
        initial: list[list[int]] | None = None,
    ) -> SolverOutput:
        """Build one plan by cheapest insertion (the seed and ``initial`` are not used).

        When the budget runs out, the tasks not yet inserted are appended
        where cheapest and the status is ``"time_limit"``.

        Raises
        ------
        NoSolutionError
            If some task cannot be inserted with finite-cost moves.
        """
        evaluator = default_evaluator(costs, evaluator)
        if engine.uses_engine(evaluator):
            return engine.greedy_full(evaluator)
        status = "feasible"
        if evaluator.is_distance:
            built = _insert(costs, budget)
            routes = None if built is None else built[0]
            if built is not None and built[1]:
                status = "interrupted" if budget.stop_requested else "time_limit"
        else:
            routes, status = exact_insertion(evaluator, budget)
        if routes is None or not evaluator.feasible(routes):
            raise NoSolutionError(
                "greedy: some task cannot be inserted into any route with finite-cost moves"
            )
        cost = evaluator.value(routes)
        return SolverOutput(routes, cost, num_iterations=1, history=[cost], status=status)


#: Most of the time left that global cheapest insertion may take (estimated
#: as it goes); beyond it, the tasks left are inserted in index order.
CHEAPEST_SHARE = 0.25


def exact_insertion(
    evaluator: CostEvaluator,
    budget: Budget | None = None,
    arrays: rs.KernelArrays | None = None,
) -> tuple[list[list[int]], str]:
    """Global cheapest insertion priced by ``evaluator``'s objective; routes and status.

    Each step of global cheapest insertion prices every task left at every
    position of the plan, so finishing it costs about
    ``c (P left**2 / 2 + left**3 / 6)`` with ``P`` positions now and a price
    ``c`` per task and position that each step measures. Once that estimate
    exceeds :data:`CHEAPEST_SHARE` of the time left in ``budget`` (thousands
    of tasks with a time limit of seconds), the tasks left are inserted one by
    one in index order, each where it raises the objective least, so the
    solver keeps most of its time for improving the plan. When ``budget``
    runs out, the same happens with status ``"time_limit"`` (or
    ``"interrupted"``). ``arrays`` are the evaluator's
    :func:`~mrta.solvers.route_search.kernel_arrays` if the caller has them
    already.
    """
    n, m = evaluator.costs.num_robots, evaluator.costs.num_tasks
    if arrays is None:
        arrays = rs.kernel_arrays(evaluator)
    R, K = rs.to_arrays([[] for _ in range(n)], n, m)
    tasks = np.arange(m, dtype=np.int64)
    status = "feasible"
    chunk = max(1, 200_000 // max(1, m * max(1, m // n)))
    cheapest = True
    while (left := int((tasks >= 0).sum())) > 0:
        if cheapest and budget is not None and budget.exhausted():
            cheapest = False
            status = "interrupted" if budget.stop_requested else "time_limit"
        steps = min(chunk, left) if cheapest else left
        began = time.perf_counter()
        if rs.insert_tasks(R, K, tasks, cheapest, steps, *arrays) == 0:
            break
        if cheapest and budget is not None:
            positions = n + m - left  # route ends and tasks placed, before this step
            price = (time.perf_counter() - began) / (steps * left * positions)
            left -= steps
            rest = price * (positions * left * left / 2 + left**3 / 6)
            cheapest = rest <= CHEAPEST_SHARE * budget.remaining()
    return rs.from_arrays(R, K), status
