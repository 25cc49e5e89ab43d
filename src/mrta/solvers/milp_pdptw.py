"""The exact model of the full pickup-and-delivery problem (``milp`` on loads, windows, ends).

A three-index arc model over stops, solved by HiGHS, for small instances
(about ten tasks; larger ones are refused, see :data:`FULL_MAX_TASKS`). For
every robot ``k`` the nodes are its start ``s``, every pickup ``j`` and
drop-off ``m + j`` it may serve, and its end ``e`` (a free leg on an open
route). Variables:

- ``x[k, a, b]`` (binary): robot ``k`` drives from node ``a`` to node ``b``;
- ``y[k]`` (binary): robot ``k`` is used;
- ``t[k, a]``: when service at ``a`` starts (at ``e``: the robot's finish);
- ``q[k, a]``: the load on board after ``a``;
- ``u[k, a]``: the position of ``a`` on the route (order constraints that
  cut cycles even where legs and services take no time);
- ``c[j]``: completion of task ``j``'s drop-off (only for ``delivery``);
- ``z``: the makespan (only for ``makespan``).

Constraints: every pickup is left once by one robot, which also leaves its
drop-off (pairing); flow is conserved; a used robot leaves its start once and
reaches its end once; ``t`` follows each arc by the leg's time and the
service (``t[k, b] >= t[k, a] + service[a] + D[a, b] / v_k - M (1 - x)``),
lies in the windows and ends by the shift's end; each drop-off comes after
its pickup; ``q`` follows each arc by the demand and stays within the
capacity. Arcs that no plan can use (into a start, out of an end, a pickup
straight to the end, a drop-off before its own pickup, a leg that cannot
meet the next window even leaving at once) get no variable.

Identical robots (same start, end, speed, capacity, shift, ready time and
skills) are interchangeable: at most ``m`` of each kind are modelled, and
``y`` is ordered within a kind, which removes the symmetric copies.

A lexicographic objective (``robots,distance``) is solved level by level:
minimise the first level, fix it at its optimum, minimise the next.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import highspy
import numpy as np

from mrta.errors import InputError, NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers.base import Budget, SolverOutput

#: Most tasks the full model is built for; above it ``milp`` refuses (arc count grows as m^2 n).
FULL_MAX_TASKS = 14
#: Most arc variables of the full model.
FULL_MAX_ARCS = 60_000

_STATUS = highspy.HighsModelStatus


@dataclass
class _Builder:
    """Columns and rows of a MILP, passed to HiGHS in one go."""

    cost: list[float] = field(default_factory=list)
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    integer: list[int] = field(default_factory=list)
    rows: list[tuple[float, float, list[int], list[float]]] = field(default_factory=list)

    def var(self, lo: float, up: float, *, cost: float = 0.0, binary: bool = False) -> int:
        self.cost.append(cost)
        self.lower.append(lo)
        self.upper.append(up)
        if binary:
            self.integer.append(len(self.cost) - 1)
        return len(self.cost) - 1

    def row(self, lo: float, up: float, idx: Sequence[int], val: Sequence[float]) -> None:
        self.rows.append((lo, up, list(idx), list(val)))

    def highs(self, threads: int, verbose: bool) -> highspy.Highs:
        h = highspy.Highs()  # type: ignore[no-untyped-call]
        h.setOptionValue("output_flag", bool(verbose))
        if threads:
            h.setOptionValue("threads", threads)
        n = len(self.cost)
        h.addVars(n, np.array(self.lower), np.array(self.upper))
        h.changeColsCost(n, np.arange(n, dtype=np.int32), np.array(self.cost))
        if self.integer:
            ints = np.array(self.integer, dtype=np.int32)
            kind = np.full(len(ints), highspy.HighsVarType.kInteger)
            h.changeColsIntegrality(len(ints), ints, kind)
        for lo, up, idx, val in self.rows:
            h.addRow(lo, up, len(idx), np.array(idx, dtype=np.int32), np.array(val))
        return h


def _distances(ev: CostEvaluator) -> np.ndarray:
    """The stop matrix: ``costs.D``, or in the classic model the legs ``S``, ``T``, ``L`` allow."""
    c = ev.costs
    if c.D is not None:
        return np.asarray(c.D, dtype=float)
    n, m = c.num_robots, c.num_tasks
    D = np.full((2 * m + 2 * n, 2 * m + 2 * n), np.inf)
    D[np.arange(m), m + np.arange(m)] = c.L
    D[m : 2 * m, :m] = c.T
    D[m + np.arange(m), np.arange(m)] = np.inf  # its own pickup again: never
    D[2 * m : 2 * m + n, :m] = c.S
    D[m : 2 * m, 2 * m + n :] = 0.0  # open routes: the end is free
    return D


def _kinds(ev: CostEvaluator) -> list[list[int]]:
    """Robots grouped by everything that tells them apart."""
    c = ev.costs
    n, m = c.num_robots, c.num_tasks
    D = _distances(ev)
    groups: dict[tuple[object, ...], list[int]] = {}
    for k in range(n):
        key = (
            D[2 * m + k].tobytes(),
            D[:, 2 * m + n + k].tobytes(),
            float(ev.speed[k]),
            float(ev.capacity[k]),
            float(ev.depart[k]),
            float(ev.shift[k, 1]),
            ev.allowed[k].tobytes(),
        )
        groups.setdefault(key, []).append(k)
    return list(groups.values())


def check_full_size(ev: CostEvaluator, max_tasks: int = FULL_MAX_TASKS) -> None:
    """Refuse an instance too large for the full model, in one line."""
    m = ev.costs.num_tasks
    if m > max_tasks:
        raise InputError(
            f"milp proves the full model (loads, windows, ends) on small instances only: "
            f"{m} tasks is more than its limit of {max_tasks}; use aco for larger ones"
        )


def solve_full(
    ev: CostEvaluator,
    budget: Budget,
    *,
    threads: int = 0,
    verbose: bool = False,
    mip_rel_gap: float = 1e-6,
) -> SolverOutput:
    """Solve the full model exactly (see the module docstring); stops as nodes of ``D``.

    Raises
    ------
    InputError
        If the instance is too large (:func:`check_full_size`).
    NoSolutionError
        If no plan keeps every window, capacity and shift, or the budget
        ended before HiGHS found one.
    """
    check_full_size(ev)
    c = ev.costs
    n, m = c.num_robots, c.num_tasks
    if m == 0:
        empty: list[list[int]] = [[] for _ in range(n)]
        return SolverOutput(empty, ev.value(empty), status="optimal", lower_bound=0.0, stops=empty)
    D = _distances(ev)
    kinds = [kind[:m] for kind in _kinds(ev)]
    robots = sorted(k for kind in kinds for k in kind)
    demand = np.asarray(ev.demand, dtype=float)
    service = np.concatenate([ev.pickup_service, ev.dropoff_service])
    early = np.concatenate([ev.pickup_window[:, 0], ev.dropoff_window[:, 0]])
    late = np.concatenate([ev.pickup_window[:, 1], ev.dropoff_window[:, 1]])
    vmin = float(ev.speed[robots].min())
    finite_out = np.where(np.isfinite(D), D, 0.0).max(axis=1)
    horizon = (
        float(ev.depart[robots].max())
        + float(early.max())
        + float(service.sum())
        + float(finite_out.sum()) / vmin
        + 1.0
    )
    late = np.minimum(late, horizon)

    b = _Builder()
    arcs: dict[int, dict[tuple[int, int], int]] = {}
    y: dict[int, int] = {}
    t: dict[tuple[int, int], int] = {}
    q: dict[tuple[int, int], int] = {}
    u: dict[tuple[int, int], int] = {}
    serve = {k: [j for j in range(m) if ev.allowed[k, j]] for k in robots}
    for k in robots:
        y[k] = b.var(0.0, 1.0, binary=True)
        v = float(ev.speed[k])
        s, e = 2 * m + k, 2 * m + n + k
        shift_end = min(float(ev.shift[k, 1]), horizon)
        nodes = [j for j in serve[k]] + [m + j for j in serve[k]]
        t[k, s] = b.var(float(ev.depart[k]), float(ev.depart[k]))
        t[k, e] = b.var(0.0, shift_end)
        for a in nodes:
            t[k, a] = b.var(float(early[a]), float(late[a]))
            j = a % m
            lo, up = (demand[j], ev.capacity[k]) if a < m else (0.0, ev.capacity[k] - demand[j])
            if up < lo - 1e-12:
                raise NoSolutionError(f"milp: task index {j} does not fit robot index {k}")
            q[k, a] = b.var(float(lo), float(max(lo, up)))
            u[k, a] = b.var(1.0, float(2 * m))
        arcs[k] = {}
        for a in [s, *nodes]:
            for z in [*nodes, e]:
                if a == z or (a == s and z == e):
                    continue
                if a == s and z >= m:  # a drop-off first
                    continue
                if a < m and z == e:  # a pickup last
                    continue
                if m <= a < 2 * m and z == a - m:  # back to its own pickup
                    continue
                if not math.isfinite(D[a, z]):
                    continue
                ta = float(ev.depart[k]) if a == s else float(early[a]) + float(service[a])
                if a != s and z != e and ta + D[a, z] / v > late[z] + 1e-9:
                    continue
                arcs[k][a, z] = b.var(0.0, 1.0, binary=True)
    num_arcs = sum(len(a) for a in arcs.values())
    if num_arcs > FULL_MAX_ARCS:
        raise InputError(
            f"milp: the full model of this instance needs {num_arcs} arc variables, more than "
            f"its limit of {FULL_MAX_ARCS}; use aco for larger instances"
        )

    # pairing and covering: each pickup left once (by some robot); its drop-off left by the same
    for j in range(m):
        idx = [x for k in robots for (a, _), x in arcs[k].items() if a == j]
        b.row(1.0, 1.0, idx, [1.0] * len(idx))
        for k in robots:
            if j not in serve[k]:
                continue
            out_p = [x for (a, _), x in arcs[k].items() if a == j]
            out_d = [x for (a, _), x in arcs[k].items() if a == m + j]
            b.row(0.0, 0.0, out_p + out_d, [1.0] * len(out_p) + [-1.0] * len(out_d))
    for k in robots:
        s, e = 2 * m + k, 2 * m + n + k
        v = float(ev.speed[k])
        out_s = [x for (a, _), x in arcs[k].items() if a == s]
        b.row(0.0, 0.0, [*out_s, y[k]], [1.0] * len(out_s) + [-1.0])
        in_e = [x for (_, z), x in arcs[k].items() if z == e]
        b.row(0.0, 0.0, [*in_e, y[k]], [1.0] * len(in_e) + [-1.0])
        nodes = [j for j in serve[k]] + [m + j for j in serve[k]]
        for a in nodes:
            ins = [x for (_, z), x in arcs[k].items() if z == a]
            outs = [x for (z, _), x in arcs[k].items() if z == a]
            b.row(0.0, 0.0, ins + outs, [1.0] * len(ins) + [-1.0] * len(outs))
        for (a, z), x in arcs[k].items():
            leg = float(D[a, z]) / v + (0.0 if a == s else float(service[a]))
            ta_up = float(ev.depart[k]) if a == s else float(late[a])
            tz_lo = 0.0 if z == e else float(early[z])
            big = max(0.0, ta_up + leg - tz_lo)
            # t[z] - t[a] - big * x >= leg - big
            b.row(leg - big, math.inf, [t[k, z], t[k, a], x], [1.0, -1.0, -big])
            if a != s and z != e:
                dq = float(demand[z % m]) if z < m else -float(demand[z % m])
                capk = float(ev.capacity[k])
                bq = capk + abs(dq)
                b.row(dq - bq, math.inf, [q[k, z], q[k, a], x], [1.0, -1.0, -bq])
                b.row(1.0 - 2 * m, math.inf, [u[k, z], u[k, a], x], [1.0, -1.0, -2.0 * m])
        for j in serve[k]:  # the drop-off after its pickup, when this robot does the task
            outs = [x for (a, _), x in arcs[k].items() if a == j]
            gap = float(service[j]) + float(D[j, m + j]) / v
            big = max(0.0, float(late[j]) + gap - float(early[m + j]))
            idx = [t[k, m + j], t[k, j], *outs]
            b.row(gap - big, math.inf, idx, [1.0, -1.0] + [-big] * len(outs))
    for kind in kinds:  # identical robots: use them in order
        for k1, k2 in itertools.pairwise(kind):
            b.row(0.0, math.inf, [y[k1], y[k2]], [1.0, -1.0])

    # objective terms as (index, coefficient) lists
    term_dist = [(x, float(D[a, z])) for k in robots for (a, z), x in arcs[k].items()]
    term_robots = [(y[k], 1.0) for k in robots]
    term_mk: list[tuple[int, float]] = []
    term_del: list[tuple[int, float]] = []
    names = ev.objective.levels or tuple(ev.objective.weights)
    if "makespan" in names:
        zvar = b.var(0.0, horizon)
        for k in robots:
            b.row(0.0, math.inf, [zvar, t[k, 2 * m + n + k]], [1.0, -1.0])
        term_mk = [(zvar, 1.0)]
    if "delivery" in names:
        for j in range(m):
            cj = b.var(0.0, horizon + float(service[m + j]))
            term_del.append((cj, 1.0))
            for k in robots:
                if j not in serve[k]:
                    continue
                outs = [x for (a, _), x in arcs[k].items() if a == j]
                big = horizon + float(service[m + j])
                # c_j >= t[k, m+j] + service - big * (1 - visited)
                b.row(
                    float(service[m + j]) - big,
                    math.inf,
                    [cj, t[k, m + j], *outs],
                    [1.0, -1.0] + [-big] * len(outs),
                )
    terms = {
        "distance": term_dist,
        "robots": term_robots,
        "makespan": term_mk,
        "delivery": term_del,
    }
    h = b.highs(threads, verbose)
    h.setOptionValue("mip_rel_gap", mip_rel_gap)

    def interrupt(event: highspy.HighsCallbackEvent) -> None:
        if budget.exhausted():
            event.interrupt()

    h.cbMipInterrupt.subscribe(interrupt)
    ncols = len(b.cost)
    if ev.objective.levels:
        stages = [[(name, 1.0)] for name in ev.objective.levels]
    else:
        stages = [list(ev.objective.weights.items())]
    status = "optimal"
    lower: float | None = None
    solution: np.ndarray | None = None
    for depth, stage in enumerate(stages):
        cost = np.zeros(ncols)
        for name, w in stage:
            for col, coef in terms[name]:
                cost[col] += w * coef
        h.changeColsCost(ncols, np.arange(ncols, dtype=np.int32), cost)
        remaining = budget.remaining()
        if remaining <= 0:
            status = "interrupted" if budget.stop_requested else "time_limit"
            break
        h.setOptionValue("time_limit", h.getRunTime() + min(remaining, 1e9))
        h.run()
        ms = h.getModelStatus()
        if ms == _STATUS.kInfeasible:
            raise NoSolutionError(
                "milp: no plan keeps every window, capacity and shift end (the instance is "
                "infeasible)"
            )
        info = h.getInfo()
        if info.primal_solution_status != highspy.SolutionStatus.kSolutionStatusFeasible:
            if solution is None:
                raise NoSolutionError(
                    "milp: the time limit ended before HiGHS found a plan of the full model; "
                    "allow more time"
                )
            status = "time_limit"
            break
        solution = np.asarray(h.getSolution().col_value)
        if ms != _STATUS.kOptimal:
            status = "interrupted" if budget.stop_requested else "time_limit"
            if depth == 0 and math.isfinite(info.mip_dual_bound):
                lower = float(info.mip_dual_bound)
            break
        value = float(cost @ solution)
        if depth == 0:
            lower = float(info.mip_dual_bound) if math.isfinite(info.mip_dual_bound) else value
        if depth < len(stages) - 1:  # fix this level at its optimum (with a small tolerance)
            nz = np.flatnonzero(cost)
            tol = 1e-6 * max(1.0, abs(value))
            h.addRow(-math.inf, value + tol, len(nz), nz.astype(np.int32), cost[nz])
    assert solution is not None
    stops = _decode(solution, arcs, robots, n, m)
    routes = [[a for a in r if a < m] for r in stops]
    value = ev.stop_value(stops) if ev.full else ev.value(routes)
    if status == "optimal" or lower is None:
        lower = value if status == "optimal" else None
    return SolverOutput(
        routes,
        value,
        num_iterations=len(stages),
        history=[value],
        status=status,
        lower_bound=None if lower is None else min(lower, value),
        stops=stops,
    )


def _decode(
    solution: np.ndarray,
    arcs: dict[int, dict[tuple[int, int], int]],
    robots: list[int],
    n: int,
    m: int,
) -> list[list[int]]:
    """Stop routes (nodes of ``D``) from the arc values."""
    stops: list[list[int]] = [[] for _ in range(n)]
    for k in robots:
        succ = {a: z for (a, z), x in arcs[k].items() if solution[x] > 0.5}
        s, e = 2 * m + k, 2 * m + n + k
        node = succ.get(s)
        while node is not None and node != e:
            stops[k].append(node)
            node = succ.get(node)
    return stops


__all__ = ["FULL_MAX_ARCS", "FULL_MAX_TASKS", "check_full_size", "solve_full"]
