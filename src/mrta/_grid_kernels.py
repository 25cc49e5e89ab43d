"""Compiled grid kernels (numba): line of sight, fast marching, A*.

Every kernel works in *cell units*. A grid has ``H`` rows (row 0 at the bottom,
smallest ``y``) and ``W`` columns; the continuous point ``(u, v)`` lies in cell
``(floor(v), floor(u))`` and the centre of cell ``(r, c)`` is
``(c + 0.5, r + 0.5)``. ``blocked[r, c]`` is True where a robot's centre may
not be. Callers convert metres to cell units and back.

Fast marching runs on a *padded, flattened* copy of the grid: two blocked
cells on every side, so that the 4-neighbour stencil and its second-order
extension never need a bounds check. :func:`pad` builds it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

INF = math.inf
PAD = 2
_TWO_THIRDS = 2.0 / 3.0
_SQRT2 = math.sqrt(2.0)


def pad(blocked: np.ndarray) -> tuple[np.ndarray, int]:
    """Padded, flattened ``blocked`` (``uint8``) and its row stride."""
    H, W = blocked.shape
    padded = np.ones((H + 2 * PAD, W + 2 * PAD), dtype=np.uint8)
    padded[PAD:-PAD, PAD:-PAD] = blocked
    return padded.ravel(), W + 2 * PAD


# --- line of sight ----------------------------------------------------------------------


@numba.njit(cache=True)
def visible(blocked: np.ndarray, u0: float, v0: float, u1: float, v1: float) -> bool:
    """True if the segment ``(u0, v0) -> (u1, v1)`` touches only free cells.

    Visits every cell the segment passes through (Amanatides-Woo traversal);
    where it passes exactly through a cell corner, both cells beside the
    corner must be free too, so a segment never slips between two diagonal
    obstacle cells. Points outside the grid are not visible.
    """
    H, W = blocked.shape
    c = math.floor(u0)
    r = math.floor(v0)
    c1 = math.floor(u1)
    r1 = math.floor(v1)
    if r < 0 or r >= H or c < 0 or c >= W or blocked[r, c]:
        return False
    if r1 < 0 or r1 >= H or c1 < 0 or c1 >= W or blocked[r1, c1]:
        return False
    du = u1 - u0
    dv = v1 - v0
    step_c = 1 if du > 0 else -1
    step_r = 1 if dv > 0 else -1
    if du != 0.0:
        t_max_c = ((c + 1 if du > 0 else c) - u0) / du
        t_delta_c = abs(1.0 / du)
    else:
        t_max_c = INF
        t_delta_c = INF
    if dv != 0.0:
        t_max_r = ((r + 1 if dv > 0 else r) - v0) / dv
        t_delta_r = abs(1.0 / dv)
    else:
        t_max_r = INF
        t_delta_r = INF
    steps_left = abs(c1 - c) + abs(r1 - r)
    while steps_left > 0:
        if abs(t_max_c - t_max_r) <= 1e-12:
            # Exactly through a corner: both side cells must be free.
            if blocked[r, c + step_c] or blocked[r + step_r, c]:
                return False
            c += step_c
            r += step_r
            t_max_c += t_delta_c
            t_max_r += t_delta_r
            steps_left -= 2
        elif t_max_c < t_max_r:
            c += step_c
            t_max_c += t_delta_c
            steps_left -= 1
        else:
            r += step_r
            t_max_r += t_delta_r
            steps_left -= 1
        if r < 0 or r >= H or c < 0 or c >= W or blocked[r, c]:
            return False
    return True


@numba.njit(cache=True)
def visible_pairs(
    blocked: np.ndarray, u0: np.ndarray, v0: np.ndarray, u1: np.ndarray, v1: np.ndarray
) -> np.ndarray:
    """:func:`visible` for each pair ``(u0[k], v0[k]) -> (u1[k], v1[k])``."""
    out = np.empty(u0.shape[0], dtype=np.bool_)
    for k in range(u0.shape[0]):
        out[k] = visible(blocked, u0[k], v0[k], u1[k], v1[k])
    return out


# --- fast marching ----------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _arrival(val: np.ndarray, k: int, W: int) -> float:
    """Upwind eikonal update of padded cell ``k`` from its frozen neighbours.

    ``val`` holds the value of frozen cells and ``inf`` elsewhere. Second order
    along an axis where two frozen cells line up (Sethian's scheme), first
    order otherwise or where the second-order quadratic has no upwind root.
    """
    a: float = val[k - 1]
    b: float = val[k + 1]
    tx = min(a, b)
    ux: float = val[k - 2] if a <= b else val[k + 2]
    a = val[k - W]
    b = val[k + W]
    ty = min(a, b)
    uy: float = val[k - 2 * W] if a <= b else val[k + 2 * W]
    lo = min(tx, ty)
    if lo == INF:
        return INF
    sx = tx < INF and ux <= tx
    sy = ty < INF and uy <= ty
    if sx or sy:
        if ty == INF:
            return (4.0 * tx - ux) / 3.0 + _TWO_THIRDS
        if tx == INF:
            return (4.0 * ty - uy) / 3.0 + _TWO_THIRDS
        ax = 2.25 if sx else 1.0
        vx = (4.0 * tx - ux) / 3.0 if sx else tx
        ay = 2.25 if sy else 1.0
        vy = (4.0 * ty - uy) / 3.0 if sy else ty
        A = ax + ay
        B = ax * vx + ay * vy
        C = ax * vx * vx + ay * vy * vy - 1.0
        disc = B * B - A * C
        if disc >= 0.0:
            t = (B + math.sqrt(disc)) / A
            if t >= vx and t >= vy:
                return t
    d = tx - ty
    if d * d < 1.0:
        return 0.5 * (tx + ty + math.sqrt(2.0 - d * d))
    return lo + 1.0


#: Keys of the marching queue are ordered to 1/BUCKETS_PER_CELL of a cell.
BUCKETS_PER_CELL = 64.0


class MarchBuffers:
    """Work arrays of :func:`fast_march` for a padded grid of ``size`` cells."""

    def __init__(self, size: int, seed_radius: float) -> None:
        self.dist = np.empty(size)
        self.val = np.empty(size)
        cap = 4 * size + 64
        self.entry_key = np.empty(cap)
        self.entry_cell = np.empty(cap, dtype=np.int64)
        self.entry_next = np.empty(cap, dtype=np.int64)
        self.head = np.empty(ring_size(seed_radius), dtype=np.int64)

    def march(
        self, flat: np.ndarray, Wp: int, seeds: np.ndarray, seed_values: np.ndarray
    ) -> np.ndarray:
        """:func:`fast_march` from ``seeds`` in these buffers; the distance field (``dist``)."""
        fast_march(
            flat, Wp, seeds, seed_values, self.dist, self.val,
            self.entry_key, self.entry_cell, self.entry_next, self.head,
        )  # fmt: skip
        return self.dist


@numba.njit(cache=True)
def ring_size(seed_radius: float) -> int:
    """Buckets in the queue's ring: it must span more than any key ahead of the front.

    New keys lie at most about 1.5 cells ahead of the key being frozen, except
    while the seeds are pushed, which may lie up to ``seed_radius + 2`` apart;
    the ring spans twice that plus 8 cells.
    """
    span = (2.0 * seed_radius + 12.0) * BUCKETS_PER_CELL
    size = 1
    while size < span:
        size *= 2
    return size


@numba.njit(cache=True)
def fast_march(
    blocked: np.ndarray,
    W: int,
    seeds: np.ndarray,
    seed_values: np.ndarray,
    dist: np.ndarray,
    val: np.ndarray,
    entry_key: np.ndarray,
    entry_cell: np.ndarray,
    entry_next: np.ndarray,
    head: np.ndarray,
) -> None:
    """Arrival distance (cell units) at every free padded cell, from frozen seeds.

    ``blocked``, ``dist`` and ``val`` are padded and flattened (see :func:`pad`);
    ``seeds`` are padded cell indices with exact ``seed_values``. Unreached
    cells keep ``inf``. The other arrays are work buffers (:class:`MarchBuffers`).

    The trial cells wait in an *untidy* bucket queue (Yatziv, Bartesaghi and
    Sapiro, 2006): a ring of buckets 1/64 of a cell wide, each a linked list,
    so that pushing and popping take constant time; keys in one bucket leave
    in any order. Against an exact heap this changes distances by under 0.2%
    (mean 0.001%) and halves the time (both measured on the 300 x 200
    benchmark map).
    """
    R = head.shape[0]
    dist[:] = INF
    val[:] = INF
    head[:] = -1
    for q in range(seeds.shape[0]):
        dist[seeds[q]] = seed_values[q]
        val[seeds[q]] = seed_values[q]
    num_entries = 0
    live = 0
    base = -1  # absolute index of the bucket being emptied
    q = 0
    num_seeds = seeds.shape[0]
    while True:
        if q < num_seeds:
            k0 = seeds[q]
            q += 1
        else:
            if live == 0:
                break
            while head[base % R] == -1:
                base += 1
            e = head[base % R]
            head[base % R] = entry_next[e]
            live -= 1
            key = entry_key[e]
            k0 = entry_cell[e]
            if val[k0] < INF or key > dist[k0]:
                continue  # stale entry (lazy deletion)
            val[k0] = key
        for j in range(4):
            k = k0 + (1 if j == 0 else -1 if j == 1 else W if j == 2 else -W)
            if blocked[k] or val[k] < INF:
                continue
            t = _arrival(val, k, W)
            if t < dist[k]:
                dist[k] = t
                b = int(t * BUCKETS_PER_CELL)
                if base < 0:
                    base = b
                elif b < base:
                    b = base  # behind the front: leave next
                entry_key[num_entries] = t
                entry_cell[num_entries] = k
                entry_next[num_entries] = head[b % R]
                head[b % R] = num_entries
                num_entries += 1
                live += 1


@numba.njit(cache=True)
def point_seeds(
    blocked: np.ndarray, su: float, sv: float, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Padded indices and exact distances of the cells seeded around a point source.

    Every free cell whose centre lies within ``radius`` of ``(su, sv)`` and in
    its line of sight starts at its Euclidean distance, which is exact there;
    this removes most of the error fast marching makes near a point source.
    """
    H, W = blocked.shape
    Wp = W + 2 * PAD
    r0 = math.floor(sv)
    c0 = math.floor(su)
    reach = math.ceil(radius) + 1
    num = 0
    idx = np.empty((2 * reach + 1) ** 2, dtype=np.int64)
    vals = np.empty((2 * reach + 1) ** 2)
    for r in range(max(0, r0 - reach), min(H, r0 + reach + 1)):
        for c in range(max(0, c0 - reach), min(W, c0 + reach + 1)):
            if blocked[r, c]:
                continue
            d = math.hypot(c + 0.5 - su, r + 0.5 - sv)
            if d <= radius and visible(blocked, su, sv, c + 0.5, r + 0.5):
                idx[num] = (r + PAD) * Wp + c + PAD
                vals[num] = d
                num += 1
    return idx[:num], vals[:num]


@numba.njit(cache=True)
def _sample(dist: np.ndarray, idx: np.ndarray, w: np.ndarray, t: int) -> float:
    """Bilinear interpolation of ``dist`` at target ``t`` over its usable stencil cells."""
    num = 0.0
    den = 0.0
    for q in range(4):
        if w[t, q] > 0.0:
            num += w[t, q] * dist[idx[t, q]]
            den += w[t, q]
    return num / den


@numba.njit(cache=True, parallel=True)
def geodesic_block(
    blocked: np.ndarray,
    src_u: np.ndarray,
    src_v: np.ndarray,
    tgt_u: np.ndarray,
    tgt_v: np.ndarray,
    tgt_idx: np.ndarray,
    tgt_w: np.ndarray,
    seed_radius: float,
    exact_visible: bool,
    num_blocks: int,
    out: np.ndarray,
) -> None:
    """Fast-marching distance (cell units) from each source to each target.

    ``out[s, t]`` is the distance field of source ``s`` interpolated at
    target ``t`` (stencil ``tgt_idx``/``tgt_w`` from :func:`target_stencils`);
    with ``exact_visible``, a target in the source's line of sight gets
    ``-1`` instead, for the caller to fill in the straight-line distance.
    Sources run in ``num_blocks`` parallel blocks (one per thread), each
    with its own work buffers.
    """
    H, W = blocked.shape
    padded = np.ones((H + 2 * PAD, W + 2 * PAD), dtype=np.uint8)
    padded[PAD:-PAD, PAD:-PAD] = blocked
    flat = padded.ravel()
    Wp = W + 2 * PAD
    N = flat.shape[0]
    num_src = src_u.shape[0]
    num_tgt = tgt_u.shape[0]
    num_blocks = max(1, min(num_blocks, num_src))
    for b in numba.prange(num_blocks):
        dist = np.empty(N)
        val = np.empty(N)
        entry_key = np.empty(4 * N + 64)
        entry_cell = np.empty(4 * N + 64, dtype=np.int64)
        entry_next = np.empty(4 * N + 64, dtype=np.int64)
        head = np.empty(ring_size(seed_radius), dtype=np.int64)
        for s in range(b, num_src, num_blocks):
            seeds, seed_values = point_seeds(blocked, src_u[s], src_v[s], seed_radius)
            fast_march(
                flat, Wp, seeds, seed_values, dist, val, entry_key, entry_cell, entry_next, head
            )
            for t in range(num_tgt):
                if exact_visible and visible(blocked, src_u[s], src_v[s], tgt_u[t], tgt_v[t]):
                    out[s, t] = -1.0
                else:
                    out[s, t] = _sample(dist, tgt_idx, tgt_w, t)


def target_stencils(
    blocked: np.ndarray, u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear stencils (padded flat indices, weights) of points in free cells.

    The points must lie in free cells. The four cell centres around each point
    are used where they are free and
    connected to the point's own cell without cutting a corner (the cell
    itself, its free edge neighbours, the diagonal one if an edge neighbour
    between is free); weights of the others are zero.
    """
    H, W = blocked.shape
    Wp = W + 2 * PAD
    num = u.shape[0]
    idx = np.zeros((num, 4), dtype=np.int64)
    wts = np.zeros((num, 4))
    for t in range(num):
        r, c = int(np.floor(v[t])), int(np.floor(u[t]))
        fu, fv = u[t] - 0.5, v[t] - 0.5
        c0, r0 = int(np.floor(fu)), int(np.floor(fv))
        tu, tv = fu - c0, fv - r0
        corners = [
            (r0, c0, (1 - tu) * (1 - tv)),
            (r0, c0 + 1, tu * (1 - tv)),
            (r0 + 1, c0, (1 - tu) * tv),
            (r0 + 1, c0 + 1, tu * tv),
        ]
        for q, (rr, cc, w) in enumerate(corners):
            if not (0 <= rr < H and 0 <= cc < W) or blocked[rr, cc]:
                continue
            if rr != r and cc != c and blocked[r, cc] and blocked[rr, c]:
                continue  # diagonal, reachable only by cutting a corner
            idx[t, q] = (rr + PAD) * Wp + cc + PAD
            wts[t, q] = max(w, 0.0)
    # The point's own cell always has a positive weight, so no row sums to zero.
    return idx, wts


# --- A* on the 8-connected grid --------------------------------------------------------


@numba.njit(cache=True)
def astar(blocked: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> np.ndarray:
    """Shortest 8-connected cell path ``(r0, c0) -> (r1, c1)`` as ``(k, 2)`` rows/cols.

    Diagonal steps need both side cells free (no corner cutting). Returns an
    empty array when the goal cannot be reached.
    """
    H, W = blocked.shape
    N = H * W
    g = np.full(N, INF)
    parent = np.full(N, -1, dtype=np.int64)
    closed = np.zeros(N, dtype=np.bool_)
    cap = 8 * N + 16
    keys = np.empty(cap)
    items = np.empty(cap, dtype=np.int64)
    start = r0 * W + c0
    goal = r1 * W + c1
    g[start] = 0.0
    size = 1
    keys[0] = 0.0
    items[0] = start
    while size > 0:
        k0 = items[0]
        size -= 1
        if size > 0:
            last_key = keys[size]
            last_item = items[size]
            i = 0
            while True:
                child = 2 * i + 1
                if child >= size:
                    break
                if child + 1 < size and keys[child + 1] < keys[child]:
                    child += 1
                if keys[child] >= last_key:
                    break
                keys[i] = keys[child]
                items[i] = items[child]
                i = child
            keys[i] = last_key
            items[i] = last_item
        if closed[k0]:
            continue
        closed[k0] = True
        if k0 == goal:
            break
        r = k0 // W
        c = k0 - r * W
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                rr = r + dr
                cc = c + dc
                if rr < 0 or rr >= H or cc < 0 or cc >= W or blocked[rr, cc]:
                    continue
                if dr != 0 and dc != 0 and (blocked[r, cc] or blocked[rr, c]):
                    continue
                k = rr * W + cc
                if closed[k]:
                    continue
                step = _SQRT2 if dr != 0 and dc != 0 else 1.0
                gk = g[k0] + step
                if gk < g[k]:
                    g[k] = gk
                    parent[k] = k0
                    ar = abs(rr - r1)
                    ac = abs(cc - c1)
                    h = max(ar, ac) + (_SQRT2 - 1.0) * min(ar, ac)
                    f = gk + h
                    i = size
                    size += 1
                    while i > 0:
                        p = (i - 1) >> 1
                        if keys[p] <= f:
                            break
                        keys[i] = keys[p]
                        items[i] = items[p]
                        i = p
                    keys[i] = f
                    items[i] = k
    if not closed[goal]:
        return np.empty((0, 2), dtype=np.int64)
    length = 1
    k = goal
    while k != start:
        k = parent[k]
        length += 1
    path = np.empty((length, 2), dtype=np.int64)
    k = goal
    for i in range(length - 1, -1, -1):
        path[i, 0] = k // W
        path[i, 1] = k - (k // W) * W
        k = parent[k]
    return path


@numba.njit(cache=True)
def shortcut(blocked: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Indices of the points kept when a polyline is pulled taut by line of sight.

    From each kept point, walks forward while the next point is still in
    sight and keeps the last visible one; the first and last points are
    always kept.
    """
    n = u.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    num = 1
    i = 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n and visible(blocked, u[i], v[i], u[j + 1], v[j + 1]):
            j += 1
        keep[num] = j
        num += 1
        i = j
    return keep[:num]
