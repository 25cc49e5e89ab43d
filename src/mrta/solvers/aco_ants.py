"""What both colonies of ``aco`` share: the parameters and an ant's construction.

:mod:`mrta.solvers.aco` (the giant-tour colony for distance) and
:mod:`mrta.solvers.aco_timed` (the colony for the time objectives and
skills) read the same :class:`ACOParams` and build every ant with
:func:`construct`; keeping them here lets each colony import them without
importing the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from mrta.errors import InputError
from mrta.solvers import local_search as ls
from mrta.solvers.base import check_fraction, check_positive


@dataclass(frozen=True)
class ACOParams:
    """Parameters of the ``aco`` solver.

    Parameters
    ----------
    ants
        Ants per iteration.
    iterations
        Most iterations; the time limit or ``patience`` may stop it earlier.
    patience
        Stop after this many iterations without a better plan (0: never).
    beta
        Exponent of the distance heuristic ``1 / C[u, k]``.
    rho
        Evaporation rate of both layers, in (0, 1).
    tau_ratio
        ``tau_min / tau_max`` of the MAX-MIN bounds, in (0, 1).
    q0
        Probability of taking the most attractive move instead of sampling.
    best_every
        Every this many iterations the best plan so far deposits instead of
        the iteration's best.
    candidates
        Candidate-list length (nearest pickups) for construction and search.
    stall
        Iterations without improvement after which ruin and recreate runs.
    ruin_fraction
        Share of the tasks removed by one ruin (at least 2, at most ``ruin_max``).
    ruin_max
        Most tasks removed by one ruin.
    focus
        Focused ants: once a best plan exists, each ant chooses about this
        many of its steps by the colony's rule and follows the best plan in
        the others, so an iteration costs ``O(focus)`` local search instead of
        ``O(m)``. 0: every step is chosen (the paper's construction). ``None``
        (default): 0 up to :data:`FOCUS_ABOVE_TASKS` tasks, else
        :data:`FOCUS_STEPS`.
    """

    ants: int = 8
    iterations: int = 1000
    patience: int = 300
    beta: float = 2.0
    rho: float = 0.2
    tau_ratio: float = 0.001
    q0: float = 0.0
    best_every: int = 4
    candidates: int = 10
    stall: int = 5
    ruin_fraction: float = 0.15
    ruin_max: int = 30
    focus: int | None = None

    def __post_init__(self) -> None:
        check_positive("ants", self.ants)
        check_positive("iterations", self.iterations)
        check_positive("patience", self.patience, allow_zero=True)
        check_positive("beta", self.beta, allow_zero=True)
        check_fraction("rho", self.rho)
        check_fraction("tau_ratio", self.tau_ratio)
        check_fraction("q0", self.q0, closed=True)
        check_positive("best_every", self.best_every)
        check_positive("candidates", self.candidates)
        check_positive("stall", self.stall)
        check_fraction("ruin_fraction", self.ruin_fraction)
        check_positive("ruin_max", self.ruin_max)
        if self.focus is not None:
            check_positive("focus", self.focus, allow_zero=True)
        for name in (
            "ants",
            "iterations",
            "patience",
            "best_every",
            "candidates",
            "stall",
            "ruin_max",
            "focus",
        ):
            if getattr(self, name) is not None and int(getattr(self, name)) != getattr(self, name):
                value = getattr(self, name)
                raise InputError(f"parameter {name!r} must be an integer, got {value}")


#: Above this many tasks the ants are focused by default (see ``ACOParams.focus``).
FOCUS_ABOVE_TASKS = 2000
#: Freely chosen steps per focused ant by default.
FOCUS_STEPS = 100


@numba.njit(cache=True)
def construct(
    C: ls.Arcs,
    m: int,
    n: int,
    cand: np.ndarray,
    eta: np.ndarray,
    tau_assign: np.ndarray,
    tau_seq: np.ndarray,
    tau_rest: float,
    beta: float,
    q0: float,
    best_succ: np.ndarray,
    p_free: float,
    u: np.ndarray,
    order: np.ndarray,
    counts: np.ndarray,
) -> None:
    """One solution per ant (row of ``u``), all routes grown together.

    ``cand[x]`` are the candidate next tasks after node ``x`` (a task or a
    depot), ``eta[x, c]`` their heuristic values ``(1 / c(x, cand))**beta``
    and ``tau_seq[x, c]`` their sequence pheromone; an arc off the candidate
    lists has pheromone ``tau_rest``.

    Focused ants (``p_free < 1``, after Skinderowicz's focused ACO for large
    TSPs): a step is chosen by the rule above only with probability
    ``p_free`` (``u[a, step, 2] < p_free``); otherwise a robot whose route
    end has an open successor in the best plan (``best_succ``) takes it, so
    the ant differs from the best plan in about ``p_free * m`` places and its
    local search has only those to repair. Writes ``order[a]`` (tasks robot
    by robot) and ``counts[a]`` (route lengths).
    """
    A = u.shape[0]
    K = cand.shape[1]
    visited = np.zeros(m, dtype=np.bool_)
    unv = np.empty(m, dtype=np.int64)
    where = np.empty(m, dtype=np.int64)
    ends = np.empty(n, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    nxt = np.empty(m, dtype=np.int64)
    bi = np.empty(n * K, dtype=np.int64)
    bk = np.empty(n * K, dtype=np.int64)
    bw = np.empty(n * K)
    wr = np.empty(n)
    for a in range(A):
        for j in range(m):
            visited[j] = False
            unv[j] = j
            where[j] = j
        num_unv = m
        for i in range(n):
            ends[i] = m + i
            first[i] = -1
            counts[a, i] = 0
        for step in range(m):
            ua = u[a, step, 0]
            ub = u[a, step, 1]
            ci = -1
            ck = -1
            if p_free < 1.0 and u[a, step, 2] >= p_free:
                # follow the best plan: the first robot (from a random one on)
                # whose route end's successor there is still open
                i0 = min(int(ub * n), n - 1)
                for di in range(n):
                    i = (i0 + di) % n
                    k = best_succ[ends[i]]
                    if k >= 0 and not visited[k]:
                        ci = i
                        ck = k
                        break
            if ci >= 0:
                num_unv = _take(ci, ck, m, visited, unv, where, num_unv, ends, first, nxt)
                counts[a, ci] += 1
                continue
            total = 0.0
            nb = 0
            for i in range(n):
                x = ends[i]
                for c in range(K):
                    k = cand[x, c]
                    if k < 0 or visited[k]:
                        continue
                    w = tau_assign[k, i] * eta[x, c]
                    if x < m:
                        w *= tau_seq[x, c]
                    bi[nb] = i
                    bk[nb] = k
                    bw[nb] = w
                    total += w
                    nb += 1
            if nb > 0 and total > 0.0:
                if ua < q0:
                    best = -1.0
                    for b in range(nb):
                        if bw[b] > best:
                            best = bw[b]
                            ci = bi[b]
                            ck = bk[b]
                else:
                    target = ub * total
                    acc = 0.0
                    ci = bi[nb - 1]
                    ck = bk[nb - 1]
                    for b in range(nb):
                        acc += bw[b]
                        if acc >= target:
                            ci = bi[b]
                            ck = bk[b]
                            break
            else:
                # every candidate is taken: a random open task, to a robot
                # drawn by the same rule
                ck = unv[min(int(ua * num_unv), num_unv - 1)]
                total = 0.0
                for i in range(n):
                    x = ends[i]
                    w = tau_assign[ck, i] * (1.0 / (ls.arc(C, x, ck) + 1e-9)) ** beta
                    if x < m:
                        w *= _tau_of(cand, tau_seq, tau_rest, x, ck)
                    wr[i] = w
                    total += w
                target = ub * total
                acc = 0.0
                ci = n - 1
                for i in range(n):
                    acc += wr[i]
                    if acc >= target:
                        ci = i
                        break
            num_unv = _take(ci, ck, m, visited, unv, where, num_unv, ends, first, nxt)
            counts[a, ci] += 1
        p = 0
        for i in range(n):
            x = first[i]
            for _ in range(counts[a, i]):
                order[a, p] = x
                p += 1
                x = nxt[x]


@numba.njit(cache=True)
def _take(
    ci: int,
    ck: int,
    m: int,
    visited: np.ndarray,
    unv: np.ndarray,
    where: np.ndarray,
    num_unv: int,
    ends: np.ndarray,
    first: np.ndarray,
    nxt: np.ndarray,
) -> int:
    """Append task ``ck`` to robot ``ci``'s route; the open list's new length."""
    visited[ck] = True
    wpos = where[ck]
    last = unv[num_unv - 1]
    unv[wpos] = last
    where[last] = wpos
    x = ends[ci]
    if x >= m:
        first[ci] = ck
    else:
        nxt[x] = ck
    ends[ci] = ck
    return num_unv - 1


@numba.njit(cache=True)
def slot(cand: np.ndarray, x: int, k: int) -> int:
    """Index of task ``k`` in node ``x``'s candidate list, or -1."""
    for c in range(cand.shape[1]):
        if cand[x, c] == k:
            return c
    return -1


@numba.njit(cache=True)
def _tau_of(cand: np.ndarray, tau_seq: np.ndarray, tau_rest: float, x: int, k: int) -> float:
    """Sequence pheromone of the arc ``x -> k``."""
    c = slot(cand, x, k)
    return float(tau_seq[x, c]) if c >= 0 else tau_rest
