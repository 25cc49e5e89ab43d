"""Exact MILP for the time objectives and for heterogeneous fleets.

Used by :class:`mrta.solvers.milp.MILP` whenever the objective is not plain
distance on an unrestricted fleet (that case keeps its own faster model).
All data come from a :class:`~mrta.objectives.CostEvaluator`: distances
``S``, ``T``, ``L``, robot speeds ``v`` and ``ready`` times, service times
and the ``allowed`` (robot, task) mask of skills. Two models:

- up to ``enumerate_max_tasks`` tasks, set partitioning over every robot's
  best route through every subset of its tasks (:class:`RouteColumns`,
  :func:`solve_partition`; its LP bound is far tighter);
- otherwise the arc-flow model below (:class:`FleetModel`, :func:`solve_fleet`).

Both accept *caps*, upper bounds on objective components (the epsilon
constraints of :mod:`mrta.pareto`).

The arc-flow model has one pair of variables per finite, allowed move (an *arc*):

- ``x[a]`` (binary): the arc is driven. Start arcs ``(i, -> k)`` always
  carry their robot ``i``. Task arcs ``(j -> k)`` carry a robot index too
  (*robot-indexed* model) when the objective has a makespan term, speeds
  differ or skills restrict; otherwise (delivery on a uniform fleet) one
  task arc serves every robot, since its duration is the same for all.
- ``f[a]`` (continuous, ``x[a] <= f[a] <= U x[a]``): the number of drop-offs
  still to come from the head of the arc on, itself included (a single
  commodity flow in the manner of Gavish and Graves). Each task served
  consumes one unit, which rules out subtours: a cycle that no robot enters
  cannot lose a unit at every task.
- ``z`` (makespan objectives only): ``z >= `` finish time of every robot.

The finish time of robot ``i`` is linear in its arcs: an arc into task
``k`` takes ``tau[a] = leg / v_i + pickup_service[k] + L[k] / v_i +
dropoff_service[k]`` (plus ``ready[i]`` on a start arc). The drop-off
completion time of ``k`` is the sum of ``tau`` along the route up to ``k``,
so the sum of all completion times is ``sum_a tau[a] * f[a]``: each arc's
duration counts once for every drop-off after it. Hence

``minimise w_d * (sum_a dist[a] x[a] + sum L) + w_m * z + w_del * sum_a tau[a] f[a]``

subject to: one arc into every task; at most one start arc per robot; per
robot (or shared layer) and task, arcs out <= arcs in, and flow in - flow
out = arcs in; per robot ``sum_a tau[a] x[a] <= z``; and the two-cycle
inequalities ``x(j -> k) + x(k -> j) <= 1``.

Makespan is ranked by total distance on ties: when makespan is the whole
objective, a second solve minimises distance with ``z`` fixed to the proven
optimum (a lexicographic optimum). Every run is warm-started with the best
plan known; a time limit returns that plan with HiGHS' proven bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import highspy
import numpy as np
from scipy.sparse import coo_matrix, csc_matrix  # type: ignore[import-untyped]

from mrta.errors import InputError, NoSolutionError
from mrta.objectives import COMPONENTS
from mrta.solvers.base import Budget
from mrta.solvers.highs import MILPParams, new_highs

if TYPE_CHECKING:
    from mrta.objectives import CostEvaluator

_STATUS = highspy.HighsModelStatus

#: Relative gap up to which a plan counts as proven optimal.
PROVEN_GAP = 1e-6

#: Most tasks for :class:`LabelColumns` (its pure-Python programme takes about 2.5 s
#: at 10 tasks and 3 robots, 17 s at 12).
LABEL_MAX_TASKS = 10

#: Most task-arc variables of an arc-flow model (beyond it HiGHS runs out of memory or time).
MAX_ARCS = 2_000_000


@dataclass
class FleetOutcome:
    """What :func:`solve_fleet` found.

    Attributes
    ----------
    routes
        Best plan (task indices per robot).
    value
        Its objective value (``evaluator.value(routes)``).
    lower_bound
        Proven lower bound on the optimal value.
    status
        ``"optimal"``, ``"time_limit"``, ``"interrupted"`` or ``"feasible"``.
    runs
        HiGHS runs made (1, or 2 with the distance tie-break).
    """

    routes: list[list[int]]
    value: float
    lower_bound: float
    status: str
    runs: int


def robot_indexed(ev: CostEvaluator, caps: Mapping[str, float] | None = None) -> bool:
    """True if the arc-flow model needs one copy of the task arcs per robot.

    A task arc's duration differs per robot when speeds differ; skills make
    routes robot-specific; a makespan needs each robot's own route time.
    """
    v = np.asarray(ev.speed)
    uniform = bool(np.all(v == v[0]))
    return ev.w_makespan > 0 or "makespan" in (caps or {}) or ev.restricted or not uniform


def check_size(ev: CostEvaluator, caps: Mapping[str, float] | None = None) -> None:
    """Raise ``InputError`` if the arc-flow model of ``ev`` would exceed :data:`MAX_ARCS`."""
    c = ev.costs
    n, m = c.num_robots, c.num_tasks
    layers = n if robot_indexed(ev, caps) else 1
    arcs = (int(np.isfinite(c.T).sum()) - int(np.isfinite(np.diag(c.T)).sum())) * layers
    if arcs > MAX_ARCS:
        raise InputError(
            f"milp: the model of {m} tasks and {n} robots for {ev.objective.name} needs "
            f"{arcs:,} arc variables (at most {MAX_ARCS:,}); use aco for an instance this large"
        )


class FleetModel:
    """The arc-flow model of one evaluator, as arrays of arcs and a HiGHS instance.

    Parameters
    ----------
    ev
        The cost evaluator (matrices, fleet, tasks and objective).
    caps
        Upper bounds on objective components (``{"makespan": 300.0}``): the
        model keeps only plans within them (epsilon constraints).
    """

    def __init__(
        self,
        ev: CostEvaluator,
        *,
        caps: Mapping[str, float] | None = None,
    ) -> None:
        self.caps = dict(caps or {})
        c = ev.costs
        S, T = c.S, c.T
        n, m = c.num_robots, c.num_tasks
        self.ev, self.n, self.m = ev, n, m
        v = np.asarray(ev.speed, dtype=float)
        tt = np.asarray(ev.task_time, dtype=float)
        allowed = np.asarray(ev.allowed, dtype=bool)
        check_size(ev, self.caps)
        #: Task arcs per robot (True) or one shared copy (False).
        self.indexed = robot_indexed(ev, self.caps)
        self.num_layers = n if self.indexed else 1

        si, sk = np.nonzero(np.isfinite(S) & allowed)
        off_diag = np.isfinite(T) & ~np.eye(m, dtype=bool)
        tl, tj, tk = [], [], []
        for lay in range(self.num_layers):
            mask = (
                off_diag & allowed[lay][:, None] & allowed[lay][None, :]
                if self.indexed
                else off_diag
            )
            a, b = np.nonzero(mask)
            tl.append(np.full(len(a), lay))
            tj.append(a)
            tk.append(b)
        lay_t, tail_t, head_t = (np.concatenate(x).astype(np.int64) for x in (tl, tj, tk))
        ns = len(si)
        #: Robot of each arc (-1: a shared task arc), layer, tail (-1: start), head.
        self.robot = np.concatenate([si, np.full(len(tail_t), -1) if not self.indexed else lay_t])
        self.layer = np.concatenate([si if self.indexed else np.zeros(ns, np.int64), lay_t])
        self.tail = np.concatenate([np.full(ns, -1), tail_t])
        self.head = np.concatenate([sk, head_t])
        self.num_arcs = A = len(self.head)
        self.dist = np.concatenate([S[si, sk], T[tail_t, head_t]])
        v_t = v[lay_t] if self.indexed else np.full(len(tail_t), v[0])
        tt_t = tt[lay_t, head_t] if self.indexed else tt[0, head_t]
        self.tau = np.concatenate(
            [ev.ready[si] + S[si, sk] / v[si] + tt[si, sk], T[tail_t, head_t] / v_t + tt_t]
        )
        per_layer = allowed.sum(axis=1) if self.indexed else np.array([m])
        start = self.tail < 0
        self.cap = np.where(start, per_layer[self.layer], per_layer[self.layer] - 1).astype(float)
        # Column lookup: start arcs by (robot, task); task arcs by (layer, tail, head).
        self.start_col = np.full((n, m), -1, dtype=np.int64)
        self.start_col[si, sk] = np.arange(ns)
        self.task_col = np.full((self.num_layers, m, m), -1, dtype=np.int64)
        self.task_col[lay_t, tail_t, head_t] = ns + np.arange(len(tail_t))
        self.has_z = ev.w_makespan > 0 or "makespan" in self.caps
        self.num_cols = 2 * A + int(self.has_z)
        self.z_col = 2 * A

        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        lo: list[np.ndarray] = []
        up: list[np.ndarray] = []
        r0 = 0

        def add(r: np.ndarray, col: np.ndarray, val: np.ndarray | float) -> None:
            rows.append(np.asarray(r, dtype=np.int64))
            cols.append(np.asarray(col, dtype=np.int64))
            vals.append(np.broadcast_to(np.asarray(val, dtype=float), np.shape(r)).copy())

        arcs = np.arange(A)
        fcol = A + arcs
        # (1) one arc into every task.
        add(r0 + self.head, arcs, 1.0)
        lo.append(np.ones(m))
        up.append(np.ones(m))
        r0 += m
        # (2) at most one start arc per robot.
        add(r0 + si, np.arange(ns), 1.0)
        lo.append(np.full(n, -np.inf))
        up.append(np.ones(n))
        r0 += n
        # (3) per layer and task: arcs out - arcs in <= 0.
        node_in = self.layer * m + self.head
        node_out = self.layer[~start] * m + self.tail[~start]
        nn = self.num_layers * m
        add(r0 + node_out, arcs[~start], 1.0)
        add(r0 + node_in, arcs, -1.0)
        lo.append(np.full(nn, -np.inf))
        up.append(np.zeros(nn))
        r0 += nn
        # (4) per layer and task: flow in - flow out - arcs in = 0.
        add(r0 + node_in, fcol, 1.0)
        add(r0 + node_out, fcol[~start], -1.0)
        add(r0 + node_in, arcs, -1.0)
        lo.append(np.zeros(nn))
        up.append(np.zeros(nn))
        r0 += nn
        # (5) x <= f <= cap * x.
        add(r0 + arcs, fcol, 1.0)
        add(r0 + arcs, arcs, -self.cap)
        add(r0 + A + arcs, arcs, 1.0)
        add(r0 + A + arcs, fcol, -1.0)
        lo.append(np.full(2 * A, -np.inf))
        up.append(np.zeros(2 * A))
        r0 += 2 * A
        # (6) finish time of every robot <= z.
        if self.has_z:
            rob = self.robot if self.indexed else self.layer
            add(r0 + rob, arcs, self.tau)
            add(r0 + np.arange(n), np.full(n, self.z_col), -1.0)
            lo.append(np.full(n, -np.inf))
            up.append(np.zeros(n))
            r0 += n
        # (7) two-cycles: x(j -> k) + x(k -> j) <= 1 over all layers.
        tj_, tk_ = self.tail[~start], self.head[~start]
        pair = np.minimum(tj_, tk_) * m + np.maximum(tj_, tk_)
        uniq, pair_row = np.unique(pair, return_inverse=True)
        add(r0 + pair_row, arcs[~start], 1.0)
        lo.append(np.full(len(uniq), -np.inf))
        up.append(np.ones(len(uniq)))
        r0 += len(uniq)
        # (8) epsilon constraints on distance and delivery (makespan: z's bound).
        for name, coef, col, offset in (
            ("distance", self.dist, arcs, float(c.L.sum())),
            ("delivery", self.tau, fcol, 0.0),
        ):
            if name in self.caps:
                add(np.full(A, r0), col, coef)
                lo.append(np.array([-np.inf]))
                up.append(np.array([within_cap(self.caps[name]) - offset]))
                r0 += 1
        self.num_rows = r0
        mat = coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(r0, self.num_cols),
        ).tocsc()
        mat.sum_duplicates()
        self.matrix = mat
        self.row_lower = np.concatenate(lo)
        self.row_upper = np.concatenate(up)

    def objective(self, *, tie_break: bool = False) -> tuple[np.ndarray, float]:
        """Column costs and offset: the evaluator's objective, or distance alone."""
        ev = self.ev
        A = self.num_arcs
        cost = np.zeros(self.num_cols)
        L_sum = float(ev.costs.L.sum())
        if tie_break:
            cost[:A] = self.dist
            return cost, L_sum
        cost[:A] = ev.w_distance * self.dist
        cost[A : 2 * A] = ev.w_delivery * self.tau
        if self.has_z:
            cost[self.z_col] = ev.w_makespan
        return cost, ev.w_distance * L_sum

    def highs(self, params: MILPParams) -> highspy.Highs:
        """A HiGHS instance holding the model with the evaluator's objective."""
        A = self.num_arcs
        cost, offset = self.objective()
        z_upper = [within_cap(self.caps.get("makespan", np.inf))] if self.has_z else []
        col_upper = np.concatenate([np.ones(A), self.cap, z_upper])
        integrality = np.zeros(self.num_cols, dtype=np.int32)
        integrality[:A] = 1
        return _highs(
            params,
            self.matrix,
            self.row_lower,
            self.row_upper,
            cost,
            offset,
            col_upper,
            integrality,
        )

    def vector(self, routes: Sequence[Sequence[int]]) -> np.ndarray:
        """All column values of the plan ``routes`` (arcs, flows and ``z``)."""
        v = np.zeros(self.num_cols)
        A = self.num_arcs
        for i, route in enumerate(routes):
            lay = i if self.indexed else 0
            prev = -1
            for p, k in enumerate(route):
                col = self.start_col[i, k] if prev < 0 else self.task_col[lay, prev, k]
                if col < 0:
                    raise ValueError(f"robot {i} cannot drive to task {k} in this model")
                v[col] = 1.0
                v[A + col] = len(route) - p
                prev = int(k)
        if self.has_z:
            v[self.z_col] = self.ev.components(routes)[1]
        return v

    def decode(self, col_value: np.ndarray) -> list[list[int]] | None:
        """Routes of a 0/1 solution, or None if its arcs do not form robot paths."""
        on = np.asarray(col_value)[: self.num_arcs] > 0.5
        succ = np.full((self.num_layers, self.m), -1, dtype=np.int64)
        task = on & (self.tail >= 0)
        succ[self.layer[task], self.tail[task]] = self.head[task]
        first = np.full(self.n, -1, dtype=np.int64)
        st = on & (self.tail < 0)
        first[self.robot[st]] = self.head[st]
        seen = np.zeros(self.m, dtype=bool)
        routes: list[list[int]] = []
        for i in range(self.n):
            lay = i if self.indexed else 0
            route: list[int] = []
            j = int(first[i])
            while j >= 0 and not seen[j]:
                seen[j] = True
                route.append(j)
                j = int(succ[lay, j])
            routes.append(route)
        return routes if seen.all() else None


# -- set partitioning over enumerated routes (few tasks) ---------------------


class RouteColumns:
    """The best route of every robot through every subset of its tasks.

    A dynamic programme over subsets (Held and Karp's, run from the last task
    backwards) gives, for robot ``i`` and task set ``U``, the order of least
    ``a * distance + b * (sum of drop-off completion times)``. With ``b = 0``
    this is also the order of least finish time, since a robot's finish time
    is ``ready + distance / speed + services``: that serves ``distance``,
    ``makespan`` and their weighted sums; ``a, b = w_distance, w_delivery``
    serves ``delivery`` with or without distance. A route's legs in reverse:
    the leg into the task that starts a suffix of ``s`` tasks counts ``s``
    times in the sum of completion times.

    Attributes
    ----------
    robot, subset
        Robot and task bit set of each column.
    cost
        ``a * distance + b * delivery`` of the column's route (loaded legs included).
    finish
        Finish time of the column's route (seconds).
    """

    def __init__(self, ev: CostEvaluator, a: float, b: float) -> None:
        c = ev.costs
        n, m = c.num_robots, c.num_tasks
        S, T = np.asarray(c.S), np.asarray(c.T)
        v = np.asarray(ev.speed, dtype=float)
        tau = np.asarray(ev.task_time, dtype=float)  # (n, m)
        allowed = np.asarray(ev.allowed, dtype=bool)
        self.ev, self.n, self.m = ev, n, m
        self.a, self.b = a, b
        full = 1 << m
        bits = 1 << np.arange(m)
        bad = ~np.isfinite(T) | np.eye(m, dtype=bool)
        Tf = np.where(bad, 0.0, T)
        # leg_d[f, j, i], leg_t[f, j, i]: distance and time of driving f -> j on robot i;
        # leg_inf: inf where the move is impossible (kept apart: 0 * inf is nan).
        leg_d = np.broadcast_to(Tf[:, :, None], (m, m, n))
        leg_t = Tf[:, :, None] / v[None, None, :] + tau.T[None, :, :]
        leg_inf = np.where(bad, np.inf, 0.0)[:, :, None]
        ok = allowed.T  # (m, n)
        h = np.full((full, m, n), np.inf)  # h[U, f, i]: best suffix cost, U starting at f
        nxt = np.full((full, m, n), -1, dtype=np.int8)
        for f in range(m):
            h[1 << f, f, ok[f]] = 0.0
        popcount = np.array([bin(u).count("1") for u in range(full)])
        for u in range(1, full):
            s = int(popcount[u])
            if s < 2:
                continue
            members = np.flatnonzero(u & bits)
            rest = u ^ bits[members]  # U \ {f} for every f in U
            cand = h[rest] + (a * leg_d[members] + b * (s - 1) * leg_t[members] + leg_inf[members])
            best = np.argmin(cand, axis=1)  # (|U|, n)
            val = np.take_along_axis(cand, best[:, None, :], axis=1)[:, 0, :]
            val[~ok[members]] = np.inf
            h[u, members] = val
            nxt[u, members] = best
        self.h, self.nxt = h, nxt
        # Close every suffix with the start leg of robot i.
        size = popcount[:, None, None]
        s_bad = ~(np.isfinite(S) & allowed).T  # (m, n)
        Sf = np.where(s_bad, 0.0, S.T)
        start_d = Sf[None, :, :]
        start_t = (ev.ready[None, :] + Sf / v[None, :] + tau.T)[None, :, :]
        tot = h + a * start_d + b * size * start_t + np.where(s_bad, np.inf, 0.0)[None, :, :]
        first = np.argmin(tot, axis=1)  # (full, n)
        cost = np.take_along_axis(tot, first[:, None, :], axis=1)[:, 0, :]
        L_sub = (np.asarray(c.L)[None, :] * ((np.arange(full)[:, None] & bits) > 0)).sum(axis=1)
        cost = cost + a * L_sub[:, None]
        cost[0] = np.inf  # the empty route is no column: the robot just stays
        uu, ii = np.nonzero(np.isfinite(cost))
        self.subset, self.robot = uu, ii
        self.first = first[uu, ii]
        self.cost = cost[uu, ii]
        self.finish = np.zeros(len(uu))
        if b == 0.0 and a > 0:
            # Least distance is least time for one robot: finish from distance.
            dist = self.cost / a - L_sub[uu]
            serv = ((np.arange(full)[uu, None] & bits) > 0) * tau[ii]
            self.finish = ev.ready[ii] + dist / v[ii] + serv.sum(axis=1)
        self.index = {(int(i), int(u)): k for k, (u, i) in enumerate(zip(uu, ii, strict=True))}

    def route(self, col: int) -> list[int]:
        """Task order of column ``col``."""
        u, i, j = int(self.subset[col]), int(self.robot[col]), int(self.first[col])
        out = []
        while j >= 0:
            out.append(j)
            nj = int(self.nxt[u, j, i])
            u ^= 1 << j
            j = nj if u else -1
        return out


# -- running HiGHS -------------------------------------------------------------


def _members(subset: np.ndarray, m: int) -> np.ndarray:
    """``(columns, m)`` 0/1 array: does the column with task bit mask ``subset[c]`` hold task j?"""
    return np.asarray((subset[:, None] >> np.arange(m)[None, :]) & 1)


def _partition_model(
    m: int,
    n: int,
    member: np.ndarray,
    robot: np.ndarray,
    finish: np.ndarray,
    has_z: bool,
    cap_rows: Sequence[tuple[np.ndarray, float]],
) -> tuple[csc_matrix, np.ndarray, np.ndarray]:
    """Rows of a set-partitioning model over route columns: matrix, row lower and upper bounds.

    Column ``c`` is robot ``robot[c]`` serving the tasks ``j`` with ``member[c, j]``;
    every task is in exactly one chosen column, every robot has at most one;
    with ``has_z`` a last column ``z`` (the makespan) with ``finish[c] y[c] <= z``
    per robot; each ``(values, cap)`` of ``cap_rows`` adds ``sum values[c] y[c] <= cap``.
    """
    nc = len(robot)
    rr, tt = np.nonzero(member)
    rows = [tt, m + robot]
    index = [rr, np.arange(nc)]
    vals = [np.ones(len(rr)), np.ones(nc)]
    row_lo = [np.ones(m), np.full(n, -np.inf)]
    row_up = [np.ones(m), np.ones(n)]
    num_rows = m + n
    if has_z:
        rows += [num_rows + robot, num_rows + np.arange(n)]
        index += [np.arange(nc), np.full(n, nc)]
        vals += [finish, -np.ones(n)]
        row_lo.append(np.full(n, -np.inf))
        row_up.append(np.zeros(n))
        num_rows += n
    for values, cap in cap_rows:
        rows.append(np.full(nc, num_rows))
        index.append(np.arange(nc))
        vals.append(values)
        row_lo.append(np.array([-np.inf]))
        row_up.append(np.array([within_cap(cap)]))
        num_rows += 1
    mat = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(index))),
        shape=(num_rows, nc + int(has_z)),
    ).tocsc()
    return mat, np.concatenate(row_lo), np.concatenate(row_up)


def _highs(
    params: MILPParams,
    mat: csc_matrix,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    cost: np.ndarray,
    offset: float,
    col_upper: np.ndarray,
    integrality: np.ndarray,
) -> highspy.Highs:
    """A HiGHS instance holding ``min cost x + offset, row_lower <= mat x <= row_upper``."""
    h = new_highs()
    h.setOptionValue("output_flag", bool(params.verbose))
    # Half the gap: HiGHS stops at its relative gap, which then still has to
    # pass the check against PROVEN_GAP on the evaluator's own value.
    h.setOptionValue("mip_rel_gap", 0.5 * float(params.mip_rel_gap))
    if not params.presolve:
        # Also guards against a HiGHS 1.16 fault: with presolve on, a MIP start
        # on the set-partitioning model made HiGHS report "optimal" at 0.
        h.setOptionValue("presolve", "off")
    if params.threads:
        h.setOptionValue("threads", int(params.threads))
    num_rows, num_cols = mat.shape
    h.passModel(
        num_cols,
        num_rows,
        int(mat.nnz),
        1,  # column-wise
        1,  # minimise
        float(offset),
        cost,
        np.zeros(num_cols),
        col_upper,
        row_lower,
        row_upper,
        mat.indptr[:-1].astype(np.int32),
        mat.indices.astype(np.int32),
        mat.data.astype(float),
        integrality.astype(np.int32),
    )
    return h


class _Search:
    """The best plan of one solve, and HiGHS runs under its budget.

    Parameters
    ----------
    ev
        Evaluator that ranks plans (``key``, lexicographic).
    budget
        Wall-clock budget; HiGHS is interrupted once it is exhausted.
    starts
        Candidate plans; the feasible ones are offered.
    caps
        Upper bounds on objective components; plans above them are refused.
    """

    def __init__(
        self,
        ev: CostEvaluator,
        budget: Budget,
        starts: Sequence[Sequence[Sequence[int]] | None],
        caps: Mapping[str, float] | None = None,
    ) -> None:
        self.ev, self.budget = ev, budget
        self.caps = dict(caps or {})
        self.best: list[list[int]] | None = None
        self.key: tuple[float, ...] = (math.inf, math.inf)
        self.runs = 0
        for s in starts:
            if s is not None:
                self.offer(s)

    def offer(self, routes: Sequence[Sequence[int]]) -> None:
        """Keep ``routes`` if it is a complete, feasible plan better than the best."""
        m = self.ev.costs.num_tasks
        if sorted(j for r in routes for j in r) != list(range(m)) or not self.ev.feasible(routes):
            return
        if self.caps:
            values = dict(zip(COMPONENTS, self.ev.components(routes), strict=True))
            if any(values[k] > within_cap(cap) for k, cap in self.caps.items()):
                return
        k = self.ev.key(routes)
        if self.best is None or self.ev.better(k, self.key):
            self.best, self.key = [list(r) for r in routes], k

    def watch(self, h: highspy.Highs) -> None:
        """Let the budget interrupt ``h``."""

        def interrupt(event: highspy.HighsCallbackEvent) -> None:
            if self.budget.exhausted():
                event.interrupt()

        h.cbMipInterrupt.subscribe(interrupt)
        h.cbSimplexInterrupt.subscribe(interrupt)

    def run(
        self,
        h: highspy.Highs,
        start: np.ndarray | None,
        decode: Callable[[np.ndarray], list[list[int]] | None],
    ) -> tuple[str, float]:
        """Run ``h`` from ``start``; offer its solution. Returns (outcome, dual bound).

        The outcome is ``"optimal"``, ``"infeasible"``, ``"stopped"`` (time or
        stop request) or ``"other"``.
        """
        remaining = self.budget.remaining()
        if remaining <= 0.0:
            return "stopped", -math.inf
        # HiGHS' clock runs on over successive runs of one instance.
        h.setOptionValue("time_limit", h.getRunTime() + remaining)
        if start is not None:
            h.setSolution(len(start), np.arange(len(start), dtype=np.int32), start)
        h.run()
        self.runs += 1
        ms = h.getModelStatus()
        if ms == _STATUS.kInfeasible:
            return "infeasible", math.inf
        info = h.getInfo()
        if info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible:
            routes = decode(np.asarray(h.getSolution().col_value))
            if routes is not None:
                self.offer(routes)
        bound = float(info.mip_dual_bound)
        if ms == _STATUS.kOptimal:
            return "optimal", bound
        if ms in (_STATUS.kTimeLimit, _STATUS.kInterrupt):
            return "stopped", bound
        return "other", bound

    def outcome(self, lower: float, outcome: str) -> FleetOutcome:
        """The result: ``optimal`` only if ``outcome`` is and the bound meets the value.

        Raises
        ------
        NoSolutionError
            If no plan was found.
        """
        if self.best is None:
            raise NoSolutionError(
                "milp: the time limit ended before any plan was found; allow more time"
            )
        value = self.key[0]
        lower = min(lower, value)
        proven = outcome == "optimal" and value - lower <= PROVEN_GAP * max(1.0, abs(value))
        if proven:
            status = "optimal"
        elif outcome == "stopped":
            status = "interrupted" if self.budget.stop_requested else "time_limit"
        else:
            status = "feasible"
        return FleetOutcome(self.best, value, lower, status, self.runs)


def simple_bound(ev: CostEvaluator) -> float:
    """A lower bound on the objective value of every plan, from each task's cheapest way in.

    Per task ``j``: the least distance into it (``min(S[:, j], T[:, j])``,
    over robots allowed to do it), the least time from any robot's ready time to
    its drop-off done on its own (the earliest it can be delivered), and the
    least time of a leg into it plus its service. Distance is bounded by the
    loaded legs plus the distances in, delivery by the sum of the earliest
    deliveries and by the shortest-first schedule of the least leg times on
    ``n`` machines, makespan by the latest earliest delivery and by the sum of
    least leg times over the number of robots (some robot does at least its
    share of the work).
    """
    c = ev.costs
    n, m = c.num_robots, c.num_tasks
    if m == 0:
        return 0.0
    allowed = np.asarray(ev.allowed, dtype=bool)
    v = np.asarray(ev.speed, dtype=float)[:, None]
    tau = np.asarray(ev.task_time, dtype=float)
    S = np.where(allowed, c.S, np.inf)
    T = np.array(c.T, dtype=float)
    np.fill_diagonal(T, np.inf)
    # Into task k from task j on robot i: allowed for both.
    into = np.where(allowed[:, :, None] & allowed[:, None, :], T[None, :, :], np.inf).min(axis=1)
    dist_in = np.minimum(S.min(axis=0), into.min(axis=0))
    alone = (np.asarray(ev.ready)[:, None] + S / v + tau).min(axis=0)
    leg_time = (np.minimum(S, into) / v + tau).min(axis=0)
    bound = 0.0
    if ev.w_distance:
        bound += ev.w_distance * float(c.L.sum() + dist_in.sum())
    if ev.w_makespan:
        bound += ev.w_makespan * max(float(alone.max()), float(leg_time.sum()) / n)
    if ev.w_delivery:
        # A plan is a schedule of the tasks on n machines in which task j takes at
        # least leg_time[j]; shortest-first is optimal for the sum of completion
        # times on identical machines: the k-th shortest counts ceil((m - k) / n)
        # times. No robot starts before the earliest ready time.
        spt = np.sort(leg_time) * np.ceil((m - np.arange(m)) / n)
        spt_sum = float(spt.sum()) + m * float(np.min(ev.ready))
        bound += ev.w_delivery * max(float(alone.sum()), spt_sum)
    return bound if math.isfinite(bound) else -math.inf


class InfeasibleError(NoSolutionError):
    """HiGHS proved that no plan exists (within the caps, if any)."""


def _infeasible() -> InfeasibleError:
    return InfeasibleError(
        "milp: no plan covers every task with allowed, finite-cost moves (infeasible)"
    )


def _is_pure_makespan(ev: CostEvaluator) -> bool:
    return set(ev.objective.weights) == {"makespan"}


def solve_fleet(
    ev: CostEvaluator,
    params: MILPParams,
    budget: Budget,
    starts: Sequence[Sequence[Sequence[int]] | None],
    caps: Mapping[str, float] | None = None,
) -> FleetOutcome:
    """Solve the arc-flow model :class:`FleetModel` of ``ev`` (within ``caps``).

    Raises
    ------
    NoSolutionError
        If no plan exists or none was found before the budget ended.
    """
    model = FleetModel(ev, caps=caps)
    h = model.highs(params)
    search = _Search(ev, budget, starts, caps)
    search.watch(h)

    def start() -> np.ndarray | None:
        return None if search.best is None else model.vector(search.best)

    outcome, bound = search.run(h, start(), model.decode)
    if outcome == "infeasible":
        raise _infeasible()
    lower = bound if outcome != "optimal" else min(bound, search.key[0])
    result = search.outcome(max(lower, simple_bound(ev)), outcome)
    if result.status == "optimal" and _is_pure_makespan(ev):
        # Lexicographic tie-break: least distance among plans of optimal makespan.
        cost, offset = model.objective(tie_break=True)
        h.changeColsCost(model.num_cols, np.arange(model.num_cols, dtype=np.int32), cost)
        h.changeObjectiveOffset(offset)
        z_cap = min(within_cap(model.caps.get("makespan", math.inf)), _at_most(result.value))
        h.changeColBounds(model.z_col, 0.0, z_cap)
        outcome, _ = search.run(h, start(), model.decode)
        result = search.outcome(result.lower_bound, outcome)
    return result


def within_cap(cap: float) -> float:
    """Largest value a plan may have under ``cap``: HiGHS keeps rows to 1e-7, so allow 1e-6."""
    return cap + 1e-6 + 1e-9 * abs(cap)


def _at_most(value: float) -> float:
    """``value`` plus the tolerance within which two objective values are equal."""
    return value + 1e-9 * max(1.0, abs(value))


def solve_partition(
    ev: CostEvaluator,
    params: MILPParams,
    budget: Budget,
    starts: Sequence[Sequence[Sequence[int]] | None],
    caps: Mapping[str, float] | None = None,
    columns: RouteColumns | None = None,
) -> FleetOutcome:
    """Set partitioning over :class:`RouteColumns`: one best route per robot.

    For ``distance``, ``makespan``, ``delivery`` and weighted sums that do
    not weigh makespan together with delivery. Binary ``y[c]`` per column
    ``c``: every task in exactly one chosen column, at most one column per
    robot; ``minimise sum_c cost[c] y[c] (+ w_m z)`` with ``sum_{c of robot
    i} finish[c] y[c] <= z`` when makespan is weighed with distance.

    Makespan alone is minimised by bisection over the columns' finish
    times: HiGHS decides, for a threshold ``t``, whether the columns that
    finish by ``t`` cover the tasks (infeasibility proven by HiGHS is what
    raises the lower bound); then the least-distance cover by the optimal
    ``t`` is the lexicographic optimum.

    ``caps`` bound ``makespan`` (columns that finish later are left out) and
    ``distance`` (one row) for objectives without delivery. ``columns``:
    routes enumerated before for the same evaluator data (reused when their
    weights fit).

    Raises
    ------
    NoSolutionError
        If no plan exists or none was found before the budget ended.
    ValueError
        If the objective weighs makespan and delivery together, or ``caps``
        bound delivery or go with a delivery objective.
    """
    w_d, w_m, w_del = ev.w_distance, ev.w_makespan, ev.w_delivery
    caps = dict(caps or {})
    if w_m > 0 and w_del > 0:
        raise ValueError("set partitioning cannot weigh makespan and delivery together")
    if caps and (w_del > 0 or "delivery" in caps):
        raise ValueError("set partitioning bounds only distance and makespan")
    a = w_d if w_m == 0 else 1.0
    if columns is None or (columns.a, columns.b) != (a, w_del):
        columns = RouteColumns(ev, a, w_del)
    cols = columns
    n, m = ev.costs.num_robots, ev.costs.num_tasks
    search = _Search(ev, budget, starts, caps)
    if search.best is not None:
        # Every start improves to the best order of each of its routes.
        search.offer(
            [cols.route(cols.index[(i, _mask(r))]) if r else [] for i, r in enumerate(search.best)]
        )
    # Bisection for makespan alone; with a distance cap (a tie-break step of a
    # Pareto sweep) the few plans left make the direct model quicker.
    pure = _is_pure_makespan(ev) and "distance" not in caps
    has_z = w_m > 0 and not pure
    # Only the routes within a makespan cap enter the model.
    sel = np.flatnonzero(cols.finish <= within_cap(caps.get("makespan", np.inf)))
    pos = np.full(len(cols.cost), -1, dtype=np.int64)
    pos[sel] = np.arange(len(sel))
    robot, finish, col_cost = cols.robot[sel], cols.finish[sel], cols.cost[sel]
    nc = len(sel)
    num_cols = nc + int(has_z)
    member = _members(cols.subset[sel], m)
    cap_rows = [(col_cost / a, caps["distance"])] if "distance" in caps else []
    mat, row_lo, row_up = _partition_model(m, n, member, robot, finish, has_z, cap_rows)
    if pure:
        cost = np.zeros(num_cols)  # feasibility during the bisection
    elif has_z:
        cost = np.concatenate([w_d * col_cost, [w_m]])
    else:
        cost = col_cost.copy()
    col_upper = np.concatenate([np.ones(nc), [np.inf] if has_z else []])
    integrality = np.concatenate([np.ones(nc), [0] if has_z else []])
    h = _highs(params, mat, row_lo, row_up, cost, 0.0, col_upper, integrality)
    search.watch(h)

    def vector(routes: Sequence[Sequence[int]]) -> np.ndarray | None:
        x = np.zeros(num_cols)
        for i, r in enumerate(routes):
            if r:
                p = pos[cols.index[(i, _mask(r))]]
                if p < 0:
                    return None  # a route beyond the cap
                x[p] = 1.0
        if has_z:
            x[-1] = float(np.max(finish[x[:nc] > 0.5], initial=0.0))
        return x

    def decode(col_value: np.ndarray) -> list[list[int]]:
        routes: list[list[int]] = [[] for _ in range(n)]
        for p in np.flatnonzero(col_value[:nc] > 0.5):
            routes[int(robot[p])] = cols.route(int(sel[p]))
        return routes

    def start() -> np.ndarray | None:
        return None if search.best is None else vector(search.best)

    if not pure:
        outcome, bound = search.run(h, start(), decode)
        if outcome == "infeasible":
            raise _infeasible()
        lower = min(bound, search.key[0]) if outcome == "optimal" else bound
        return search.outcome(max(lower, simple_bound(ev)), outcome)

    everything = np.arange(nc, dtype=np.int32)

    def allow(t: float) -> None:
        h.changeColsBounds(nc, everything, np.zeros(nc), (finish <= t).astype(float))

    times = np.unique(finish)
    if len(times) == 0:
        raise _infeasible()
    # Every task lies on some chosen column: no plan finishes before the
    # quickest column through the task that is hardest to reach.
    quickest = np.where(member > 0, finish[:, None], np.inf).min(axis=0)
    floor = max(float(quickest.max()), simple_bound(ev))
    lo = int(np.searchsorted(times, floor * (1 - 1e-12)))
    hi = len(times) - 1
    if search.best is None:
        allow(times[hi])
        outcome, _ = search.run(h, None, decode)
        if outcome == "infeasible":
            raise _infeasible()
        if search.best is None:
            return search.outcome(simple_bound(ev), outcome)
    outcome = "optimal"
    while True:
        hi = min(hi, int(np.searchsorted(times, _at_most(search.key[0]), side="right")) - 1)
        if lo >= hi:
            break
        mid = (lo + hi) // 2
        allow(times[mid])
        outcome, _ = search.run(h, None, decode)
        if outcome == "infeasible":
            lo = mid + 1
        elif outcome != "optimal":
            break  # stopped: times[lo] is the proven bound
        elif search.key[0] > _at_most(float(times[mid])):
            outcome = "other"  # HiGHS' cover is not one by times[mid]: trust nothing more
            break
    lower = float(times[lo]) if lo <= hi else search.key[0]
    if outcome in ("optimal", "infeasible"):
        outcome = "optimal"
        lower = search.key[0]
        # Lexicographic tie-break: least distance among covers by the optimal makespan.
        allow(_at_most(search.key[0]))
        h.changeColsCost(nc, everything, col_cost)
        outcome, _ = search.run(h, start(), decode)
    return search.outcome(lower, outcome)


class LabelColumns:
    """Every robot's Pareto-optimal orders through every subset: (distance, delivery) labels.

    The dynamic programme of :class:`RouteColumns`, run backwards from the
    last task, but keeping at every state (task set, first task, robot) every
    suffix that no other suffix beats on both its distance and its sum of
    completion times (both add up along the route in the same way whatever
    comes before, so pruning dominated suffixes loses no Pareto-optimal
    route). A robot's finish time grows with its distance, so the labels
    hold the best routes for any weighing of distance, makespan and delivery,
    and for bounds on any of them.

    Attributes
    ----------
    robot, subset
        Robot and task bit set of each column.
    distance, delivery, finish
        Of each column's route: metres, sum of drop-off completion times and
        finish time (seconds).
    """

    def __init__(self, ev: CostEvaluator) -> None:
        c = ev.costs
        n, m = c.num_robots, c.num_tasks
        S, T, L = np.asarray(c.S), np.asarray(c.T), np.asarray(c.L)
        v = np.asarray(ev.speed, dtype=float)
        tau = np.asarray(ev.task_time, dtype=float)
        allowed = np.asarray(ev.allowed, dtype=bool)
        self.n, self.m = n, m
        # labels[(u, f, i)]: Pareto list of (distance, delivery, next task, its label index).
        labels: dict[tuple[int, int, int], list[tuple[float, float, int, int]]] = {}
        for f in range(m):
            for i in map(int, np.flatnonzero(allowed[:, f])):
                labels[(1 << f, f, i)] = [(0.0, 0.0, -1, -1)]
        for u in range(1, 1 << m):
            members = [j for j in range(m) if u >> j & 1]
            s = len(members)
            if s < 2:
                continue
            for f in members:
                rest = u ^ (1 << f)
                for i in map(int, np.flatnonzero(allowed[:, f])):
                    cand = []
                    for j in members:
                        if j == f or not math.isfinite(T[f, j]):
                            continue
                        suffix = labels.get((rest, j, i))
                        if not suffix:
                            continue
                        leg_t = (s - 1) * (T[f, j] / v[i] + tau[i, j])
                        cand += [
                            (d + T[f, j], q + leg_t, j, k) for k, (d, q, _, _) in enumerate(suffix)
                        ]
                    if cand:
                        labels[(u, f, i)] = _pareto(cand)
        self.labels = labels
        robot, subset, dist, deliv, first, which = [], [], [], [], [], []
        L_sub = [float(L[[j for j in range(m) if u >> j & 1]].sum()) for u in range(1 << m)]
        for u in range(1, 1 << m):
            s = bin(u).count("1")
            for i in range(n):
                closed = []
                for f in range(m):
                    suffix = labels.get((u, f, i))
                    if not suffix or not math.isfinite(S[i, f]):
                        continue
                    lead = s * (ev.ready[i] + S[i, f] / v[i] + tau[i, f])
                    closed += [
                        (d + S[i, f] + L_sub[u], q + lead, f, k)
                        for k, (d, q, _, _) in enumerate(suffix)
                    ]
                for d, q, f, k in _pareto(closed):
                    robot.append(i)
                    subset.append(u)
                    dist.append(d)
                    deliv.append(q)
                    first.append(f)
                    which.append(k)
        self.robot = np.asarray(robot, dtype=np.int64)
        self.subset = np.asarray(subset, dtype=np.int64)
        self.distance = np.asarray(dist)
        self.delivery = np.asarray(deliv)
        self._first, self._which = first, which
        inside = (self.subset[:, None] >> np.arange(m)[None, :]) & 1
        services = (inside * (tau - L[None, :] / v[:, None])[self.robot]).sum(axis=1)
        # A route's finish: ready + distance / speed + services.
        self.finish = np.asarray(ev.ready)[self.robot] + self.distance / v[self.robot] + services

    def route(self, col: int) -> list[int]:
        """Task order of column ``col``."""
        u, i = int(self.subset[col]), int(self.robot[col])
        j, k = self._first[col], self._which[col]
        out = []
        while j >= 0:
            out.append(j)
            _, _, nj, nk = self.labels[(u, j, i)][k]
            u ^= 1 << j
            j, k = nj, nk
        return out


def _pareto(
    labels: list[tuple[float, float, int, int]],
) -> list[tuple[float, float, int, int]]:
    """The labels no other label beats on both of its first two values (ties: one kept)."""
    labels.sort(key=lambda t: (t[0], t[1]))
    out: list[tuple[float, float, int, int]] = []
    for lab in labels:
        if not out or lab[1] < out[-1][1] - 1e-12 * max(1.0, abs(out[-1][1])):
            out.append(lab)
    return out


def solve_labels(
    ev: CostEvaluator,
    params: MILPParams,
    budget: Budget,
    starts: Sequence[Sequence[Sequence[int]] | None],
    caps: Mapping[str, float] | None = None,
    columns: LabelColumns | None = None,
) -> FleetOutcome:
    """Set partitioning over :class:`LabelColumns`, for any objective and caps.

    ``minimise sum_c (w_d distance[c] + w_del delivery[c]) y[c] + w_m z``
    with every task in one chosen column, at most one column per robot,
    ``finish[c] y[c] <= z`` per robot, a row per cap on distance or delivery
    and the columns that finish after a makespan cap left out.

    Raises
    ------
    NoSolutionError
        If no plan exists within the caps or none was found in time.
    """
    caps = dict(caps or {})
    cols = columns if columns is not None else LabelColumns(ev)
    n, m = ev.costs.num_robots, ev.costs.num_tasks
    search = _Search(ev, budget, starts, caps)
    sel = np.flatnonzero(cols.finish <= within_cap(caps.get("makespan", np.inf)))
    nc = len(sel)
    has_z = ev.w_makespan > 0
    num_cols = nc + int(has_z)
    robot = cols.robot[sel]
    cap_rows = [
        (values[sel], caps[name])
        for name, values in (("distance", cols.distance), ("delivery", cols.delivery))
        if name in caps
    ]
    member = _members(cols.subset[sel], m)
    mat, row_lo, row_up = _partition_model(m, n, member, robot, cols.finish[sel], has_z, cap_rows)
    cost = ev.w_distance * cols.distance[sel] + ev.w_delivery * cols.delivery[sel]
    cost = np.concatenate([cost, [ev.w_makespan] if has_z else []])
    h = _highs(
        params,
        mat,
        row_lo,
        row_up,
        cost,
        0.0,
        np.concatenate([np.ones(nc), [np.inf] if has_z else []]),
        np.concatenate([np.ones(nc), [0] if has_z else []]),
    )
    search.watch(h)
    # Column of a route: a label of its robot and task set that is as good on both counts.
    by_key: dict[tuple[int, int], list[int]] = {}
    for p, k in enumerate(sel):
        by_key.setdefault((int(cols.robot[k]), int(cols.subset[k])), []).append(p)

    def vector(routes: Sequence[Sequence[int]]) -> np.ndarray | None:
        x = np.zeros(num_cols)
        for i, r in enumerate(routes):
            if not r:
                continue
            d, _, q = ev.route_stats(i, r)
            fits = [
                p
                for p in by_key.get((i, _mask(r)), [])
                if cols.distance[sel[p]] <= d + 1e-9 * max(1.0, d)
                and cols.delivery[sel[p]] <= q + 1e-9 * max(1.0, q)
            ]
            if not fits:
                return None
            x[fits[0]] = 1.0
        if has_z:
            x[-1] = float(np.max(cols.finish[sel][x[:nc] > 0.5], initial=0.0))
        return x

    def decode(col_value: np.ndarray) -> list[list[int]]:
        routes: list[list[int]] = [[] for _ in range(n)]
        for p in np.flatnonzero(col_value[:nc] > 0.5):
            routes[int(robot[p])] = cols.route(int(sel[p]))
        return routes

    start = None if search.best is None else vector(search.best)
    outcome, bound = search.run(h, start, decode)
    if outcome == "infeasible":
        raise _infeasible()
    lower = min(bound, search.key[0]) if outcome == "optimal" else bound
    return search.outcome(max(lower, simple_bound(ev)), outcome)


def _mask(route: Sequence[int]) -> int:
    out = 0
    for j in route:
        out |= 1 << int(j)
    return out


__all__ = [
    "LABEL_MAX_TASKS",
    "MAX_ARCS",
    "PROVEN_GAP",
    "FleetModel",
    "FleetOutcome",
    "InfeasibleError",
    "LabelColumns",
    "RouteColumns",
    "check_size",
    "robot_indexed",
    "solve_fleet",
    "solve_labels",
    "solve_partition",
    "within_cap",
]
