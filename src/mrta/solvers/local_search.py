"""Local search for the multi-robot problem in its giant-tour form (numba).

The problem (open routes, one start per robot, asymmetric transition costs)
is an asymmetric TSP on ``N = m + n`` nodes: tasks ``0..m-1`` and one *depot*
node ``m + i`` per robot ``i``. A plan is one cycle through all nodes; the
tasks that follow depot ``m + i`` up to the next depot are robot ``i``'s
route. Arc costs (:func:`arc`)::

    c(j, k)     = T[j, k]   task -> task
    c(m + i, k) = S[i, k]   robot i's start -> its first task
    c(u, m + i) = 0         ending a route (or a robot left idle)

so every cycle is a plan and its cost is the plan's distance minus the
constant ``sum(L)``. The arcs are read from ``S`` and ``T`` themselves
(:func:`giant_costs` packs them with ``m`` and ``big`` into one tuple ``C``):
no ``N x N`` copy is made, which matters at 10 000 tasks where ``T`` alone is
400 MB. The cycle is kept as an array ``tour`` with ``tour[0]`` always a
depot, so each route is a contiguous block and no move wraps around the
array's end.

Moves (each with an O(1) delta; all keep the plan valid):

- **relocate**: a string of 1-3 tasks moves elsewhere, same or another route,
  optionally reversed (intra-route or-opt and inter-route relocate);
- **swap**: two tasks exchange places (same or different routes);
- **2-opt***: two routes exchange their tails (tail exchange);
- **or-3opt**: two consecutive blocks of the cycle exchange places (the one
  3-opt move that keeps every arc's direction, so it is exact for asymmetric
  costs; blocks may span routes);
- **2-opt**: a block inside one route is reversed; its delta uses per-route
  prefix sums of forward and backward arc costs, so reversal is priced
  exactly although ``T`` is asymmetric.

:func:`local_search` applies the best improving move around each node of a
work queue (nodes whose arcs changed re-enter it: don't-look bits) until the
queue is empty or an evaluation cap is hit, so a caller can check its time
budget between calls. Neighbourhoods are granular: neighbours come from
candidate lists (the ``k`` cheapest arcs into and out of each node,
:func:`candidate_lists`), so one pass costs ``O(N k)`` however large ``m``
is. Impossible moves (infinite costs) are priced at a large finite ``big``
cost that no improving move can add. Every delta is summed in float64, also
when ``T`` is float32.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numba import types
from numba.extending import overload

from mrta.costs import CostMatrices

#: Moves whose delta is above ``-EPS`` count as not improving.
EPS = 1e-9

MOVE_RELOCATE = 1
MOVE_SWAP = 2
MOVE_TWO_OPT_STAR = 3
MOVE_OR3 = 4
MOVE_REVERSE = 5

#: Giant-tour arc costs: the dense ``N x N`` matrix (small instances) or
#: ``(T, S, m, big)`` read in place (large ones); see :func:`giant_costs`.
Arcs = np.ndarray | tuple[np.ndarray, np.ndarray, int, float]

#: Up to this size (bytes) the giant-tour arcs are one dense matrix.
DENSE_MAX_BYTES = 1 << 25


def arc(C: Arcs, u: int, v: int) -> float:
    """Cost of the giant-tour arc ``u -> v`` in float64 (``big`` for impossible ones).

    Compiled code gets the same through :func:`_arc_overload`, specialised on
    the kind of ``C``.
    """
    if isinstance(C, np.ndarray):
        return float(C[u, v])
    T, S, m, big = C
    if v >= m:
        return 0.0
    x = big if u == v else (T[u, v] if u < m else S[u - m, v])
    return float(x) if x < big else big


@overload(arc)
def _arc_overload(C: Any, u: Any, v: Any) -> Any:
    # the compiled versions must repeat this signature exactly, annotations included
    if isinstance(C, types.Array):

        def dense(C: Any, u: Any, v: Any) -> Any:  # pragma: no cover - compiled
            return float(C[u, v])

        return dense

    def lookup(C: Any, u: Any, v: Any) -> Any:  # pragma: no cover - compiled
        m = C[2]
        if v >= m:
            return 0.0
        big = C[3]
        if u < m:
            if u == v:
                return big
            x = C[0][u, v]
        else:
            x = C[1][u - m, v]
        return float(x) if x < big else big

    return lookup


def num_nodes(C: Arcs) -> int:
    """Number of giant-tour nodes ``N = m + n``."""
    if isinstance(C, np.ndarray):
        return int(C.shape[0])
    return int(C[0].shape[0] + C[1].shape[0])


@numba.njit(cache=True)
def _bound(T: np.ndarray, S: np.ndarray) -> float:
    """Sum over tasks of the dearest finite arc into it (diagonal of ``T`` left out)."""
    m = T.shape[1]
    top = np.zeros(m)
    for u in range(T.shape[0]):
        for v in range(m):
            x = T[u, v]
            if u != v and x < np.inf and x > top[v]:
                top[v] = x
    for u in range(S.shape[0]):
        for v in range(m):
            x = S[u, v]
            if x < np.inf and x > top[v]:
                top[v] = x
    return float(top.sum())


def giant_costs(costs: CostMatrices) -> tuple[Arcs, float]:
    """The giant-tour arcs ``C`` and the ``big`` cost.

    Infinite entries (impossible moves) cost ``big``, a finite cost larger
    than any plan without them, so local search removes them and never adds
    one in an improving move. While the ``N x N`` matrix of all arcs fits in
    :data:`DENSE_MAX_BYTES` (up to about 2000 tasks) ``C`` is that matrix:
    one load per arc keeps the search about four times faster than looking
    arcs up in ``S`` and ``T`` (``benchmarks/scale.py``), at a small memory
    cost. Above, ``C = (T, S, m, big)`` holds the matrices of ``costs``
    themselves: no copy of ``T``.
    """
    m = costs.num_tasks
    T = np.asarray(costs.T)
    S = np.asarray(costs.S)
    bound = _bound(T, S) if m else 0.0
    big = 10.0 * (bound + 1.0)
    C: Arcs = (T, S, int(m), float(big))
    N = m + costs.num_robots
    if N * N * 8 <= DENSE_MAX_BYTES:
        C = dense_arcs(C)
    return C, big


def dense_arcs(C: Arcs) -> np.ndarray:
    """The ``N x N`` matrix of :func:`arc`."""
    if isinstance(C, np.ndarray):
        return C
    T, S, m, big = C
    N = m + S.shape[0]
    D = np.zeros((N, N))
    D[:m, :m] = T
    D[m:, :m] = S
    into = D[:, :m]
    into[np.arange(m), np.arange(m)] = big
    into[into >= big] = big
    return D


@numba.njit(cache=True)
def _insert(val: np.ndarray, idx: np.ndarray, num: int, x: float, c: int) -> int:
    """Insert ``(x, c)`` into the sorted top list ``val``/``idx`` holding ``num``; new count.

    Ties keep the entry inserted first in front.
    """
    k = val.shape[0]
    if num == k and x >= val[k - 1]:
        return num
    q = num if num < k else k - 1
    while q > 0 and val[q - 1] > x:
        val[q] = val[q - 1]
        idx[q] = idx[q - 1]
        q -= 1
    val[q] = x
    idx[q] = c
    return num + 1 if num < k else num


@numba.njit(cache=True)
def _smallest_rows(M: np.ndarray, k: int, diag: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices and values of the ``k`` smallest entries of each row, cheapest first.

    Column ``r + diag`` of row ``r`` is skipped; ties keep the lower column first.
    """
    rows, cols = M.shape
    out = np.empty((rows, k), dtype=np.int64)
    val = np.empty((rows, k))
    if k == 0:
        return out, val
    for r in range(rows):
        num = int(0)
        vr = val[r]
        ir = out[r]
        for c in range(cols):
            if c != r + diag:
                num = _insert(vr, ir, num, float(M[r, c]), c)
    return out, val


@numba.njit(cache=True)
def _smallest_tiled(M: np.ndarray, k: int, mode: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_smallest_rows` of a square ``M`` transposed (``mode`` 1: entry ``M[c, r]``)
    or symmetrised (``mode`` 2: ``min(M[r, c], M[c, r])``), the diagonal skipped.

    Reads ``M`` in 64 x 64 tiles, so the transposed reads stay in cache.
    """
    m = M.shape[0]
    out = np.empty((m, k), dtype=np.int64)
    val = np.empty((m, k))
    num = np.zeros(m, dtype=np.int64)
    if k == 0:
        return out, val
    B = 64
    for r0 in range(0, m, B):
        r1 = min(m, r0 + B)
        for c0 in range(0, m, B):
            c1 = min(m, c0 + B)
            for r in range(r0, r1):
                vr = val[r]
                ir = out[r]
                nr = num[r]
                for c in range(c0, c1):
                    if c == r:
                        continue
                    x = float(M[c, r])
                    if mode == 2:
                        y = float(M[r, c])
                        if y < x:
                            x = y
                    nr = _insert(vr, ir, nr, x, c)
                num[r] = nr
    return out, val


def _frozen(M: np.ndarray) -> np.ndarray:
    """A read-only C-contiguous view of ``M`` (a copy only if ``M`` is not contiguous).

    The kernels get every matrix read-only, so numba compiles them once (a
    writable and a read-only array are two signatures).
    """
    out = np.ascontiguousarray(M).view()
    out.setflags(write=False)
    return out


def smallest_k(M: np.ndarray, k: int) -> np.ndarray:
    """Column indices of the ``k`` smallest entries of each row, cheapest first.

    The diagonal (column ``r`` of row ``r``) is skipped; ties keep the lower
    column first.
    """
    return _smallest_rows(_frozen(M), int(k), 0)[0]


def near_lists(T: np.ndarray, k: int) -> np.ndarray:
    """For each task, the ``k`` nearest tasks by ``min(T[j, k], T[k, j])`` (no copy of ``T``)."""
    return _smallest_tiled(_frozen(T), int(k), 2)[0]


@numba.njit(cache=True)
def _merge_depots(S: np.ndarray, out: np.ndarray, val: np.ndarray, num: int) -> None:
    """Insert the depot arcs ``S[i, v]`` (node ``m + i``) into each task's in-list."""
    n, m = S.shape
    for v in range(m):
        cnt = num
        vv = val[v]
        iv = out[v]
        for i in range(n):
            cnt = _insert(vv, iv, cnt, float(S[i, v]), m + i)


def candidate_lists(C: Arcs, m: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` cheapest arcs out of and into every node (``k`` capped at ``m - 1``).

    Returns ``(cand_out, cand_in)``: ``cand_out[u]`` lists tasks ``v`` by
    increasing ``c(u, v)``; ``cand_in[v]`` lists nodes ``u`` (tasks and depots)
    by increasing ``c(u, v)`` (rows of depots ``v`` are unused zeros). Arcs
    into depots are all free and so are left out. Built from ``T`` and ``S``
    directly: ``O(m**2)`` time, ``O(N k)`` memory.
    """
    N = num_nodes(C)
    kk = max(0, min(k, m - 1))
    out = np.empty((N, kk), dtype=np.int64)
    inn = np.zeros((N, kk), dtype=np.int64)
    if kk == 0:
        return out, inn
    if isinstance(C, np.ndarray):
        into = _frozen(C[:, :m])
        out[:] = _smallest_rows(into, kk, 0)[0]
        inn[:m] = _smallest_rows(_frozen(into.T), kk, 0)[0]
        return out, inn
    T, S, _, _ = C
    T, S = _frozen(T), _frozen(S)
    out[:m] = _smallest_rows(T, kk, 0)[0]
    out[m:] = _smallest_rows(S, kk, m)[0]
    # into task v: the kk cheapest tasks (tiled transposed pass), then the depots merged in
    in_t, in_val = _smallest_tiled(T, kk, 1)
    _merge_depots(S, in_t, in_val, kk)
    inn[:m] = in_t
    return out, inn


@numba.njit(cache=True)
def arc_values(C: Arcs, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``arc(C, rows[p], cols[p, q])`` for a ``(len(rows), k)`` array of heads ``cols``."""
    out = np.empty(cols.shape)
    for p in range(cols.shape[0]):
        for q in range(cols.shape[1]):
            out[p, q] = arc(C, rows[p], cols[p, q])
    return out


# ---------------------------------------------------------------------------
# Tour bookkeeping


@numba.njit(cache=True)
def build_tour(m: int, n: int, order: np.ndarray, counts: np.ndarray, tour: np.ndarray) -> None:
    """Write the giant tour of routes given robot by robot (``order``, ``counts``)."""
    p = 0
    q = 0
    for i in range(n):
        tour[p] = m + i
        p += 1
        for _ in range(counts[i]):
            tour[p] = order[q]
            p += 1
            q += 1


@numba.njit(cache=True)
def refresh(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    lo: int,
    hi: int,
) -> None:
    """Recompute positions, route ids and prefix sums of the routes covering ``lo..hi``.

    ``F[p]`` is the cost from the route's depot up to position ``p`` along the
    route, ``R[p]`` the same with every arc taken backwards, ``A[p]`` the cost
    of the arc leaving position ``p`` (0 into a depot): the removed arcs of a
    move are read from ``A`` (a small array) instead of the cost matrix.
    """
    N = tour.shape[0]
    p = lo
    while tour[p] < m:
        p -= 1
    r = tour[p] - m
    while p < N:
        u = tour[p]
        if u >= m:
            if p > 0:
                A[p - 1] = 0.0
            if p > hi:
                break
            r = u - m
            F[p] = 0.0
            R[p] = 0.0
        else:
            c = arc(C, tour[p - 1], u)
            A[p - 1] = c
            F[p] = F[p - 1] + c
            R[p] = R[p - 1] + arc(C, u, tour[p - 1])
        pos[u] = p
        route[u] = r
        p += 1
    if p == N:
        A[N - 1] = 0.0


@numba.njit(cache=True)
def tour_cost(C: Arcs, tour: np.ndarray) -> float:
    """Sum of ``C`` over the cycle's arcs."""
    N = tour.shape[0]
    total = 0.0
    for p in range(N - 1):
        total += arc(C, tour[p], tour[p + 1])
    total += arc(C, tour[N - 1], tour[0])
    return float(total)


@numba.njit(cache=True)
def _reverse(tour: np.ndarray, i: int, j: int) -> None:
    while i < j:
        t = tour[i]
        tour[i] = tour[j]
        tour[j] = t
        i += 1
        j -= 1


@numba.njit(cache=True)
def _swap_blocks(tour: np.ndarray, a1: int, a2: int, b1: int, b2: int) -> None:
    """``[a1..a2] M [b1..b2]`` -> ``[b1..b2] M [a1..a2]`` (blocks may be empty)."""
    _reverse(tour, a1, a2)
    _reverse(tour, a2 + 1, b1 - 1)
    _reverse(tour, b1, b2)
    _reverse(tour, a1, b2)


@numba.njit(cache=True)
def _move_blocks(
    tour: np.ndarray,
    pos: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    a1: int,
    a2: int,
    b1: int,
    b2: int,
) -> None:
    """:func:`_swap_blocks` on the tour and, alike, on its prefix sums; positions updated.

    Routes that lie wholly inside a moved stretch keep their prefix sums (they
    are measured from each route's own depot), so only the routes that a move
    cuts need :func:`refresh` afterwards: a move between two far-apart routes
    costs a memory shift of the stretch between them, not a cost lookup per
    node.
    """
    _swap_blocks(tour, a1, a2, b1, b2)
    _swap_blocks(F, a1, a2, b1, b2)
    _swap_blocks(R, a1, a2, b1, b2)
    _swap_blocks(A, a1, a2, b1, b2)
    for p in range(a1, b2 + 1):
        pos[tour[p]] = p


@numba.njit(cache=True)
def _succ(tour: np.ndarray, pos: np.ndarray, u: int) -> int:
    p = pos[u] + 1
    return int(tour[p] if p < tour.shape[0] else tour[0])


@numba.njit(cache=True)
def _pred(tour: np.ndarray, pos: np.ndarray, u: int) -> int:
    p = pos[u] - 1
    return int(tour[p] if p >= 0 else tour[tour.shape[0] - 1])


@numba.njit(cache=True)
def _route_end(m: int, tour: np.ndarray, p: int) -> int:
    """Last position of the route holding position ``p``."""
    N = tour.shape[0]
    q = p + 1
    while q < N and tour[q] < m:
        q += 1
    return q - 1


# ---------------------------------------------------------------------------
# Move deltas (``inf`` for a move that is not valid) and their application


@numba.njit(cache=True)
def delta_relocate(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    A: np.ndarray,
    s: int,
    length: int,
    w: int,
    rev: bool,
) -> float:
    """Move the string of ``length`` tasks starting at task ``s`` to just after node ``w``.

    With ``rev`` the string is inserted reversed.
    """
    N = tour.shape[0]
    if s >= m or length < 1:
        return np.inf
    ps = pos[s]
    pt = ps + length - 1
    if pt >= N:
        return np.inf
    for q in range(ps, pt + 1):
        if tour[q] >= m:
            return np.inf
    pw = pos[w]
    if ps - 1 <= pw <= pt:
        return np.inf
    t = tour[pt]
    p = tour[ps - 1]
    q = tour[pt + 1] if pt + 1 < N else tour[0]
    v = tour[pw + 1] if pw + 1 < N else tour[0]
    d = arc(C, p, q) - A[ps - 1] - A[pt] - A[pw]
    if rev:
        d += arc(C, w, t) + arc(C, s, v)
        for x in range(ps, pt):
            d += arc(C, tour[x + 1], tour[x]) - A[x]
    else:
        d += arc(C, w, s) + arc(C, t, v)
    return float(d)


@numba.njit(cache=True)
def apply_relocate(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    s: int,
    length: int,
    w: int,
    rev: bool,
) -> None:
    """Apply :func:`delta_relocate`'s move (assumed valid)."""
    ps = pos[s]
    pt = ps + length - 1
    pw = pos[w]
    if pw > pt:
        # [s..t][pt+1..pw] -> [pt+1..pw][s..t]
        _move_blocks(tour, pos, F, R, A, ps, pt, pt + 1, pw)
        if rev:
            _reverse(tour, pw - length + 1, pw)
        # the source route (s's old predecessor stays at ps - 1), then the target
        refresh(C, m, tour, pos, route, F, R, A, ps - 1, ps - 1)
        refresh(C, m, tour, pos, route, F, R, A, pw, pw)
    else:
        # [pw+1..ps-1][s..t] -> [s..t][pw+1..ps-1]
        _move_blocks(tour, pos, F, R, A, pw + 1, ps - 1, ps, pt)
        if rev:
            _reverse(tour, pw + 1, pw + length)
        # the target route (w stays at pw), then the source (s's old predecessor is at pt)
        refresh(C, m, tour, pos, route, F, R, A, pw, pw)
        refresh(C, m, tour, pos, route, F, R, A, pt, pt)


@numba.njit(cache=True)
def delta_swap(
    C: Arcs, m: int, tour: np.ndarray, pos: np.ndarray, A: np.ndarray, j: int, k: int
) -> float:
    """Exchange the places of tasks ``j`` and ``k``."""
    if j >= m or k >= m or j == k:
        return np.inf
    if pos[j] > pos[k]:
        j, k = k, j
    pj = _pred(tour, pos, j)
    sj = _succ(tour, pos, j)
    pk = _pred(tour, pos, k)
    sk = _succ(tour, pos, k)
    gain = A[pos[pj]] + A[pos[j]] + A[pos[k]]
    if sj == k:
        return float(arc(C, pj, k) + arc(C, k, j) + arc(C, j, sk) - gain)
    gain += A[pos[pk]]
    return float(arc(C, pj, k) + arc(C, k, sj) + arc(C, pk, j) + arc(C, j, sk) - gain)


@numba.njit(cache=True)
def apply_swap(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    j: int,
    k: int,
) -> None:
    """Apply :func:`delta_swap`'s move."""
    pj = pos[j]
    pk = pos[k]
    tour[pj] = k
    tour[pk] = j
    refresh(C, m, tour, pos, route, F, R, A, pj, pj)
    refresh(C, m, tour, pos, route, F, R, A, pk, pk)


@numba.njit(cache=True)
def delta_two_opt_star(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    A: np.ndarray,
    route: np.ndarray,
    x: int,
    y: int,
) -> float:
    """Exchange the tail after node ``x`` with the tail after node ``y`` (other routes).

    ``x`` and ``y`` are a task or a depot; their routes become
    ``..x, (y's tail)`` and ``..y, (x's tail)``.
    """
    if route[x] == route[y]:
        return np.inf
    xs = _succ(tour, pos, x)
    ys = _succ(tour, pos, y)
    if xs >= m and ys >= m:
        return np.inf
    return float(arc(C, x, ys) + arc(C, y, xs) - A[pos[x]] - A[pos[y]])


@numba.njit(cache=True)
def apply_two_opt_star(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    x: int,
    y: int,
) -> None:
    """Apply :func:`delta_two_opt_star`'s move."""
    if pos[x] > pos[y]:
        x, y = y, x
    px = pos[x]
    py = pos[y]
    ex = _route_end(m, tour, px)
    ey = _route_end(m, tour, py)
    _move_blocks(tour, pos, F, R, A, px + 1, ex, py + 1, ey)
    # x's route now ends in y's tail; y's route (still ending at ey) in x's
    refresh(C, m, tour, pos, route, F, R, A, px, px)
    refresh(C, m, tour, pos, route, F, R, A, ey, ey)


@numba.njit(cache=True)
def delta_or3(
    C: Arcs, m: int, tour: np.ndarray, pos: np.ndarray, A: np.ndarray, a: int, c: int, e: int
) -> float:
    """Or-3opt: remove the arcs leaving ``a``, ``c``, ``e`` (in cycle order) and
    reconnect ``a -> succ(c)``, ``e -> succ(a)``, ``c -> succ(e)``: the blocks
    ``succ(a)..c`` and ``succ(c)..e`` exchange places, keeping every arc's direction.
    """
    N = tour.shape[0]
    pa = pos[a]
    oc = (pos[c] - pa + N) % N
    oe = (pos[e] - pa + N) % N
    if not (1 <= oc < oe <= N - 1):
        return np.inf
    b = _succ(tour, pos, a)
    d = _succ(tour, pos, c)
    f = _succ(tour, pos, e)
    removed = A[pa] + A[pos[c]] + A[pos[e]]
    return float(arc(C, a, d) + arc(C, e, b) + arc(C, c, f) - removed)


@numba.njit(cache=True)
def apply_or3(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    a: int,
    c: int,
    e: int,
) -> None:
    """Apply :func:`delta_or3`'s move."""
    i = pos[a]
    j = pos[c]
    k = pos[e]
    # sort the three cut positions; swapping the two inner blocks is the same
    # cyclic reconnection whichever of the three blocks holds position 0
    if i > j:
        i, j = j, i
    if j > k:
        j, k = k, j
    if i > j:
        i, j = j, i
    _move_blocks(tour, pos, F, R, A, i + 1, j, j + 1, k)
    # only the routes holding one of the three new junctions changed
    refresh(C, m, tour, pos, route, F, R, A, i, i)
    refresh(C, m, tour, pos, route, F, R, A, i + k - j, i + k - j)
    refresh(C, m, tour, pos, route, F, R, A, k, k)


@numba.njit(cache=True)
def delta_reverse(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    a: int,
    b: int,
) -> float:
    """2-opt inside one route: reverse the tasks ``succ(a)..b`` (``a`` before ``b``)."""
    if b >= m or route[a] != route[b]:
        return np.inf
    pa = pos[a]
    pb = pos[b]
    if pb < pa + 2:
        return np.inf
    N = tour.shape[0]
    a2 = tour[pa + 1]
    b2 = tour[pb + 1] if pb + 1 < N else tour[0]
    inner = (R[pb] - R[pa + 1]) - (F[pb] - F[pa + 1])
    return float(arc(C, a, b) + arc(C, a2, b2) - A[pa] - A[pb] + inner)


@numba.njit(cache=True)
def apply_reverse(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    a: int,
    b: int,
) -> None:
    """Apply :func:`delta_reverse`'s move."""
    lo = pos[a] + 1
    hi = pos[b]
    _reverse(tour, lo, hi)
    refresh(C, m, tour, pos, route, F, R, A, lo, hi)


# ---------------------------------------------------------------------------
# The search


@numba.njit(cache=True)
def _push(queue: np.ndarray, inq: np.ndarray, qs: np.ndarray, u: int) -> None:
    if inq[u]:
        return
    N = queue.shape[0]
    queue[(qs[0] + qs[1]) % N] = u
    qs[1] += 1
    inq[u] = True


@numba.njit(cache=True)
def local_search(
    C: Arcs,
    m: int,
    cand_out: np.ndarray,
    cand_in: np.ndarray,
    k_or3: int,
    tour: np.ndarray,
    pos: np.ndarray,
    route: np.ndarray,
    F: np.ndarray,
    R: np.ndarray,
    A: np.ndarray,
    queue: np.ndarray,
    inq: np.ndarray,
    qs: np.ndarray,
    max_evals: int,
) -> tuple[float, int, int]:
    """Improve the tour until the work queue is empty or ``max_evals`` is spent.

    For the node ``u`` at the head of the queue, the best improving move that
    touches ``u`` (over every neighbourhood) is applied and the ends of every
    changed arc re-enter the queue. ``qs`` holds the queue's head and length
    and persists between calls, so a capped call can be resumed.

    Returns ``(delta, moves, done)``: the total cost change (negative), the
    number of moves applied and 1 when the queue ran empty (a local optimum).
    """
    N = tour.shape[0]
    K = cand_out.shape[1]
    K3 = min(K, k_or3)
    evals = 0
    moves = 0
    total = 0.0
    while qs[1] > 0:
        if evals >= max_evals:
            return total, moves, 0
        u = queue[qs[0]]
        qs[0] = (qs[0] + 1) % N
        qs[1] -= 1
        inq[u] = False
        best = -EPS
        btype = 0
        b1 = int(0)
        b2 = int(0)
        b3 = int(0)
        brev = bool(False)
        pu = pos[u]
        su = tour[pu + 1] if pu + 1 < N else tour[0]
        if u < m:
            # relocate strings starting at u, forward and reversed
            pu_pred = tour[pu - 1]
            for length in range(1, 4):
                pt = pu + length - 1
                if pt >= N or tour[pt] >= m:
                    break
                t = tour[pt]
                for c in range(K):
                    w = cand_in[u, c]
                    d = delta_relocate(C, m, tour, pos, A, u, length, w, False)
                    evals += 1
                    if d < best:
                        best, btype, b1, b2, b3, brev = d, MOVE_RELOCATE, u, length, w, False
                    v = cand_out[t, c]
                    w = _pred(tour, pos, v)
                    d = delta_relocate(C, m, tour, pos, A, u, length, w, False)
                    evals += 1
                    if d < best:
                        best, btype, b1, b2, b3, brev = d, MOVE_RELOCATE, u, length, w, False
                    if length > 1:
                        w = cand_in[t, c]
                        d = delta_relocate(C, m, tour, pos, A, u, length, w, True)
                        evals += 1
                        if d < best:
                            best, btype, b1, b2, b3, brev = d, MOVE_RELOCATE, u, length, w, True
                        v = cand_out[u, c]
                        w = _pred(tour, pos, v)
                        d = delta_relocate(C, m, tour, pos, A, u, length, w, True)
                        evals += 1
                        if d < best:
                            best, btype, b1, b2, b3, brev = d, MOVE_RELOCATE, u, length, w, True
            # swap u with a task that fits after u's predecessor or before u's successor
            for c in range(K):
                k = cand_out[pu_pred, c]
                d = delta_swap(C, m, tour, pos, A, u, k)
                evals += 1
                if d < best:
                    best, btype, b1, b2 = d, MOVE_SWAP, u, k
                if su < m:
                    k = cand_in[su, c]
                    if k < m:
                        d = delta_swap(C, m, tour, pos, A, u, k)
                        evals += 1
                        if d < best:
                            best, btype, b1, b2 = d, MOVE_SWAP, u, k
        for c in range(K):
            v = cand_out[u, c]
            # 2-opt*: new arc u -> v, v in another route
            if route[v] != route[u]:
                y = _pred(tour, pos, v)
                d = delta_two_opt_star(C, m, tour, pos, A, route, u, y)
                evals += 1
                if d < best:
                    best, btype, b1, b2 = d, MOVE_TWO_OPT_STAR, u, y
            else:
                # 2-opt inside the route: new arc u -> v, reverse succ(u)..v
                if pos[v] > pu + 1:
                    d = delta_reverse(C, m, tour, pos, route, F, R, A, u, v)
                    evals += 1
                    if d < best:
                        best, btype, b1, b2 = d, MOVE_REVERSE, u, v
            # or-3opt: new arcs u -> v and e -> succ(u)
            if c < K3 and v != su:
                cc = _pred(tour, pos, v)
                g1 = A[pu] + A[pos[cc]] - arc(C, u, v)
                if g1 > 0.0 and su < m:
                    for c2 in range(K3):
                        e = cand_in[su, c2]
                        d = delta_or3(C, m, tour, pos, A, u, cc, e)
                        evals += 1
                        if d < best:
                            best, btype, b1, b2, b3 = d, MOVE_OR3, u, cc, e
        if btype == 0:
            continue
        touched = np.empty(8, dtype=np.int64)
        nt = 0
        if btype == MOVE_RELOCATE:
            s, length, w = b1, b2, b3
            pt = pos[s] + length - 1
            touched[0] = tour[pos[s] - 1]
            touched[1] = tour[pt + 1] if pt + 1 < N else tour[0]
            touched[2] = w
            touched[3] = _succ(tour, pos, w)
            touched[4] = s
            touched[5] = tour[pt]
            nt = 6
            apply_relocate(C, m, tour, pos, route, F, R, A, s, length, w, brev)
        elif btype == MOVE_SWAP:
            j, k = b1, b2
            touched[0] = _pred(tour, pos, j)
            touched[1] = _succ(tour, pos, j)
            touched[2] = _pred(tour, pos, k)
            touched[3] = _succ(tour, pos, k)
            touched[4] = j
            touched[5] = k
            nt = 6
            apply_swap(C, m, tour, pos, route, F, R, A, j, k)
        elif btype == MOVE_TWO_OPT_STAR:
            x, y = b1, b2
            touched[0] = x
            touched[1] = _succ(tour, pos, x)
            touched[2] = y
            touched[3] = _succ(tour, pos, y)
            nt = 4
            apply_two_opt_star(C, m, tour, pos, route, F, R, A, x, y)
        elif btype == MOVE_OR3:
            a, cc, e = b1, b2, b3
            touched[0] = a
            touched[1] = _succ(tour, pos, a)
            touched[2] = cc
            touched[3] = _succ(tour, pos, cc)
            touched[4] = e
            touched[5] = _succ(tour, pos, e)
            nt = 6
            apply_or3(C, m, tour, pos, route, F, R, A, a, cc, e)
        else:
            a, b = b1, b2
            touched[0] = a
            touched[1] = _succ(tour, pos, a)
            touched[2] = b
            touched[3] = _succ(tour, pos, b)
            nt = 4
            apply_reverse(C, m, tour, pos, route, F, R, A, a, b)
        total += best
        moves += 1
        for q in range(nt):
            _push(queue, inq, qs, touched[q])
    return total, moves, 1


# ---------------------------------------------------------------------------
# Python-side state


class TourState:
    """A giant tour with its bookkeeping arrays and work queue.

    Parameters
    ----------
    C
        Giant-tour costs from :func:`giant_costs`.
    m
        Number of tasks (nodes ``0..m-1``); the remaining nodes are depots.
    """

    def __init__(self, C: Arcs, m: int) -> None:
        self.C = C
        self.m = m
        N = num_nodes(C)
        self.n = N - m
        self.tour = np.empty(N, dtype=np.int64)
        self.pos = np.empty(N, dtype=np.int64)
        self.route = np.empty(N, dtype=np.int64)
        self.F = np.zeros(N)
        self.R = np.zeros(N)
        self.A = np.zeros(N)
        self.queue = np.empty(N, dtype=np.int64)
        self.inq = np.zeros(N, dtype=np.bool_)
        self.qs = np.zeros(2, dtype=np.int64)

    def set_routes(self, routes: list[list[int]]) -> None:
        """Load one task-index route per robot."""
        order = np.array([j for r in routes for j in r], dtype=np.int64)
        counts = np.array([len(r) for r in routes], dtype=np.int64)
        self.set_order(order, counts)

    def set_order(self, order: np.ndarray, counts: np.ndarray) -> None:
        """Load routes given as tasks robot by robot (``order``) and route lengths."""
        build_tour(self.m, self.n, order, counts, self.tour)
        self.reset()

    def set_tour(self, tour: np.ndarray) -> None:
        """Load a giant tour (``tour[0]`` must be a depot)."""
        self.tour[:] = tour
        self.reset()

    def reset(self) -> None:
        """Recompute the bookkeeping of the whole tour and empty the queue."""
        refresh(
            self.C,
            self.m,
            self.tour,
            self.pos,
            self.route,
            self.F,
            self.R,
            self.A,
            0,
            len(self.tour),
        )
        self.inq[:] = False
        self.qs[:] = 0

    def routes(self) -> list[list[int]]:
        """One task-index route per robot."""
        out: list[list[int]] = [[] for _ in range(self.n)]
        r = 0
        for u in self.tour.tolist():
            if u >= self.m:
                r = u - self.m
            else:
                out[r].append(u)
        return out

    def cost(self) -> float:
        """Cost of the tour under ``C`` (the plan's distance minus ``sum(L)``)."""
        return float(tour_cost(self.C, self.tour))

    def push(self, nodes: np.ndarray) -> None:
        """Put ``nodes`` into the work queue (those already in it stay put)."""
        for u in np.asarray(nodes, dtype=np.int64).tolist():
            _push(self.queue, self.inq, self.qs, u)


# ---------------------------------------------------------------------------
# Ruin and recreate


@numba.njit(cache=True)
def ruin_recreate(
    C: Arcs,
    m: int,
    tour: np.ndarray,
    near: np.ndarray,
    cand_out: np.ndarray,
    cand_in: np.ndarray,
    num_remove: int,
    max_string: int,
    u: np.ndarray,
    out: np.ndarray,
    removed_out: np.ndarray,
) -> int:
    """Remove strings of tasks around a random task, then re-insert each cheapest.

    A seed task and its nearest tasks (``near``) each lose a string of up to
    ``max_string`` consecutive tasks of their route until ``num_remove`` are
    out; they go back, in random order, at the cheapest place next to one of
    their candidate neighbours (the whole tour is scanned if none is free).
    ``u`` holds uniform random numbers (at least ``2 + 2 * num_remove``).
    Writes the new tour to ``out`` and the removed tasks to ``removed_out``;
    returns how many were removed.
    """
    N = tour.shape[0]
    succ = np.empty(N, dtype=np.int64)
    pred = np.empty(N, dtype=np.int64)
    for p in range(N):
        a = tour[p]
        b = tour[p + 1] if p + 1 < N else tour[0]
        succ[a] = b
        pred[b] = a
    removed = np.zeros(N, dtype=np.bool_)
    q = min(num_remove, m)
    nrem = 0
    ui = 0
    seed = min(int(u[ui] * m), m - 1)
    ui += 1
    K = near.shape[1]
    for c in range(-1, K):
        if nrem >= q:
            break
        r = seed if c < 0 else near[seed, c]
        if removed[r]:
            continue
        length = 1 + min(int(u[ui % u.shape[0]] * max_string), max_string - 1)
        ui += 1
        # the string: r, then forward, then backward, inside r's route
        x = r
        while nrem < q and length > 0 and x < m and not removed[x]:
            nxt = succ[x]
            removed[x] = True
            removed_out[nrem] = x
            nrem += 1
            length -= 1
            succ[pred[x]] = nxt
            pred[nxt] = pred[x]
            x = nxt
        x = pred[r] if not removed[pred[r]] else -1
        while x >= 0 and nrem < q and length > 0 and x < m and not removed[x]:
            prv = pred[x]
            removed[x] = True
            removed_out[nrem] = x
            nrem += 1
            length -= 1
            succ[prv] = succ[x]
            pred[succ[x]] = prv
            x = prv
    # random order of re-insertion (Fisher-Yates with the given uniforms)
    for i in range(nrem - 1, 0, -1):
        j = min(int(u[ui % u.shape[0]] * (i + 1)), i)
        ui += 1
        t = removed_out[i]
        removed_out[i] = removed_out[j]
        removed_out[j] = t
    Kc = cand_out.shape[1]
    for i in range(nrem):
        k = removed_out[i]
        best = np.inf
        bw = -1
        for c in range(Kc):
            w = cand_in[k, c]
            if not removed[w]:
                v = succ[w]
                d = arc(C, w, k) + arc(C, k, v) - arc(C, w, v)
                if d < best:
                    best = d
                    bw = w
            v = cand_out[k, c]
            if not removed[v]:
                w = pred[v]
                d = arc(C, w, k) + arc(C, k, v) - arc(C, w, v)
                if d < best:
                    best = d
                    bw = w
        if bw < 0:
            for w in range(N):
                if not removed[w]:
                    v = succ[w]
                    d = arc(C, w, k) + arc(C, k, v) - arc(C, w, v)
                    if d < best:
                        best = d
                        bw = w
        v = succ[bw]
        succ[bw] = k
        pred[k] = bw
        succ[k] = v
        pred[v] = k
        removed[k] = False
    x = m
    for p in range(N):
        out[p] = x
        x = succ[x]
    return nrem
