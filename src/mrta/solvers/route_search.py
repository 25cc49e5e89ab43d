"""Local search whose moves are priced by the exact objective (numba).

The giant-tour search of :mod:`mrta.solvers.local_search` prices a move by
the arcs it changes, which is exact for total distance only. Completion
times are not arc sums: moving a task shifts the drop-off times of every
later task of both routes, at each robot's own speed, and the makespan is
the largest route. This module keeps the plan as routes (``R[i, :K[i]]``
are robot ``i``'s tasks) with per-route caches (distance, finish time, sum
of drop-off completion times and each task's completion time), so that

- **relocate** of one task to the start of any route or next to one of its
  near tasks in another route, and **swap** of
  two tasks of different routes are priced in O(1) (a removal or insertion
  shifts the completions after it by one constant; the sum over them is that
  constant times their number), a **string relocate** of 2-3 consecutive
  tasks (optionally reversed) next to a near task of another route in
  O(string);
- **2-opt*** (tail exchange between two routes) and the intra-route moves
  (**or-opt** of strings of 1-3 tasks, **2-opt** reversal) rebuild the one
  or two changed routes in a scratch buffer, O(route length);
- the makespan of a candidate plan is the larger of the changed routes'
  finishes and the largest finish among the others (kept as the three
  largest finishes).

A move is improving when it lowers the objective value by more than a
relative ``1e-9``, or keeps it and lowers the total distance (the
lexicographic tie-break of :mod:`mrta.objectives`). Robots may only take
tasks that ``allowed`` permits. All kernels receive the evaluator's arrays
(see :func:`kernel_arrays`); impossible legs come as a large finite cost.
"""

from __future__ import annotations

import numba
import numpy as np

from mrta.objectives import CostEvaluator

EPS = 1e-9


#: What :func:`kernel_arrays` returns: ``(S, T, L, inv_speed, ready, task_time, allowed, weights)``.
KernelArrays = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]


def kernel_arrays(ev: CostEvaluator, big: float | None = None) -> KernelArrays:
    """``(S, T, L, inv_speed, ready, task_time, allowed, weights)`` for the kernels.

    Infinite entries of ``S`` and ``T`` become ``big`` (default: ten times a
    bound on any finite plan's distance), the diagonal of ``T`` too.
    """
    c = ev.costs
    S = np.array(c.S, dtype=np.float64)
    T = np.array(c.T, dtype=np.float64)  # the one N x N copy: no temporaries beside it
    L = np.asarray(c.L, dtype=np.float64)
    if big is None:
        bound = _max_finite(S) * S.shape[0] + _max_finite(T) * T.shape[0] + float(L.sum())
        big = 10.0 * (bound + 1.0)
    _replace_infinite(S, big)
    _replace_infinite(T, big)
    np.fill_diagonal(T, big)
    return (S, T, *time_arrays(ev))


@numba.njit(cache=True)
def _max_finite(A: np.ndarray) -> float:
    """Largest finite entry of the 2-D ``A`` (0 if none)."""
    best = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            v = A[i, j]
            if np.isfinite(v) and v > best:
                best = v
    return best


@numba.njit(cache=True)
def _replace_infinite(A: np.ndarray, value: float) -> None:
    """Set every non-finite entry of the 2-D ``A`` to ``value``, in place."""
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            if not np.isfinite(A[i, j]):
                A[i, j] = value


def time_arrays(
    ev: CostEvaluator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(L, inv_speed, ready, task_time, allowed, weights)``: the kernels' arrays but ``S``, ``T``.

    No copy of a cost matrix is made, so this is cheap to call.
    """
    return (
        np.asarray(ev.costs.L, dtype=np.float64),
        1.0 / np.asarray(ev.speed, dtype=np.float64),
        np.asarray(ev.ready, dtype=np.float64),
        np.asarray(ev.task_time, dtype=np.float64),
        np.asarray(ev.allowed, dtype=np.bool_),
        np.array([ev.w_distance, ev.w_makespan, ev.w_delivery]),
    )


# ---------------------------------------------------------------------------
# Routes and their caches


@numba.njit(cache=True)
def eval_seq(
    i: int,
    seq: np.ndarray,
    k: int,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
) -> tuple[float, float, float]:
    """``(distance, finish, sum of completions)`` of robot ``i`` driving ``seq[:k]``."""
    t = ready[i]
    dist = 0.0
    total = 0.0
    prev = -1
    for p in range(k):
        j = seq[p]
        leg = S[i, j] if prev < 0 else T[prev, j]
        dist += leg + L[j]
        t += leg * inv_v[i] + tt[i, j]
        total += t
        prev = j
    return dist, t, total


@numba.njit(cache=True)
def refresh_route(
    i: int,
    R: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    dist: np.ndarray,
    fin: np.ndarray,
    sumc: np.ndarray,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
) -> None:
    """Recompute route ``i``'s caches: completions ``D[i, p]``, distance, finish, sum."""
    t = ready[i]
    d = 0.0
    total = 0.0
    prev = -1
    for p in range(K[i]):
        j = R[i, p]
        leg = S[i, j] if prev < 0 else T[prev, j]
        d += leg + L[j]
        t += leg * inv_v[i] + tt[i, j]
        D[i, p] = t
        total += t
        prev = j
    dist[i] = d
    fin[i] = t
    sumc[i] = total


@numba.njit(cache=True)
def plan_value(
    R: np.ndarray,
    K: np.ndarray,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
    W: np.ndarray,
) -> tuple[float, float]:
    """``(objective value, total distance)`` of the routes ``R``, ``K``."""
    dist = 0.0
    mk = 0.0
    total = 0.0
    for i in range(R.shape[0]):
        d, f, s = eval_seq(i, R[i], K[i], S, T, L, inv_v, ready, tt)
        dist += d
        total += s
        if K[i] > 0 and f > mk:
            mk = f
    return W[0] * dist + W[1] * mk + W[2] * total, dist


@numba.njit(cache=True)
def _top3(fin: np.ndarray, K: np.ndarray, top: np.ndarray, topv: np.ndarray) -> None:
    """Indices and values of the three largest finishes of non-empty routes."""
    for s in range(3):
        top[s] = -1
        topv[s] = 0.0
    for i in range(fin.shape[0]):
        if K[i] == 0:
            continue
        f = fin[i]
        if top[0] < 0 or f > topv[0]:
            top[2], topv[2] = top[1], topv[1]
            top[1], topv[1] = top[0], topv[0]
            top[0], topv[0] = i, f
        elif top[1] < 0 or f > topv[1]:
            top[2], topv[2] = top[1], topv[1]
            top[1], topv[1] = i, f
        elif top[2] < 0 or f > topv[2]:
            top[2], topv[2] = i, f


@numba.njit(cache=True)
def _max_other(top: np.ndarray, topv: np.ndarray, a: int, b: int) -> float:
    """Largest finish among non-empty routes other than ``a`` and ``b``."""
    for s in range(3):
        if top[s] < 0:
            return 0.0
        if top[s] != a and top[s] != b:
            return float(topv[s])
    return 0.0  # pragma: no cover - with three slots one is always neither a nor b


@numba.njit(cache=True)
def _better(dv: float, dd: float, scale_v: float, scale_d: float) -> bool:
    if dv < -EPS * scale_v:
        return True
    if dv > EPS * scale_v:
        return False
    return dd < -EPS * scale_d


@numba.njit(cache=True)
def _leg(S: np.ndarray, T: np.ndarray, i: int, prev: int, j: int) -> float:
    return float(S[i, j] if prev < 0 else T[prev, j])


# ---------------------------------------------------------------------------
# The search

#: Routes of up to this many tasks try every intra-route place (O(length^2) per task);
#: longer ones only the places next to the task's near tasks on the route.
FULL_INTRA_MAX = 32


@numba.njit(cache=True)
def _intra_places(
    a: int,
    p: int,
    length: int,
    ka: int,
    u: int,
    near: np.ndarray,
    where_r: np.ndarray,
    where_p: np.ndarray,
    out: np.ndarray,
) -> int:
    """Where the string ``R[a, p : p + length]`` may go back into its route; how many.

    Places are indices in the route without the string: all of them on a
    route of up to :data:`FULL_INTRA_MAX` tasks, else just before and just
    after each near task of ``u`` on the route.
    """
    if ka <= FULL_INTRA_MAX:
        for q in range(ka - length + 1):
            out[q] = q
        return ka - length + 1
    num = 0
    for c in range(near.shape[1]):
        x = near[u, c]
        if x < 0:
            break
        px = where_p[x]
        if where_r[x] != a or p <= px < p + length:
            continue
        q = px if px < p else px - length
        out[num] = q
        out[num + 1] = q + 1
        num += 2
    return num


@numba.njit(cache=True)
def _reversal_ends(
    a: int,
    p: int,
    ka: int,
    u: int,
    near: np.ndarray,
    where_r: np.ndarray,
    where_p: np.ndarray,
    out: np.ndarray,
) -> int:
    """Last positions ``e > p`` of the 2-opt reversals of ``R[a, p : e + 1]`` to try; how many.

    All of them on a route of up to :data:`FULL_INTRA_MAX` tasks, else those
    that make ``u`` the neighbour of one of its near tasks, or put that task
    at the reversed stretch's head.
    """
    num = 0
    if ka <= FULL_INTRA_MAX:
        for e in range(p + 1, ka):
            out[num] = e
            num += 1
        return num
    for c in range(near.shape[1]):
        x = near[u, c]
        if x < 0:
            break
        if where_r[x] != a:
            continue
        for e in (where_p[x] - 1, where_p[x]):
            if p < e < ka:
                out[num] = e
                num += 1
    return num


@numba.njit(cache=True)
def search(
    R: np.ndarray,
    K: np.ndarray,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
    allowed: np.ndarray,
    W: np.ndarray,
    near: np.ndarray,
    order: np.ndarray,
    max_moves: int,
    active: np.ndarray,
) -> tuple[int, bool]:
    """Improve routes ``R``/``K`` in place until no move improves or ``max_moves`` applied.

    ``near[u]`` are the tasks tried for swaps, tail exchanges and string
    moves with ``u``; ``order`` is the order in which tasks are visited each
    pass. ``active`` (don't-look bits, updated in place) marks the tasks to
    look at: a task whose moves all fail goes inactive; a move wakes the
    tasks around the places it changed, the near tasks of the moved one and,
    for makespan, the tasks of a route that became the latest. Returns ``(moves applied,
    finished)``: ``finished`` is False when the move cap cut the search short
    (call again to go on).
    """
    n = R.shape[0]
    m = L.shape[0]
    D = np.zeros(R.shape)
    dist = np.zeros(n)
    fin = np.zeros(n)
    sumc = np.zeros(n)
    for i in range(n):
        refresh_route(i, R, K, D, dist, fin, sumc, S, T, L, inv_v, ready, tt)
    where_r = np.empty(m, dtype=np.int64)
    where_p = np.empty(m, dtype=np.int64)
    for i in range(n):
        for p in range(K[i]):
            where_r[R[i, p]] = i
            where_p[R[i, p]] = p
    top = np.empty(3, dtype=np.int64)
    topv = np.empty(3)
    _top3(fin, K, top, topv)
    bufa = np.empty(m + 1, dtype=np.int64)
    bufb = np.empty(m + 1, dtype=np.int64)
    wd, wm, wl = W[0], W[1], W[2]
    moves = 0
    Kn = near.shape[1]
    bufq = np.empty(m + 2 * Kn + 2, dtype=np.int64)  # intra-route places to try
    improved = True
    while improved:
        improved = False
        for oi in range(order.shape[0]):
            if moves >= max_moves:
                return moves, False
            u = order[oi]
            if not active[u]:
                continue
            a = where_r[u]
            p = where_p[u]
            ka = K[a]
            mk = topv[0] if top[0] >= 0 else 0.0
            total_v = wd * dist.sum() + wm * mk + wl * sumc.sum()
            sv = max(1.0, abs(total_v))
            sd = max(1.0, dist.sum())
            # removal of u from route a (O(1))
            prev = R[a, p - 1] if p > 0 else -1
            nxt = R[a, p + 1] if p + 1 < ka else -1
            t_before = D[a, p - 1] if p > 0 else ready[a]
            in_u = _leg(S, T, a, prev, u)
            if nxt >= 0:
                bridge = _leg(S, T, a, prev, nxt)
                rd_a = bridge - in_u - L[u] - T[u, nxt]
                dt = (bridge - in_u - T[u, nxt]) * inv_v[a] - tt[a, u]
                rs_a = -D[a, p] + dt * (ka - p - 1)
                rf_a = fin[a] + dt
            else:
                rd_a = -(in_u + L[u])
                rs_a = -D[a, p]
                rf_a = t_before
            rf_a_eff = rf_a if ka > 1 else 0.0
            best_dv = 0.0
            best_dd = 0.0
            best_kind = 0
            best_b = -1
            best_q = -1
            best_x = -1
            # --- relocate u into another route b at position q (O(1) each): at the
            #     start of every route, and just before or after each near task
            for c in range(n + 2 * Kn):
                if c < n:
                    b = c
                    q = 0
                else:
                    x = near[u, (c - n) // 2]
                    if x < 0:
                        continue
                    b = where_r[x]
                    q = where_p[x] + (c - n) % 2
                if b == a or not allowed[b, u]:
                    continue
                kb = K[b]
                other = _max_other(top, topv, a, b) if wm > 0.0 else 0.0
                pb = R[b, q - 1] if q > 0 else -1
                nb = R[b, q] if q < kb else -1
                enter = _leg(S, T, b, pb, u)
                t0 = D[b, q - 1] if q > 0 else ready[b]
                done_u = t0 + enter * inv_v[b] + tt[b, u]
                if nb >= 0:
                    old = _leg(S, T, b, pb, nb)
                    idd = enter + L[u] + T[u, nb] - old
                    dtb = (enter + T[u, nb] - old) * inv_v[b] + tt[b, u]
                    isum = done_u + dtb * (kb - q)
                    ifin = fin[b] + dtb
                else:
                    idd = enter + L[u]
                    isum = done_u
                    ifin = done_u
                dd = rd_a + idd
                dv = wd * dd + wl * (rs_a + isum)
                if wm > 0.0:
                    new_mk = max(other, rf_a_eff, ifin)
                    dv += wm * (new_mk - mk)
                if _better(dv - best_dv, dd - best_dd, sv, sd):
                    best_dv, best_dd = dv, dd
                    best_kind, best_b, best_q = 1, b, q
            # --- swap u with a near task x of another route (O(1))
            for c in range(Kn):
                x = near[u, c]
                if x < 0:
                    break
                b = where_r[x]
                if b == a or not allowed[b, u] or not allowed[a, x]:
                    continue
                q = where_p[x]
                kb = K[b]
                # route a: u -> x at position p
                ex = _leg(S, T, a, prev, x)
                if nxt >= 0:
                    dda = ex + L[x] + T[x, nxt] - in_u - L[u] - T[u, nxt]
                    dta = (ex + T[x, nxt] - in_u - T[u, nxt]) * inv_v[a] + tt[a, x] - tt[a, u]
                else:
                    dda = ex + L[x] - in_u - L[u]
                    dta = (ex - in_u) * inv_v[a] + tt[a, x] - tt[a, u]
                na_done = t_before + ex * inv_v[a] + tt[a, x]
                dsa = na_done - D[a, p] + dta * (ka - p - 1)
                fa = fin[a] + dta
                # route b: x -> u at position q
                pb = R[b, q - 1] if q > 0 else -1
                nb = R[b, q + 1] if q + 1 < kb else -1
                tb0 = D[b, q - 1] if q > 0 else ready[b]
                ix = _leg(S, T, b, pb, x)
                eu = _leg(S, T, b, pb, u)
                if nb >= 0:
                    ddb = eu + L[u] + T[u, nb] - ix - L[x] - T[x, nb]
                    dtb = (eu + T[u, nb] - ix - T[x, nb]) * inv_v[b] + tt[b, u] - tt[b, x]
                else:
                    ddb = eu + L[u] - ix - L[x]
                    dtb = (eu - ix) * inv_v[b] + tt[b, u] - tt[b, x]
                nb_done = tb0 + eu * inv_v[b] + tt[b, u]
                dsb = nb_done - D[b, q] + dtb * (kb - q - 1)
                fb = fin[b] + dtb
                dd = dda + ddb
                dv = wd * dd + wl * (dsa + dsb)
                if wm > 0.0:
                    new_mk = max(_max_other(top, topv, a, b), fa, fb)
                    dv += wm * (new_mk - mk)
                if _better(dv - best_dv, dd - best_dd, sv, sd):
                    best_dv, best_dd = dv, dd
                    best_kind, best_b, best_x = 2, b, x
            # --- 2-opt*: u's tail (from u on) and x's tail swap robots (O(length))
            for c in range(Kn):
                x = near[u, c]
                if x < 0:
                    break
                b = where_r[x]
                q = where_p[x] + 1  # b keeps b[:q] (x included), then u's tail
                if b == a:
                    continue
                kb = K[b]
                ok = True
                for s in range(p, ka):
                    if not allowed[b, R[a, s]]:
                        ok = False
                        break
                if ok:
                    for s in range(q, kb):
                        if not allowed[a, R[b, s]]:
                            ok = False
                            break
                if not ok:
                    continue
                la = int(0)
                for s in range(p):
                    bufa[la] = R[a, s]
                    la += 1
                for s in range(q, kb):
                    bufa[la] = R[b, s]
                    la += 1
                lb = int(0)
                for s in range(q):
                    bufb[lb] = R[b, s]
                    lb += 1
                for s in range(p, ka):
                    bufb[lb] = R[a, s]
                    lb += 1
                da, fa, sa = eval_seq(a, bufa, la, S, T, L, inv_v, ready, tt)
                db, fb, sb = eval_seq(b, bufb, lb, S, T, L, inv_v, ready, tt)
                dd = da + db - dist[a] - dist[b]
                dv = wd * dd + wl * (sa + sb - sumc[a] - sumc[b])
                if wm > 0.0:
                    fa_e = fa if la > 0 else 0.0
                    fb_e = fb if lb > 0 else 0.0
                    new_mk = max(_max_other(top, topv, a, b), fa_e, fb_e)
                    dv += wm * (new_mk - mk)
                if _better(dv - best_dv, dd - best_dd, sv, sd):
                    best_dv, best_dd = dv, dd
                    best_kind, best_b, best_q = 3, b, q
            # --- string of 2-3 tasks from u moves just before or after a near task of
            #     another route, optionally reversed (O(string length) each)
            for length in range(2, 4):
                if p + length > ka:
                    break
                last_a = R[a, p + length - 1]
                nxt_s = R[a, p + length] if p + length < ka else -1
                fwd = 0.0  # internal arcs of the string, forwards and backwards
                bwd = 0.0
                lsum = 0.0
                for z in range(length):
                    lsum += L[R[a, p + z]]
                    if z > 0:
                        fwd += T[R[a, p + z - 1], R[a, p + z]]
                        bwd += T[R[a, p + z], R[a, p + z - 1]]
                done_s = 0.0
                for z in range(length):
                    done_s += D[a, p + z]
                if nxt_s >= 0:
                    bridge = _leg(S, T, a, prev, nxt_s)
                    srd_a = bridge - in_u - fwd - lsum - T[last_a, nxt_s]
                    sdt = (bridge - in_u - fwd - T[last_a, nxt_s]) * inv_v[a]
                    for z in range(length):
                        sdt -= tt[a, R[a, p + z]]
                    srs_a = -done_s + sdt * (ka - p - length)
                    srf_a = fin[a] + sdt
                else:
                    srd_a = -(in_u + fwd + lsum)
                    srs_a = -done_s
                    srf_a = t_before
                srf_a_eff = srf_a if ka > length else 0.0
                for c in range(Kn):
                    x = near[u, c]
                    if x < 0:
                        break
                    b = where_r[x]
                    if b == a:
                        continue
                    ok = True
                    for z in range(p, p + length):
                        if not allowed[b, R[a, z]]:
                            ok = False
                            break
                    if not ok:
                        continue
                    kb = K[b]
                    other = _max_other(top, topv, a, b) if wm > 0.0 else 0.0
                    for rev in range(2):
                        first = last_a if rev else u
                        last = u if rev else last_a
                        inner = bwd if rev else fwd
                        for q in range(where_p[x], where_p[x] + 2):
                            pb = R[b, q - 1] if q > 0 else -1
                            nb = R[b, q] if q < kb else -1
                            t0 = D[b, q - 1] if q > 0 else ready[b]
                            enter = _leg(S, T, b, pb, first)
                            # completions of the string on robot b
                            tc = t0 + enter * inv_v[b]
                            csum = 0.0
                            for z in range(length):
                                j = R[a, p + length - 1 - z] if rev else R[a, p + z]
                                if z > 0:
                                    jp = R[a, p + length - z] if rev else R[a, p + z - 1]
                                    tc += T[jp, j] * inv_v[b]
                                tc += tt[b, j]
                                csum += tc
                            if nb >= 0:
                                old = _leg(S, T, b, pb, nb)
                                idd = enter + inner + lsum + T[last, nb] - old
                                dtb = tc + (T[last, nb] - old) * inv_v[b] - t0
                                isum = csum + dtb * (kb - q)
                                ifin = fin[b] + dtb
                            else:
                                idd = enter + inner + lsum
                                isum = csum
                                ifin = tc
                            dd = srd_a + idd
                            dv = wd * dd + wl * (srs_a + isum)
                            if wm > 0.0:
                                dv += wm * (max(other, srf_a_eff, ifin) - mk)
                            if _better(dv - best_dv, dd - best_dd, sv, sd):
                                best_dv, best_dd = dv, dd
                                best_kind, best_b, best_q = 6, b, q
                                best_x = length * 2 + rev
            # --- intra-route: or-opt of strings of 1-3 from u, and 2-opt from u (O(length) per
            #     place; every place on short routes, places near u on long ones)
            for length in range(1, 4):
                if p + length > ka:
                    break
                for qi in range(_intra_places(a, p, length, ka, u, near, where_r, where_p, bufq)):
                    q = bufq[qi]
                    if q == p:
                        continue
                    la = int(0)
                    for s in range(ka):
                        if p <= s < p + length:
                            continue
                        if la == q:
                            for z in range(p, p + length):
                                bufa[la] = R[a, z]
                                la += 1
                        bufa[la] = R[a, s]
                        la += 1
                    if la < ka:
                        for z in range(p, p + length):
                            bufa[la] = R[a, z]
                            la += 1
                    da, fa, sa = eval_seq(a, bufa, la, S, T, L, inv_v, ready, tt)
                    dd = da - dist[a]
                    dv = wd * dd + wl * (sa - sumc[a])
                    if wm > 0.0:
                        dv += wm * (max(_max_other(top, topv, a, a), fa) - mk)
                    if _better(dv - best_dv, dd - best_dd, sv, sd):
                        best_dv, best_dd = dv, dd
                        best_kind, best_q, best_x = 4, q, length
            for ei in range(_reversal_ends(a, p, ka, u, near, where_r, where_p, bufq)):
                e = bufq[ei]
                la = int(0)
                for s in range(p):
                    bufa[la] = R[a, s]
                    la += 1
                for s in range(e, p - 1, -1):
                    bufa[la] = R[a, s]
                    la += 1
                for s in range(e + 1, ka):
                    bufa[la] = R[a, s]
                    la += 1
                da, fa, sa = eval_seq(a, bufa, la, S, T, L, inv_v, ready, tt)
                dd = da - dist[a]
                dv = wd * dd + wl * (sa - sumc[a])
                if wm > 0.0:
                    dv += wm * (max(_max_other(top, topv, a, a), fa) - mk)
                if _better(dv - best_dv, dd - best_dd, sv, sd):
                    best_dv, best_dd = dv, dd
                    best_kind, best_q = 5, e
            if best_kind == 0:
                active[u] = False
                continue
            # --- apply the best move
            touched_b = -1
            if best_kind == 1:
                b, q = best_b, best_q
                for s in range(p, ka - 1):
                    R[a, s] = R[a, s + 1]
                K[a] = ka - 1
                for s in range(K[b], q, -1):
                    R[b, s] = R[b, s - 1]
                R[b, q] = u
                K[b] += 1
                touched_b = b
            elif best_kind == 2:
                x = best_x
                b = where_r[x]
                R[a, p] = x
                R[b, where_p[x]] = u
                touched_b = b
            elif best_kind == 3:
                b, q = best_b, best_q
                kb = K[b]
                la = int(0)
                for s in range(p):
                    bufa[la] = R[a, s]
                    la += 1
                for s in range(q, kb):
                    bufa[la] = R[b, s]
                    la += 1
                lb = int(0)
                for s in range(q):
                    bufb[lb] = R[b, s]
                    lb += 1
                for s in range(p, ka):
                    bufb[lb] = R[a, s]
                    lb += 1
                for s in range(la):
                    R[a, s] = bufa[s]
                for s in range(lb):
                    R[b, s] = bufb[s]
                K[a] = la
                K[b] = lb
                touched_b = b
            elif best_kind == 4:
                q, length = best_q, best_x
                la = int(0)
                for s in range(ka):
                    if p <= s < p + length:
                        continue
                    if la == q:
                        for z in range(p, p + length):
                            bufa[la] = R[a, z]
                            la += 1
                    bufa[la] = R[a, s]
                    la += 1
                if la < ka:
                    for z in range(p, p + length):
                        bufa[la] = R[a, z]
                        la += 1
                for s in range(ka):
                    R[a, s] = bufa[s]
            elif best_kind == 6:
                b, qb = best_b, best_q
                length, rev = best_x // 2, best_x % 2
                kb = K[b]
                lb = int(0)
                for z in range(qb):
                    bufb[lb] = R[b, z]
                    lb += 1
                for z in range(length):
                    bufb[lb] = R[a, p + length - 1 - z] if rev else R[a, p + z]
                    lb += 1
                for z in range(qb, kb):
                    bufb[lb] = R[b, z]
                    lb += 1
                la = int(0)
                for z in range(ka):
                    if p <= z < p + length:
                        continue
                    bufa[la] = R[a, z]
                    la += 1
                for z in range(la):
                    R[a, z] = bufa[z]
                for z in range(lb):
                    R[b, z] = bufb[z]
                K[a] = la
                K[b] = lb
                touched_b = b
            else:
                e = best_q
                i0, i1 = p, e
                while i0 < i1:
                    tmp = R[a, i0]
                    R[a, i0] = R[a, i1]
                    R[a, i1] = tmp
                    i0 += 1
                    i1 -= 1
            for r in (a, touched_b):
                if r < 0:
                    continue
                refresh_route(r, R, K, D, dist, fin, sumc, S, T, L, inv_v, ready, tt)
                for s in range(K[r]):
                    where_r[R[r, s]] = r
                    where_p[R[r, s]] = s
            old_top = top[0]
            _top3(fin, K, top, topv)
            # wake the tasks next to where the move cut or joined routes
            if prev >= 0:
                active[prev] = True
            if nxt >= 0:
                active[nxt] = True
            for r in (a, touched_b):
                if r < 0:
                    continue
                lo = best_q - 2 if r == touched_b else p - 2
                for z in range(max(0, lo), min(K[r], lo + 6)):
                    active[R[r, z]] = True
            pu = where_p[u]
            ru = where_r[u]
            for z in range(max(0, pu - 1), min(K[ru], pu + 2)):
                active[R[ru, z]] = True
            for c in range(Kn):
                if near[u, c] >= 0:
                    active[near[u, c]] = True
            if wm > 0.0 and top[0] >= 0 and top[0] != old_top:
                for z in range(K[top[0]]):  # a new latest route: its tasks matter now
                    active[R[top[0], z]] = True
            moves += 1
            improved = True
    return moves, True


@numba.njit(cache=True)
def _best_insertion(
    u: int,
    R: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    dist: np.ndarray,
    fin: np.ndarray,
    top: np.ndarray,
    topv: np.ndarray,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
    allowed: np.ndarray,
    W: np.ndarray,
) -> tuple[float, float, int, int]:
    """Cheapest place for task ``u``: ``(value increase, distance increase, robot, position)``.

    The robot is -1 when no robot may do ``u``.
    """
    wd, wm, wl = W[0], W[1], W[2]
    mk = topv[0] if top[0] >= 0 else 0.0
    best_dv = np.inf
    best_dd = np.inf
    bb = -1
    bq = -1
    for b in range(R.shape[0]):
        if not allowed[b, u]:
            continue
        kb = K[b]
        other = _max_other(top, topv, b, b) if wm > 0.0 else 0.0
        for q in range(kb + 1):
            pb = R[b, q - 1] if q > 0 else -1
            nb = R[b, q] if q < kb else -1
            enter = _leg(S, T, b, pb, u)
            t0 = D[b, q - 1] if q > 0 else ready[b]
            done_u = t0 + enter * inv_v[b] + tt[b, u]
            if nb >= 0:
                old = _leg(S, T, b, pb, nb)
                idd = enter + L[u] + T[u, nb] - old
                dtb = (enter + T[u, nb] - old) * inv_v[b] + tt[b, u]
                isum = done_u + dtb * (kb - q)
                ifin = fin[b] + dtb
            else:
                idd = enter + L[u]
                isum = done_u
                ifin = done_u
            dv = wd * idd + wl * isum
            if wm > 0.0:
                dv += wm * (max(other, ifin) - mk)
            if bb < 0 or _better(dv - best_dv, idd - best_dd, max(1.0, abs(dv)), max(1.0, idd)):
                best_dv, best_dd = dv, idd
                bb, bq = b, q
    return best_dv, best_dd, bb, bq


@numba.njit(cache=True)
def insert_tasks(
    R: np.ndarray,
    K: np.ndarray,
    tasks: np.ndarray,
    cheapest_first: bool,
    max_steps: int,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
    allowed: np.ndarray,
    W: np.ndarray,
) -> int:
    """Insert ``tasks`` into the routes where each raises the objective least.

    In the given order, or with ``cheapest_first`` always the task whose best
    insertion is cheapest of all (global cheapest insertion; each step prices
    every remaining task, so it costs O(remaining x plan) per step). Stops
    after ``max_steps`` insertions; inserted tasks are set to -1 in ``tasks``.
    Returns the number inserted. Exact for every objective.
    """
    n = R.shape[0]
    D = np.zeros(R.shape)
    dist = np.zeros(n)
    fin = np.zeros(n)
    sumc = np.zeros(n)
    for i in range(n):
        refresh_route(i, R, K, D, dist, fin, sumc, S, T, L, inv_v, ready, tt)
    top = np.empty(3, dtype=np.int64)
    topv = np.empty(3)
    done = 0
    nt = tasks.shape[0]
    while done < max_steps:
        _top3(fin, K, top, topv)
        pick = -1
        bb = -1
        bq = -1
        best_dv = np.inf
        best_dd = np.inf
        for t_i in range(nt):
            u = tasks[t_i]
            if u < 0:
                continue
            dv, dd, b, q = _best_insertion(
                u, R, K, D, dist, fin, top, topv, S, T, L, inv_v, ready, tt, allowed, W
            )
            if b < 0:
                tasks[t_i] = -1  # no robot may do it; callers check this beforehand
                continue
            if pick < 0 or _better(dv - best_dv, dd - best_dd, max(1.0, abs(dv)), max(1.0, dd)):
                pick, bb, bq, best_dv, best_dd = t_i, b, q, dv, dd
            if not cheapest_first:
                break
        if pick < 0:
            break
        u = tasks[pick]
        tasks[pick] = -1
        for s in range(K[bb], bq, -1):
            R[bb, s] = R[bb, s - 1]
        R[bb, bq] = u
        K[bb] += 1
        refresh_route(bb, R, K, D, dist, fin, sumc, S, T, L, inv_v, ready, tt)
        done += 1
    return done


def to_arrays(routes: list[list[int]], n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Routes as the kernels' ``(R, K)`` arrays."""
    R = np.full((n, m + 1), -1, dtype=np.int64)
    K = np.zeros(n, dtype=np.int64)
    for i, route in enumerate(routes):
        K[i] = len(route)
        R[i, : len(route)] = route
    return R, K


def from_arrays(R: np.ndarray, K: np.ndarray) -> list[list[int]]:
    """The kernels' ``(R, K)`` as one task-index list per robot."""
    return [R[i, : K[i]].tolist() for i in range(R.shape[0])]


def near_tasks(T: np.ndarray, k: int) -> np.ndarray:
    """For each task, the ``k`` tasks nearest by ``min(T[j, x], T[x, j])`` (no copy of ``T``)."""
    from mrta.solvers.local_search import near_lists

    return near_lists(T, max(0, min(k, T.shape[0] - 1)))


@numba.njit(cache=True)
def sequence_values(
    order: np.ndarray,
    robot: np.ndarray,
    S: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    inv_v: np.ndarray,
    ready: np.ndarray,
    tt: np.ndarray,
    allowed: np.ndarray,
    W: np.ndarray,
) -> np.ndarray:
    """Objective value of many plans at once (``inf`` where a robot lacks a skill).

    Row ``a`` of ``order`` lists all tasks grouped robot by robot in driving
    order; ``robot[a, p]`` is the robot doing position ``p``.
    """
    P, m = order.shape
    n = S.shape[0]
    out = np.empty(P)
    fin = np.empty(n)
    for a in range(P):
        for i in range(n):
            fin[i] = 0.0
        dist = 0.0
        total = 0.0
        prev = -1
        cur = -1
        t = 0.0
        bad = False
        for p in range(m):
            i = robot[a, p]
            j = order[a, p]
            if not allowed[i, j]:
                bad = True
                break
            if i != cur:
                cur = i
                prev = -1
                t = ready[i]
            leg = S[i, j] if prev < 0 else T[prev, j]
            dist += leg + L[j]
            t += leg * inv_v[i] + tt[i, j]
            total += t
            fin[i] = t
            prev = j
        if bad:
            out[a] = np.inf
        else:
            out[a] = W[0] * dist + W[1] * fin.max() + W[2] * total
    return out
