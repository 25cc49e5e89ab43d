"""Exact MILP with HiGHS and lazily added subtour cuts (solver ``milp``).

Apart from the constant loaded legs ``sum_j L[j]``, the problem is a
multi-depot open asymmetric TSP over the tasks. The model has one binary
variable per *finite* move:

- ``y[i, j]``: robot ``i`` drives from its start to task ``j`` first (cost ``S[i, j]``);
- ``x[j, k]``: task ``k`` follows task ``j`` on the same robot (cost ``T[j, k]``);

and the degree constraints

- every task has exactly one predecessor: ``sum_i y[i, j] + sum_k x[k, j] = 1``;
- every task has at most one successor: ``sum_k x[j, k] <= 1`` (a robot stops
  after its last task: the arc to the implicit sink is free and needs no variable);
- every robot starts at most one route: ``sum_j y[i, j] <= 1``.

An integer solution of these is a set of robot paths plus possibly cycles of
tasks that no robot reaches. Each such cycle ``C`` is cut off by a
Dantzig-Fulkerson-Johnson constraint, added lazily: solve, find the cycles,
add ``sum_{j, k in C} x[j, k] <= |C| - 1`` (or the equivalent, when sparser,
``inflow(C) >= 1``), solve again, until the solution has no cycle. Every round
is warm-started with the best cycle-free plan known so far: the previous
round's solution with its cycles spliced into the robot routes at their
cheapest insertion points.

The time budget is split over the rounds; when it ends, the best cycle-free
plan is returned with status ``"time_limit"`` and the best proven lower bound
(the dual bound of any round is a bound on the optimum, because every round
solves a relaxation). A plan is reported ``"optimal"`` only when HiGHS proved
a cycle-free solution optimal (within ``mip_rel_gap``) or a known plan meets
the lower bound.

That model is for the ``distance`` objective on a fleet where every robot
may do every task. The time objectives (``makespan``, ``delivery``, weighted
sums) and fleets with skills use the models of :mod:`mrta.solvers.milp_fleet`:
set partitioning over enumerated routes for up to ``enumerate_max_tasks``
tasks, an arc-flow model above; both report a proven bound and the same
statuses.

The full pickup-and-delivery model (loads, windows, robot ends and shifts,
or the ``robots`` term) uses the arc model over stops of
:mod:`mrta.solvers.milp_pdptw`, on small instances (about ten tasks).
"""

from __future__ import annotations

import itertools
import math
from typing import ClassVar

import highspy
import numpy as np
from scipy.sparse import csr_matrix  # type: ignore[import-untyped]
from scipy.sparse.csgraph import breadth_first_order  # type: ignore[import-untyped]

from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError, UnreachableError
from mrta.objectives import CostEvaluator
from mrta.solvers.base import (
    ALL_OBJECTIVES,
    Budget,
    SolverOutput,
    default_evaluator,
    usable_initial,
)
from mrta.solvers.greedy import cheapest_insertion, exact_insertion
from mrta.solvers.highs import MILPParams, new_highs
from mrta.solvers.milp_fleet import (
    LABEL_MAX_TASKS,
    check_size,
    solve_fleet,
    solve_labels,
    solve_partition,
)
from mrta.solvers.milp_pdptw import solve_full

_STATUS = highspy.HighsModelStatus


class _Model:
    """The degree-constrained model of one instance, as arrays of arcs.

    Columns ``0 .. ny-1`` are the start arcs ``y`` (robot ``yi`` -> task
    ``yj``), columns ``ny ..`` the task arcs ``x`` (task ``xa`` -> task ``xb``).
    """

    def __init__(self, costs: CostMatrices) -> None:
        S, T = costs.S, costs.T
        n, m = S.shape
        self.n, self.m = n, m
        yi, yj = np.nonzero(np.isfinite(S))
        finite_T = np.isfinite(T)
        np.fill_diagonal(finite_T, False)
        xa, xb = np.nonzero(finite_T)
        self.yi, self.yj, self.xa, self.xb = yi, yj, xa, xb
        self.ny, self.nx = len(yi), len(xa)
        self.cost = np.concatenate([S[yi, yj], T[xa, xb]])
        # Column index of each arc (-1: no such variable).
        self.ycol = np.full((n, m), -1, dtype=np.int64)
        self.ycol[yi, yj] = np.arange(self.ny)
        self.xcol = np.full((m, m), -1, dtype=np.int64)
        self.xcol[xa, xb] = self.ny + np.arange(self.nx)
        # In-arcs of every task (start arcs and task arcs), for inflow cuts.
        in_cols = np.concatenate([np.arange(self.ny), self.ny + np.arange(self.nx)])
        in_head = np.concatenate([yj, xb])
        order = np.argsort(in_head, kind="stable")
        self.in_cols = in_cols[order]
        self.in_tail_task = np.concatenate([np.full(self.ny, -1), xa])[order]
        self.in_start = np.searchsorted(in_head[order], np.arange(m + 1))

    def highs(self, offset: float, params: MILPParams) -> highspy.Highs:
        """A HiGHS instance holding the degree-constrained model."""
        n, m, ny, nx = self.n, self.m, self.ny, self.nx
        num_col = ny + nx
        # Rows: 0..m-1 in-degree (= 1), m..2m-1 task out-degree (<= 1),
        # 2m..2m+n-1 robot out-degree (<= 1). Every column has two entries.
        index = np.empty(2 * num_col, dtype=np.int32)
        index[0 : 2 * ny : 2] = self.yj
        index[1 : 2 * ny : 2] = 2 * m + self.yi
        index[2 * ny :: 2] = self.xb
        index[2 * ny + 1 :: 2] = m + self.xa
        start = np.arange(0, 2 * num_col + 1, 2, dtype=np.int32)[:num_col]
        value = np.ones(2 * num_col)
        row_lower = np.concatenate([np.ones(m), np.zeros(m + n)])
        row_upper = np.ones(2 * m + n)
        h = new_highs()
        h.setOptionValue("output_flag", bool(params.verbose))
        h.setOptionValue("mip_rel_gap", float(params.mip_rel_gap))
        if not params.presolve:
            h.setOptionValue("presolve", "off")
        # Every round starts from a known plan, so HiGHS' feasibility-jump
        # heuristic (which runs before the root LP and cannot be interrupted)
        # only costs time (500-task solves measured 15-40% faster without it).
        h.setOptionValue("mip_heuristic_run_feasibility_jump", False)
        if params.threads:
            h.setOptionValue("threads", int(params.threads))
        h.passModel(
            num_col,
            2 * m + n,
            2 * num_col,
            1,  # column-wise matrix
            1,  # minimise
            offset,
            self.cost,
            np.zeros(num_col),
            np.ones(num_col),
            row_lower,
            row_upper,
            start,
            index,
            value,
            np.ones(num_col, dtype=np.int32),  # all integer
        )
        return h

    def decode(self, col_value: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``first[i]`` (task or -1) and ``succ[j]`` (task or -1) of a 0/1 solution."""
        v = np.asarray(col_value) > 0.5
        first = np.full(self.n, -1, dtype=np.int64)
        succ = np.full(self.m, -1, dtype=np.int64)
        on_y = v[: self.ny]
        first[self.yi[on_y]] = self.yj[on_y]
        on_x = v[self.ny :]
        succ[self.xa[on_x]] = self.xb[on_x]
        return first, succ

    def vector(self, routes: list[list[int]]) -> np.ndarray:
        """The 0/1 column values of the plan ``routes``."""
        v = np.zeros(self.ny + self.nx)
        v[self.columns(routes)] = 1.0
        return v

    def columns(self, routes: list[list[int]]) -> np.ndarray:
        """Column indices of the arcs that ``routes`` use."""
        cols: list[int] = []
        for i, route in enumerate(routes):
            if route:
                cols.append(int(self.ycol[i, route[0]]))
                cols.extend(int(self.xcol[a, b]) for a, b in itertools.pairwise(route))
        return np.asarray(cols, dtype=np.int32)

    def cut(self, cycle: list[int]) -> tuple[float, float, np.ndarray]:
        """Subtour cut of ``cycle`` as ``(lower, upper, columns)``, all coefficients 1."""
        c = np.asarray(cycle, dtype=np.int64)
        k = len(c)
        inner = self.xcol[np.ix_(c, c)].ravel()
        inner = inner[inner >= 0]
        in_c = np.zeros(self.m, dtype=bool)
        in_c[c] = True
        spans = [np.arange(self.in_start[j], self.in_start[j + 1]) for j in c]
        pos = np.concatenate(spans)
        tails = self.in_tail_task[pos]
        outside = (tails < 0) | ~in_c[np.maximum(tails, 0)]
        inflow = self.in_cols[pos[outside]]
        if len(inner) <= len(inflow):
            return -math.inf, float(k - 1), inner
        return 1.0, math.inf, inflow


def _paths_and_cycles(
    first: np.ndarray, succ: np.ndarray
) -> tuple[list[list[int]], list[list[int]]]:
    """Robot routes following ``first``/``succ``, and the cycles left over."""
    seen = np.zeros(len(succ), dtype=bool)

    def walk(j: int) -> list[int]:
        """Follow successors from ``j`` until the end or an already visited task."""
        chain: list[int] = []
        while j >= 0 and not seen[j]:
            seen[j] = True
            chain.append(j)
            j = int(succ[j])
        return chain

    routes = [walk(int(j0)) for j0 in first]
    # What no robot reaches lies on cycles; each unvisited task starts a new one.
    cycles = [walk(int(j0)) for j0 in np.flatnonzero(~seen) if not seen[j0]]
    return routes, cycles


def _insertion_points(
    costs: CostMatrices, routes: list[list[int]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every gap of every route: (robot, position, cost of the arc it replaces).

    The arc replaced at the end of a route is the free arc to the sink.
    """
    robot, pos, old = [], [], []
    for i, route in enumerate(routes):
        for p in range(len(route) + 1):
            robot.append(i)
            pos.append(p)
            if p == len(route):
                old.append(0.0)
            elif p == 0:
                old.append(costs.S[i, route[0]])
            else:
                old.append(costs.T[route[p - 1], route[p]])
    return np.asarray(robot), np.asarray(pos), np.asarray(old)


def repair(costs: CostMatrices, routes: list[list[int]], cycles: list[list[int]]) -> bool:
    """Splice every cycle into ``routes`` (in place) at its cheapest insertion point.

    Each step takes, over all remaining cycles, every way to open a cycle
    (drop one of its arcs) and every gap in the routes, the cheapest one.

    Returns
    -------
    bool
        False if some cycle cannot be inserted with finite-cost moves.
    """
    S, T = costs.S, costs.T
    pending = [list(c) for c in cycles]
    while pending:
        robot, pos, old = _insertion_points(costs, routes)
        prev = np.array(
            [routes[i][p - 1] if p > 0 else -1 for i, p in zip(robot, pos, strict=True)]
        )
        nxt = np.array(
            [routes[i][p] if p < len(routes[i]) else -1 for i, p in zip(robot, pos, strict=True)]
        )
        best = (math.inf, -1, -1, -1)
        for ci, cycle in enumerate(pending):
            c = np.asarray(cycle)
            heads = c  # path after dropping arc (c[t-1] -> c[t]) runs c[t] ... c[t-1]
            tails = np.roll(c, 1)
            dropped = T[tails, heads] if len(c) > 1 else np.zeros(1)
            # enter[g, t]: cost into heads[t] at gap g; leave[g, t]: from tails[t] onward.
            enter = np.where(
                (prev >= 0)[:, None],
                T[np.maximum(prev, 0)[:, None], heads[None, :]],
                S[robot[:, None], heads[None, :]],
            )
            leave = np.where((nxt >= 0)[:, None], T[tails[None, :], np.maximum(nxt, 0)[:, None]], 0)
            delta = enter + leave - old[:, None] - dropped[None, :]
            flat = int(np.argmin(delta))
            if delta.flat[flat] < best[0]:
                gi, ti = divmod(flat, delta.shape[1])
                best = (float(delta.flat[flat]), ci, gi, ti)
        if not math.isfinite(best[0]):
            return False
        _, ci, g, t = best
        cycle = pending.pop(ci)
        path = cycle[t:] + cycle[:t]
        route = routes[int(robot[g])]
        route[int(pos[g]) : int(pos[g])] = path
    return True


class _State:
    """Best plan and bound found so far."""

    def __init__(self) -> None:
        self.routes: list[list[int]] | None = None
        self.cost = math.inf
        self.lower = -math.inf

    def offer(self, costs: CostMatrices, routes: list[list[int]]) -> None:
        c = costs.total_cost(routes)
        if c < self.cost:
            self.cost, self.routes = c, [list(r) for r in routes]


def _check_reachable(costs: CostMatrices) -> None:
    """Raise :class:`UnreachableError` if some task cannot be reached by any robot."""
    S, T = costs.S, costs.T
    finite_T = np.isfinite(T)
    np.fill_diagonal(finite_T, False)
    no_pred = ~np.isfinite(S).any(axis=0) & ~finite_T.any(axis=0)
    if no_pred.any():
        j = int(np.flatnonzero(no_pred)[0])
        raise UnreachableError(
            f"task index {j} cannot be reached: every move to its pickup has infinite cost"
        )
    # Breadth-first search over finite moves from a virtual node linked to every
    # task some robot can start with (node m).
    m = costs.num_tasks
    rows, cols = np.nonzero(finite_T)
    starts = np.flatnonzero(np.isfinite(S).any(axis=0))
    graph = csr_matrix(
        (
            np.ones(len(rows) + len(starts)),
            (np.concatenate([rows, np.full(len(starts), m)]), np.concatenate([cols, starts])),
        ),
        shape=(m + 1, m + 1),
    )
    reached = np.zeros(m + 1, dtype=bool)
    reached[breadth_first_order(graph, m, directed=True, return_predecessors=False)] = True
    reached = reached[:m]
    if not reached.all():
        j = int(np.flatnonzero(~reached)[0])
        raise UnreachableError(
            f"task index {j} cannot be reached from any robot start with finite-cost moves"
        )


class MILP:
    """Exact MILP solved by HiGHS, for every objective (see the module docstring)."""

    name: ClassVar[str] = "milp"
    Params: ClassVar[type[MILPParams]] = MILPParams
    is_stochastic: ClassVar[bool] = False
    objectives: ClassVar[frozenset[str]] = ALL_OBJECTIVES | {"robots"}
    #: Solves the full model (loads, windows, ends) on small instances: :mod:`.milp_pdptw`.
    full_model: ClassVar[bool] = True

    def solve(
        self,
        costs: CostMatrices,
        params: MILPParams,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator | None = None,
        initial: list[list[int]] | None = None,
    ) -> SolverOutput:
        """Solve to proven optimality, or until the budget (or ``max_rounds``) ends.

        Distance on a fleet without skills uses the degree-constrained model
        with lazy subtour cuts; every other case uses the set-partitioning
        model up to ``enumerate_max_tasks`` tasks (over every Pareto-optimal
        order of every subset when makespan and delivery are weighed
        together, up to 10 tasks) and the arc-flow model above
        (:mod:`mrta.solvers.milp_fleet`).

        Raises
        ------
        UnreachableError
            If some task cannot be reached by any robot with finite-cost moves.
        NoSolutionError
            If no plan with finite-cost moves exists, or the budget ended before
            any plan was found.
        """
        evaluator = default_evaluator(costs, evaluator)
        n, m = costs.num_robots, costs.num_tasks
        if evaluator.full or "robots" in evaluator.objective.components:
            return solve_full(
                evaluator,
                budget,
                threads=params.threads,
                verbose=params.verbose,
                mip_rel_gap=params.mip_rel_gap,
            )
        if m == 0:
            return SolverOutput([[] for _ in range(n)], 0.0, status="optimal", lower_bound=0.0)
        _check_reachable(costs)
        start = usable_initial(initial, evaluator)
        if evaluator.is_distance:
            if start is None and params.warm_start:
                start = cheapest_insertion(costs)
            out = _solve_distance(costs, params, budget, start)
            w = evaluator.w_distance
            if w != 1.0:  # a scaled distance objective
                out.cost = evaluator.value(out.routes)
                out.history = [w * c for c in out.history]
                out.lower_bound = None if out.lower_bound is None else w * out.lower_bound
            return out
        both = evaluator.w_makespan > 0 and evaluator.w_delivery > 0
        if m > params.enumerate_max_tasks or (both and m > LABEL_MAX_TASKS):
            check_size(evaluator)
            run = solve_fleet
        else:
            run = solve_labels if both else solve_partition
        starts = [start]
        if params.warm_start:
            starts.append(exact_insertion(evaluator, budget)[0])
        found = run(evaluator, params, budget, starts)
        return SolverOutput(
            found.routes,
            evaluator.value(found.routes),
            num_iterations=found.runs,
            history=[found.value],
            status=found.status,
            lower_bound=found.lower_bound,
        )


#: Seconds HiGHS takes per column of the distance model to return after an interrupt
#: (measured: 2.2 s for the 2.25 million columns of 15 robots x 1500 tasks).
STOP_S_PER_COLUMN = 1e-6


def _solve_distance(
    costs: CostMatrices, params: MILPParams, budget: Budget, start: list[list[int]] | None
) -> SolverOutput:
    """The distance model with lazy subtour cuts (see the module docstring)."""
    model = _Model(costs)
    L_sum = float(costs.L.sum())
    h = model.highs(L_sum, params)

    all_cols = np.arange(model.ny + model.nx, dtype=np.int32)
    # HiGHS needs a while to return after an interrupt on a large model: stop that much early
    limit = budget.time_limit
    slack = min(STOP_S_PER_COLUMN * len(all_cols), 0.1 * limit) if limit is not None else 0.0

    def interrupt(event: highspy.HighsCallbackEvent) -> None:
        if budget.exhausted() or (slack > 0 and budget.remaining() <= slack):
            event.interrupt()

    h.cbMipInterrupt.subscribe(interrupt)
    h.cbSimplexInterrupt.subscribe(interrupt)
    state = _State()
    state.lower = _trivial_bound(costs)
    if start is not None:
        state.offer(costs, start)
    history: list[float] = []
    rounds = 0
    status = "feasible"
    while True:
        if state.routes is not None and state.cost <= _tolerance(state.lower, params):
            status = "optimal"
            break
        remaining = budget.remaining() - slack
        if remaining <= 0.0:
            status = "interrupted" if budget.stop_requested else "time_limit"
            break
        if rounds >= params.max_rounds:
            break
        # HiGHS' clock runs on over successive runs of one instance.
        h.setOptionValue("time_limit", h.getRunTime() + remaining)
        if state.routes is not None:
            # A complete 0/1 vector: HiGHS only checks it (a partial one it
            # would try to complete with a sub-MIP).
            h.setSolution(len(all_cols), all_cols, model.vector(state.routes))
        h.run()
        rounds += 1
        ms = h.getModelStatus()
        if ms == highspy.HighsModelStatus.kInfeasible:
            # Every cut keeps every cycle-free plan, so no plan exists at all.
            raise NoSolutionError(
                "milp: no plan covers every task with finite-cost moves "
                "(the instance is infeasible)"
            )
        stopped = ms in (_STATUS.kTimeLimit, _STATUS.kInterrupt)
        if ms != highspy.HighsModelStatus.kOptimal and not stopped:
            if state.routes is None:
                raise NoSolutionError(
                    f"milp: HiGHS ended with status {h.modelStatusToString(ms)!r} and no plan"
                )
            break  # keep the best plan, status "feasible"
        info = h.getInfo()
        if math.isfinite(info.mip_dual_bound):
            state.lower = max(state.lower, float(info.mip_dual_bound))
        if info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible:
            first, succ = model.decode(np.asarray(h.getSolution().col_value))
            routes, cycles = _paths_and_cycles(first, succ)
            if not cycles and not stopped:
                state.offer(costs, routes)
                history.append(state.cost)
                status = "optimal"
                break
            for cycle in cycles:
                lo, up, cut = model.cut(cycle)
                h.addRow(lo, up, len(cut), cut.astype(np.int32), np.ones(len(cut)))
            if repair(costs, routes, cycles):
                state.offer(costs, routes)
        history.append(state.cost)
        budget.report(rounds, state.cost)
        if stopped:
            status = "interrupted" if budget.stop_requested else "time_limit"
            break
    if state.routes is None:
        raise NoSolutionError(
            f"milp: the time limit ended after {rounds} round(s) before any plan was found; "
            "allow more time"
        )
    lower = min(state.lower, state.cost)
    if status == "optimal" and state.cost - lower > _PROVEN_GAP * max(1.0, abs(state.cost)):
        status = "feasible"  # optimal only within a loose mip_rel_gap: not proven
    return SolverOutput(
        state.routes,
        costs.total_cost(state.routes),
        num_iterations=rounds,
        history=history,
        status=status,
        lower_bound=lower,
    )


#: Relative gap up to which a plan is reported as proven optimal.
_PROVEN_GAP = 1e-6


def _trivial_bound(costs: CostMatrices) -> float:
    """Loaded legs plus, for every task, its cheapest way in: a bound on any plan."""
    T = np.array(costs.T)
    np.fill_diagonal(T, np.inf)
    cheapest_in = np.minimum(costs.S.min(axis=0), T.min(axis=0))
    return float(costs.L.sum() + cheapest_in.sum())


def _tolerance(lower: float, params: MILPParams) -> float:
    """Largest cost that counts as meeting the lower bound ``lower``."""
    if not math.isfinite(lower):
        return -math.inf
    return lower + max(1e-9, params.mip_rel_gap * abs(lower))


__all__ = ["MILP", "MILPParams", "repair"]
