"""The route-search engine over stops: pickup-and-delivery pairs with loads and time windows.

A plan is one sequence of *stops* per robot: the pickup ``s+`` and the
drop-off ``s-`` of each task, a robot's start before them and its end after
them. Nodes are numbered

- ``0 .. m-1``: the pickups of tasks ``0 .. m-1``;
- ``m .. 2m-1``: their drop-offs (task ``j``'s drop-off is ``m + j``);
- ``2m .. 2m+n-1``: the robots' starts, ``2m+n .. 2m+2n-1``: their ends (an
  open route's end is a node at distance 0 from every other node).

Every move is priced by **segment concatenation** (Vidal et al. 2013, PyVRP's
``DurationSegment``): for every route the engine keeps the segment of each
prefix and each suffix, seven numbers each,

``(D, TW, E, L, dist, net, peak)``: duration, time warp, earliest and latest
start of service at the segment's first stop, distance, net load change and
the largest load on board (from an empty start). Joining ``A`` then ``B``
with travel time ``t`` between them::

    x = A.D - A.TW + t
    wait = max(B.E - x - A.L, 0)          warp = max(A.E + x - B.L, 0)
    D = A.D + B.D + t + wait              TW = A.TW + B.TW + warp
    E = max(B.E - x, A.E) - wait          L = min(B.L - x, A.L) + warp
    dist = A.dist + B.dist + c            net = A.net + B.net
    peak = max(A.peak, A.net + B.peak)

A route is feasible when its whole segment has ``TW = 0`` (every stop served
inside its window, the end reached by the shift end) and ``peak <= capacity``.
Its finish is ``E + D`` (the earliest end when the robot leaves at its depart
time). Each prefix also keeps four numbers of the schedule that serves every
stop as early as it may: the drop-offs so far, the sum of their completion
times, the cumulative waiting and its sum over the drop-offs; with them the
objective's ``delivery`` term of a candidate route is exact (see
:func:`_delivery_with`), and every move is priced by one route value (the
section "the objective" below).
Inserting a pair into a route then costs O(1) per position pair: the prefix
before the pickup, the pickup, the stops between, the drop-off and the
suffix, where the middle part grows by one stop per drop-off position (and
the scan stops as soon as it is late or overloaded, since it only gets worse).

On top of that pricing the engine runs the adaptive large neighbourhood
search of Ropke & Pisinger (2006) on pairs: remove ``q`` requests (random,
related (Shaw), worst, or a whole route; under a makespan term also the
latest route's and related ones, and fewer per ruin: one route decides the
value), reinsert them by greedy or regret-k
insertion (optionally with noise), accept by simulated annealing (the
operators drawn with equal weights: adapting them to their success, as
Ropke & Pisinger do, did not help on Li & Lim); requests that fit nowhere wait in a
*request bank* that costs a large penalty each. Fleet minimisation (the
``robots`` term) removes a route, bans new ones and runs the same search
until the bank is empty (a plan with one robot fewer); an attempt whose
bank stops shrinking gives up and the next one empties another short route,
until the fleet stage's time is up, keeping the last plan without banked
requests; then the distance stage improves that plan. New best plans are polished by a local
search of pair relocation (best reinsertion of each pair anywhere), pair
exchange between routes, tail exchange (2-opt*: two routes swap their stops
after cuts where nothing is on board, priced by joining one route's prefix
segment with the other's suffix segment), relocation of blocks of 2-3
requests between such cuts, relocation of single stops inside a route
(keeping each pickup before its drop-off) and swaps of whole routes between
robots that differ (start, end, speed, capacity or skills).

Results are always feasible: the engine only ever applies feasible
insertions, so every plan it holds is feasible apart from banked requests.

Randomness comes from a 64-bit xorshift generator whose state is an array
passed in (seeded from the solver's ``seed``), so the kernels never touch a
global generator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import ArrayLike

from mrta.errors import InputError, NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers.base import Budget, SolverOutput

#: Tolerance on time warp and load (in seconds and load units).
EPS = 1e-7

# segment fields
_D, _TW, _E, _L, _DIST, _NET, _PEAK, _NDROP, _SUMC = range(9)
# the routes' prefixes only: cumulative waiting, and its sum over the drop-offs
_CW, _SCW = 9, 10
#: Numbers per segment of a prefix under a time objective (the suffixes, and the
#: prefixes of a distance plan, keep the first seven).
SEG = 11
BSEG = 7

#: Passes of the local search that polishes a plan (it stops sooner when none improves).
POLISH_PASSES = 50

#: Above this many requests the construction inserts them :data:`INSERT_BATCH` at a time
#: (see :meth:`Engine.insert_all`): at 2000 requests on 20 routes one regret-2 insertion
#: of all took 41 s, in batches of 100 about 2 s.
INSERT_BATCH_ABOVE = 600
INSERT_BATCH = 100


#: Seconds an ALNS chunk (iterations between two looks at the clock) is planned to take
#: at most, from the rate measured so far.
CHUNK_S = 0.5


def insert_batch(num_tasks: int) -> int | None:
    """Requests per batch of a construction of ``num_tasks`` (None: all at once)."""
    return INSERT_BATCH if num_tasks > INSERT_BATCH_ABOVE else None


#: A construction that took more than this share of the time, or long routes, mark a
#: large instance, whose search reads the clock after its first iteration. Routes are
#: long when they hold more than :data:`LONG_ROUTE_STOPS` stops on average after the
#: construction (whatever the machine's speed): then one pass of the local search is
#: timed, the ALNS ruins at most :data:`LARGE_Q_MAX` requests at a time and no whole
#: route, and it polishes each new best plan with the passes that fit in
#: :data:`POLISH_SHARE` of the time. (Li & Lim's 1000-customer lc1_10_1 and lc2_10_1 hold
#: 30 and 83 stops per route, and those limits made their plans 14 % and 24 % longer at
#: 30 s; 5 robots x 500 tasks of capacity 3 hold 200, and without them the ALNS ran 9 s
#: past a 20 s limit.)
LARGE_SHARE = 0.05
LONG_ROUTE_STOPS = 120
POLISH_SHARE = 0.01
#: Most requests one ruin removes on long routes.
LARGE_Q_MAX = 10

#: ALNS removal operators: random, related (Shaw), worst, route, and under a makespan term
#: the latest route's (see :func:`_ruin`).
NUM_REMOVALS = 5
#: ALNS insertion operators: greedy, regret-2, regret-3, regret-4, colony (regret-2 on pheromone).
NUM_INSERTIONS = 5


@dataclass(frozen=True)
class StopData:
    """Everything the engine knows of a pickup-and-delivery problem, as arrays.

    Parameters
    ----------
    dist
        ``(N, N)`` distances between nodes (numbered as in the module docstring),
        ``N = 2m + 2n``. Infinite entries are impossible legs.
    earliest, latest
        ``(N,)`` window on the start of service at each node (seconds).
    service
        ``(N,)`` seconds spent at each node.
    demand
        ``(N,)`` load change at each node: ``+d_j`` at pickup ``j``, ``-d_j`` at
        its drop-off, 0 at starts and ends.
    capacity
        ``(n,)`` load each robot can carry.
    speed
        ``(n,)`` travel speed of each robot (distance units per second).
    allowed
        ``(n, m)`` bool: robot ``i`` may do task ``j``.
    """

    dist: np.ndarray
    earliest: np.ndarray
    latest: np.ndarray
    service: np.ndarray
    demand: np.ndarray
    capacity: np.ndarray
    speed: np.ndarray
    allowed: np.ndarray
    robot_class: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.capacity)
        big_n = len(self.earliest)
        if (big_n - 2 * n) % 2 or big_n < 2 * n:
            raise ValueError(f"{big_n} nodes do not fit 2m + 2n with n = {n} robots")
        m = (big_n - 2 * n) // 2
        for name, shape in (
            ("dist", (big_n, big_n)),
            ("latest", (big_n,)),
            ("service", (big_n,)),
            ("demand", (big_n,)),
            ("speed", (n,)),
            ("allowed", (n, m)),
        ):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"stop data: {name} must have shape {shape}")
        for name in ("dist", "earliest", "latest", "service", "demand", "capacity", "speed"):
            a = np.array(getattr(self, name), dtype=np.float64)
            if name == "demand":  # a drop-off's sign marks it, also for no load (-0.0)
                a[m : 2 * m] = np.copysign(a[m : 2 * m], -1.0)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        allowed = np.ascontiguousarray(self.allowed, dtype=np.bool_)
        allowed.setflags(write=False)
        object.__setattr__(self, "allowed", allowed)
        object.__setattr__(self, "robot_class", _robot_classes(self))

    @property
    def num_tasks(self) -> int:
        """Number of tasks (pickup-delivery pairs) ``m``."""
        return (len(self.earliest) - 2 * len(self.capacity)) // 2

    @property
    def num_robots(self) -> int:
        """Number of robots ``n``."""
        return len(self.capacity)

    def start_node(self, robot: int) -> int:
        """Node of robot ``robot``'s start."""
        return 2 * self.num_tasks + robot

    def end_node(self, robot: int) -> int:
        """Node of robot ``robot``'s end."""
        return 2 * self.num_tasks + self.num_robots + robot

    @classmethod
    def from_points(
        cls,
        starts: ArrayLike,
        pickups: ArrayLike,
        dropoffs: ArrayLike,
        ends: Sequence[tuple[float, float] | None] | None = None,
        *,
        demand: ArrayLike | None = None,
        capacity: ArrayLike | None = None,
        pickup_window: ArrayLike | None = None,
        dropoff_window: ArrayLike | None = None,
        pickup_service: ArrayLike | None = None,
        dropoff_service: ArrayLike | None = None,
        shift: ArrayLike | None = None,
        speed: ArrayLike | None = None,
        allowed: ArrayLike | None = None,
    ) -> StopData:
        """Stop data of points in the plane, with straight-line distances.

        ``ends[i]`` None (or no ``ends``) is an open route. Windows are
        ``(k, 2)`` arrays of ``(earliest, latest)`` (``inf`` latest: none),
        ``shift`` an ``(n, 2)`` array of ``(start, end)`` of each robot.
        """
        starts = np.asarray(starts, float).reshape(-1, 2)
        pickups = np.asarray(pickups, float).reshape(-1, 2)
        dropoffs = np.asarray(dropoffs, float).reshape(-1, 2)
        n, m = len(starts), len(pickups)
        ends = [None] * n if ends is None else list(ends)
        pts = np.zeros((2 * m + 2 * n, 2))
        pts[:m], pts[m : 2 * m], pts[2 * m : 2 * m + n] = pickups, dropoffs, starts
        for i, e in enumerate(ends):
            if e is not None:
                pts[2 * m + n + i] = e
        diff = pts[:, None, :] - pts[None, :, :]
        dist = np.sqrt((diff**2).sum(-1))
        for i, e in enumerate(ends):
            if e is None:
                dist[:, 2 * m + n + i] = 0.0
                dist[2 * m + n + i, :] = 0.0
        big_n = 2 * m + 2 * n
        earliest = np.zeros(big_n)
        latest = np.full(big_n, np.inf)
        service = np.zeros(big_n)
        dem = np.zeros(big_n)
        d = np.ones(m) if demand is None else np.asarray(demand, float)
        dem[:m], dem[m : 2 * m] = d, -d
        for win, off in ((pickup_window, 0), (dropoff_window, m)):
            if win is not None:
                w = np.asarray(win, float).reshape(m, 2)
                earliest[off : off + m], latest[off : off + m] = w[:, 0], w[:, 1]
        if pickup_service is not None:
            service[:m] = pickup_service
        if dropoff_service is not None:
            service[m : 2 * m] = dropoff_service
        if shift is not None:
            sh = np.asarray(shift, float).reshape(n, 2)
            for off in (2 * m, 2 * m + n):
                earliest[off : off + n], latest[off : off + n] = sh[:, 0], sh[:, 1]
        return cls(
            dist,
            earliest,
            latest,
            service,
            dem,
            np.ones(n) if capacity is None else np.asarray(capacity, float),
            np.ones(n) if speed is None else np.asarray(speed, float),
            np.ones((n, m), bool) if allowed is None else np.asarray(allowed, bool),
        )


def _robot_classes(data: StopData) -> np.ndarray:
    """Interchangeable robots (same start, end, shift, capacity, speed, skills) share a class."""
    n, m = data.num_robots, data.num_tasks
    classes = np.zeros(n, np.int64)
    seen: dict[tuple[object, ...], int] = {}
    for i in range(n):
        s, e = 2 * m + i, 2 * m + n + i
        key = (
            data.dist[s].tobytes(),
            data.dist[:, e].tobytes(),
            data.earliest[s],
            data.latest[s],
            data.earliest[e],
            data.latest[e],
            data.capacity[i],
            data.speed[i],
            data.allowed[i].tobytes(),
        )
        classes[i] = seen.setdefault(key, len(seen))
    return classes


# -- random numbers (explicit state) -----------------------------------------
# Compile time: an integer that reaches a kernel call starts as ``int(-1)``, not a bare
# ``-1``, which numba types as a literal and compiles the callee for once more (a cold
# start paid for two ``_best_insert`` and ``_update_route``); the tiny helpers are not
# ``inline="always"``, which cost ~10 s of compiling and no measurable speed.


@numba.njit(cache=True)
def _next(state: np.ndarray) -> np.uint64:
    x = state[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    state[0] = x
    return np.uint64(x)


@numba.njit(cache=True)
def _rand(state: np.ndarray) -> float:
    """Uniform in [0, 1)."""
    return float(_next(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True)
def _randint(state: np.ndarray, k: int) -> int:
    """Uniform in 0 .. k-1."""
    return int(_rand(state) * k)


def rng_state(seed: int) -> np.ndarray:
    """A generator state for the kernels, from ``seed``."""
    x = np.random.default_rng(seed).integers(1, 2**63, dtype=np.uint64)
    return np.array([x], dtype=np.uint64)


# -- segments ------------------------------------------------------------------


@numba.njit(cache=True)
def _join(a: np.ndarray, b: np.ndarray, t: float, c: float, out: np.ndarray) -> None:
    """``out = a + b`` with travel time ``t`` and distance ``c`` between them."""
    x = a[0] - a[1] + t
    wait = b[2] - x - a[3]
    if wait < 0.0:
        wait = 0.0
    warp = a[2] + x - b[3]
    if warp < 0.0:
        warp = 0.0
    out0 = a[0] + b[0] + t + wait
    out1 = a[1] + b[1] + warp
    e = b[2] - x
    if a[2] > e:
        e = a[2]
    lt = b[3] - x
    if a[3] < lt:
        lt = a[3]
    peak = a[5] + b[6]
    if a[6] > peak:
        peak = a[6]
    out[0] = out0
    out[1] = out1
    out[2] = e - wait
    out[3] = lt + warp
    out[4] = a[4] + b[4] + c
    out[5] = a[5] + b[5]
    out[6] = peak


@numba.njit(cache=True)
def _single(
    node: int, e: np.ndarray, lt: np.ndarray, s: np.ndarray, q: np.ndarray, out: np.ndarray
) -> None:
    out[0] = s[node]
    out[1] = 0.0
    out[2] = e[node]
    out[3] = lt[node]
    out[4] = 0.0
    out[5] = q[node]
    out[6] = q[node] if q[node] > 0.0 else 0.0


@numba.njit(cache=True)
def route_segment(
    nodes: np.ndarray,
    inv_speed: float,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
) -> np.ndarray:
    """The segment ``(D, TW, E, L, dist, net, peak)`` of the node sequence ``nodes``."""
    acc = np.empty(SEG)
    one = np.empty(SEG)
    tmp = np.empty(SEG)
    _single(nodes[0], e, lt, s, q, acc)
    for k in range(1, len(nodes)):
        a, b = nodes[k - 1], nodes[k]
        _single(b, e, lt, s, q, one)
        _join(acc, one, D[a, b] * inv_speed, D[a, b], tmp)
        for h in range(len(tmp)):
            acc[h] = tmp[h]
    return acc


# -- the objective ----------------------------------------------------------------
# The kernels price every move by one route value, from a route's whole segment
# (``obj``: see :func:`objective_array`)::
#
#     value(route) = w_dist * distance + w_del * delivery + fixed (a used robot)
#
# plus ``w_mk * makespan`` for the plan, the makespan being the largest finish of a
# used robot (a move is priced by the new largest finish). ``finish = E + D`` of
# the route's segment (its earliest end from the depart time); ``delivery`` is the
# prefixes' completions field, and a candidate's by :func:`_delivery_with` (a
# prefix built stop by stop, then the unchanged rest of the route delayed less its
# waiting: exact for triangle-inequality travel times). The time-term passes check
# each applied move on the refreshed routes and undo one that does not save.

_W_DIST, _W_MK, _W_DEL, _W_FIXED = range(4)


@numba.njit(cache=True)
def _ext(seg: np.ndarray, obj: np.ndarray) -> float:
    """A used route's delivery term (its prefixes' completions)."""
    return float(obj[2] * seg[8] if obj[2] > 0.0 else 0.0)  # a distance plan's: 7 fields


@numba.njit(cache=True)
def _top2(nlen: np.ndarray, F: np.ndarray) -> tuple[float, int, float]:
    """``(largest finish, its route, second largest)`` over the used routes (0 if none)."""
    m1 = 0.0
    r1 = int(-1)
    m2 = 0.0
    for r in range(len(nlen)):
        if nlen[r] > 0:
            f = F[r, nlen[r] + 1, 2] + F[r, nlen[r] + 1, 0]
            if f > m1:
                m2 = m1
                m1 = f
                r1 = r
            elif f > m2:
                m2 = f
    return m1, r1, m2


@numba.njit(cache=True)
def _delivery_with(
    r: int, k: int, pre: np.ndarray, pre_del: float, t: float, n_stops: int, F: np.ndarray,
    seq: np.ndarray, s: np.ndarray,
) -> float:  # fmt: skip
    """Drop-offs' completions of route ``r`` when ``pre`` is followed by its stops from ``k`` on.

    ``pre`` is a segment built stop by stop from the robot's start, whose
    drop-offs complete at ``pre_del`` in all, ``t`` the travel time from its
    last stop to position ``k``. The stops from ``k`` on are delayed by ``delta`` (the later
    arrival) less the waiting before each in today's schedule (``_CW``), so
    the sum is exact in O(log length): the drop-offs whose delay is not
    absorbed are found by bisection on the cumulative waiting.
    """
    fk = F[r, k]
    base = F[r, k - 1, 9]
    arrive_now = fk[2] + fk[0] - s[seq[r, k]] - (fk[9] - base)
    delta = pre[2] + pre[0] + t - arrive_now
    if delta < 0.0:
        delta = 0.0
    target = base + delta
    lo = k
    hi = n_stops + 2
    while lo < hi:
        mid = (lo + hi) // 2
        if F[r, mid, 9] >= target:
            hi = mid
        else:
            lo = mid + 1
    nd = F[r, lo - 1, 7] - F[r, k - 1, 7]
    scw = F[r, lo - 1, 10] - F[r, k - 1, 10]
    later = F[r, n_stops + 1, 8] - F[r, k - 1, 8]
    return float(pre_del + later + nd * target - scw)


@numba.njit(cache=True)
def _time_terms(
    seg: np.ndarray, delivery: float, obj: np.ndarray, mk_other: float
) -> float:  # fmt: skip
    """The time terms of a used route: its delivery and the makespan beside ``mk_other``."""
    f = seg[2] + seg[0]
    return float(obj[2] * delivery + obj[1] * (f if f > mk_other else mk_other))


@numba.njit(cache=True)
def _value(nlen: np.ndarray, F: np.ndarray, obj: np.ndarray) -> float:
    """The plan's value under the objective ``obj``."""
    total = 0.0
    mk = 0.0
    for r in range(len(nlen)):
        if nlen[r] > 0:
            seg = F[r, nlen[r] + 1]
            total += obj[0] * seg[4] + obj[3]
            if obj[2] > 0.0:
                total += obj[2] * seg[8]
            f = seg[2] + seg[0]
            if f > mk:
                mk = f
    return float(total + obj[1] * mk)


# -- the solution state ----------------------------------------------------------


@numba.njit(cache=True)
def _schedule(
    r: int, seq: np.ndarray, n_stops: int, F: np.ndarray, D: np.ndarray, s: np.ndarray,
    q: np.ndarray, v: float,
) -> None:  # fmt: skip
    """Route ``r``'s prefixes' schedule fields: drop-offs, their completions, the waiting.

    The schedule serves every stop as early as it may; a prefix's end
    ``E + D`` is its last stop's completion.
    """
    for k in range(1, n_stops + 2):
        a, b = seq[r, k - 1], seq[r, k]
        done = F[r, k, 2] + F[r, k, 0]
        wait = (done - s[b]) - (F[r, k - 1, 2] + F[r, k - 1, 0] + D[a, b] * v)
        drop = 1.0 if math.copysign(1.0, q[b]) < 0.0 else 0.0  # a drop-off's load: -d (or -0.0)
        F[r, k, 7] = F[r, k - 1, 7] + drop
        F[r, k, 8] = F[r, k - 1, 8] + drop * done
        F[r, k, 9] = F[r, k - 1, 9] + (wait if wait > 0.0 else 0.0)
        F[r, k, 10] = F[r, k - 1, 10] + drop * F[r, k, 9]


@numba.njit(cache=True)
def _update_route(
    r: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    obj: np.ndarray,
) -> None:
    """Recompute route ``r``'s prefix and suffix segments and its stops' positions.

    The prefixes' schedule fields (drop-offs, completions, waiting) only
    under a time objective ``obj``; they stay 0 otherwise.
    """
    n_stops = nlen[r]
    v = inv_speed[r]
    one = np.empty(SEG)
    _single(seq[r, 0], e, lt, s, q, F[r, 0])
    for k in range(1, n_stops + 2):
        a, b = seq[r, k - 1], seq[r, k]
        _single(b, e, lt, s, q, one)
        _join(F[r, k - 1], one, D[a, b] * v, D[a, b], F[r, k])
    if obj[1] > 0.0 or obj[2] > 0.0:
        _schedule(r, seq, n_stops, F, D, s, q, v)
    last = n_stops + 1
    _single(seq[r, last], e, lt, s, q, B[r, last])
    for k in range(n_stops, -1, -1):
        a, b = seq[r, k], seq[r, k + 1]
        _single(a, e, lt, s, q, one)
        _join(one, B[r, k + 1], D[a, b] * v, D[a, b], B[r, k])
    for k in range(1, n_stops + 1):
        route_of[seq[r, k]] = r
        pos_of[seq[r, k]] = k


@numba.njit(cache=True)
def _best_insert(
    p: int,
    r: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    bound: float,
    work: np.ndarray,
    W: np.ndarray,
    obj: np.ndarray,
    mk_other: float,
    mk_cur: float,
) -> tuple[float, int, int]:
    """Cheapest feasible insertion of task ``p`` into route ``r`` below ``bound``.

    Returns ``(added cost, i, j)``: the pickup goes after position ``i``
    and the drop-off after position ``j >= i`` of the current route (``inf,
    -1, -1`` if none is feasible and cheaper than ``bound``). The distance
    is priced on ``W`` (the distances ``D``, or distances the colony's
    sequence pheromone shortened), plus the fixed cost when the route is
    empty and the objective's time terms (``mk_other``: the largest finish
    of the other routes, ``mk_cur``: the plan's makespan); feasibility
    always on ``D``. The time terms only grow with an insertion, so the
    distance part bounds the scan.
    """
    dn = m + p
    n_stops = nlen[r]
    v = inv_speed[r]
    capr = cap[r] + EPS
    qp = q[p]
    sp = work[0]
    sd = work[1]
    cur = work[2]
    tmp = work[3]
    tmp2 = work[4]
    one = work[5]
    _single(p, e, lt, s, q, sp)
    _single(dn, e, lt, s, q, sd)
    extra = obj[3] if n_stops == 0 else 0.0
    wd = obj[0]
    timed = obj[1] > 0.0 or obj[2] > 0.0
    # the time terms of the route now (a candidate's are the new value minus these)
    old_t = 0.0
    if timed:
        old_t = obj[1] * mk_cur
        if n_stops > 0:
            old_t += _ext(F[r, n_stops + 1], obj)
    best = bound - extra
    bi = -1
    bj = -1
    dpd = D[p, dn]
    wpd = W[p, dn]
    for i in range(n_stops + 1):
        a = seq[r, i]
        if F[r, i, 5] + qp > capr:
            continue
        dap = D[a, p]
        if dap == np.inf:
            continue
        _join(F[r, i], sp, dap * v, dap, cur)
        if cur[1] > EPS:
            # late at the pickup: later positions arrive later still (triangle inequality)
            break
        cur_del = F[r, i, 8] if timed else 0.0  # cur's drop-offs' completions (pickup: none)
        b = seq[r, i + 1]
        # drop-off right after the pickup
        wap = W[a, p]
        dd = wd * (wap + wpd + W[dn, b] - W[a, b])
        if dd < best:
            _join(cur, sd, dpd * v, dpd, tmp)
            if tmp[1] <= EPS:
                c = D[dn, b]
                _join(tmp, B[r, i + 1], c * v, c, tmp2)
                if tmp2[1] <= EPS and tmp2[6] <= capr:
                    if timed:
                        dl = 0.0
                        if obj[2] > 0.0:
                            pre = cur_del + tmp[2] + tmp[0]
                            dl = _delivery_with(r, i + 1, tmp, pre, c * v, n_stops, F, seq, s)
                        dd += _time_terms(tmp2, dl, obj, mk_other) - old_t
                    if dd < best:
                        best = dd
                        bi = i
                        bj = i
        base = wd * (wap + W[p, b] - W[a, b])
        if not base < best:
            continue
        prev = p
        for j in range(i + 1, n_stops + 1):
            c_node = seq[r, j]
            _single(c_node, e, lt, s, q, one)
            c = D[prev, c_node]
            _join(cur, one, c * v, c, tmp)
            for h in range(len(tmp)):
                cur[h] = tmp[h]
            if cur[1] > EPS or cur[6] > capr:
                break
            if timed and c_node >= m:
                cur_del += cur[2] + cur[0]
            nxt = seq[r, j + 1]
            dd = base + wd * (W[c_node, dn] + W[dn, nxt] - W[c_node, nxt])
            if dd < best:
                c = D[c_node, dn]
                _join(cur, sd, c * v, c, tmp)
                if tmp[1] <= EPS:
                    c = D[dn, nxt]
                    _join(tmp, B[r, j + 1], c * v, c, tmp2)
                    if tmp2[1] <= EPS and tmp2[6] <= capr:
                        if timed:
                            dl = 0.0
                            if obj[2] > 0.0:
                                pre = cur_del + tmp[2] + tmp[0]
                                dl = _delivery_with(r, j + 1, tmp, pre, c * v, n_stops, F, seq, s)
                            dd += _time_terms(tmp2, dl, obj, mk_other) - old_t
                        if dd < best:
                            best = dd
                            bi = i
                            bj = j
            prev = c_node
    if bi < 0:
        return np.inf, -1, -1
    return best + extra, bi, bj


@numba.njit(cache=True)
def _insert_at(p: int, r: int, i: int, j: int, m: int, seq: np.ndarray, nlen: np.ndarray) -> None:
    """Put task ``p``'s pickup after position ``i`` and its drop-off after ``j`` (old positions)."""
    n_stops = nlen[r]
    # shift the tail after j by two, the part i+1..j by one
    for k in range(n_stops + 1, j, -1):
        seq[r, k + 2] = seq[r, k]
    seq[r, j + 2] = m + p
    for k in range(j, i, -1):
        seq[r, k + 1] = seq[r, k]
    seq[r, i + 1] = p
    nlen[r] = n_stops + 2


@numba.njit(cache=True)
def _remove_from(
    p: int, r: int, m: int, seq: np.ndarray, nlen: np.ndarray, pos_of: np.ndarray
) -> None:
    """Take task ``p``'s two stops out of route ``r`` (positions from ``pos_of``)."""
    i = pos_of[p]
    j = pos_of[m + p]
    n_stops = nlen[r]
    w = i
    for k in range(i + 1, n_stops + 2):
        if k == j:
            continue
        seq[r, w] = seq[r, k]
        w += 1
    nlen[r] = n_stops - 2


@numba.njit(cache=True)
def _removal_gain(
    p: int, m: int, seq: np.ndarray, route_of: np.ndarray, pos_of: np.ndarray, D: np.ndarray
) -> float:
    """Distance saved by taking task ``p`` out of its route."""
    r = route_of[p]
    i = pos_of[p]
    j = pos_of[m + p]
    a = seq[r, i - 1]
    b = seq[r, i + 1]
    c = seq[r, j - 1]
    d = seq[r, j + 1]
    if j == i + 1:
        return float(D[a, p] + D[p, m + p] + D[m + p, d] - D[a, d])
    return float(D[a, p] + D[p, b] - D[a, b] + D[c, m + p] + D[m + p, d] - D[c, d])


@numba.njit(cache=True)
def _removal_value(
    p: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    obj: np.ndarray,
    work: np.ndarray,
) -> float:
    """Value saved by taking task ``p`` out of its route (the fixed cost left out).

    Distance in O(1) (:func:`_removal_gain`); under time terms those too, by
    driving the rest of the route from the prefix before the pickup (exact,
    O(route length)). The distance objective calls :func:`_removal_gain`
    itself (fewer arrays to pass on the hot path).
    """
    g = float(obj[0]) * _removal_gain(p, m, seq, route_of, pos_of, D)
    if not (obj[1] > 0.0 or obj[2] > 0.0):
        return g
    r = route_of[p]
    i = pos_of[p]
    j = pos_of[m + p]
    m1, r1, m2 = _top2(nlen, F)
    mk_other = m2 if r == r1 else m1
    old = _ext(F[r, nlen[r] + 1], obj) + obj[1] * m1
    if nlen[r] == 2:
        return float(g + old - obj[1] * mk_other)
    acc = work[0]
    one = work[1]
    tmp = work[2]
    for h in range(F.shape[2]):
        acc[h] = F[r, i - 1, h]
    acc_del = F[r, i - 1, 8]
    prev = seq[r, i - 1]
    v = inv_speed[r]
    for k in range(i + 1, nlen[r] + 2):
        if k == j:
            continue
        x = seq[r, k]
        _single(x, e, lt, s, q, one)
        c2 = D[prev, x]
        _join(acc, one, c2 * v, c2, tmp)
        for h in range(len(tmp)):
            acc[h] = tmp[h]
        if m <= x < 2 * m:
            acc_del += acc[2] + acc[0]
        prev = x
    return float(g + old - _time_terms(acc, acc_del, obj, mk_other))


# -- the ALNS kernel -----------------------------------------------------------


@numba.njit(cache=True)
def _visible_routes(nlen: np.ndarray, rclass: np.ndarray, max_routes: int, ok: np.ndarray) -> None:
    """``ok[r]``: route ``r`` may take a request (used, or the first empty one of its class)."""
    n = len(nlen)
    used = 0
    for r in range(n):
        if nlen[r] > 0:
            used += 1
    open_new = used < max_routes
    seen = np.zeros(n, np.bool_)
    for r in range(n):
        if nlen[r] > 0:
            ok[r] = True
        elif open_new and not seen[rclass[r]]:
            ok[r] = True
            seen[rclass[r]] = True
        else:
            ok[r] = False


@numba.njit(cache=True)
def _recreate(
    bank: np.ndarray,
    nbank: int,
    k_regret: int,
    noise: float,
    rng: np.ndarray,
    max_routes: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    rclass: np.ndarray,
    changed: np.ndarray,
    W: np.ndarray,
    obj: np.ndarray,
    tau_a: np.ndarray,
    lam_a: float,
    prio: np.ndarray,
) -> int:
    """Insert the banked requests ``bank[:nbank]`` by regret-``k`` (1 = greedy); the rest stay.

    Insertions are priced on ``W`` and the objective ``obj`` (see
    :func:`_best_insert`; the makespan as it was when a price was made), the
    price of task ``p`` on route ``r`` raised by ``lam_a * (1 - tau_a[r, p])``
    (the colony's assignment pheromone, in [0, 1]; ``lam_a = 0``: none).
    A request of higher ``prio[p]`` goes first (the fleet stage's ejection
    counts; all zero: regret alone decides).
    Returns the number of requests left in the bank (moved to its front).
    """
    n = len(nlen)
    work = np.empty((6, SEG))
    cost = np.full((nbank, n), np.inf)
    ci = np.zeros((nbank, n), np.int64)
    cj = np.zeros((nbank, n), np.int64)
    ok = np.zeros(n, np.bool_)
    alive = np.ones(nbank, np.bool_)
    timed = obj[1] > 0.0
    m1, r1, m2 = _top2(nlen, F) if timed else (0.0, -1, 0.0)
    for b in range(nbank):
        p = bank[b]
        for r in range(n):
            if allowed[r, p]:
                c, i, j = _best_insert(
                    p, r, m, seq, nlen, F, B, D, e, lt, s, q, inv_speed, cap, np.inf, work, W,
                    obj, m2 if r == r1 else m1, m1,
                )  # fmt: skip
                if c < np.inf and lam_a > 0.0:
                    c *= 1.0 + lam_a * (1.0 - tau_a[r, p])
                if c < np.inf and noise > 0.0:
                    c = max(0.0, c + noise * (2.0 * _rand(rng) - 1.0))
                cost[b, r] = c
                ci[b, r] = i
                cj[b, r] = j
    left = nbank
    while left > 0:
        _visible_routes(nlen, rclass, max_routes, ok)
        best_b = int(-1)
        best_val = -np.inf
        best_c1 = np.inf
        best_r = int(-1)
        best_pr = -np.inf
        for b in range(nbank):
            if not alive[b]:
                continue
            pr = prio[bank[b]]
            if pr < best_pr:
                continue
            c1 = np.inf
            r1 = int(-1)
            # the k cheapest visible routes
            c2 = np.inf
            c3 = np.inf
            c4 = np.inf
            for r in range(n):
                if not ok[r]:
                    continue
                c = cost[b, r]
                if c < c1:
                    c4 = c3
                    c3 = c2
                    c2 = c1
                    c1 = c
                    r1 = r
                elif c < c2:
                    c4 = c3
                    c3 = c2
                    c2 = c
                elif c < c3:
                    c4 = c3
                    c3 = c
                elif c < c4:
                    c4 = c
            if r1 < 0:
                continue
            if k_regret <= 1:
                val = -c1
            else:
                val = 0.0
                big = 1e12
                val += (c2 if c2 < np.inf else big) - c1
                if k_regret >= 3:
                    val += (c3 if c3 < np.inf else big) - c1
                if k_regret >= 4:
                    val += (c4 if c4 < np.inf else big) - c1
            if pr > best_pr or val > best_val or (val == best_val and c1 < best_c1):
                best_pr = pr
                best_val = val
                best_c1 = c1
                best_b = b
                best_r = r1
        if best_b < 0:
            break
        p = bank[best_b]
        _insert_at(p, best_r, ci[best_b, best_r], cj[best_b, best_r], m, seq, nlen)
        _update_route(best_r, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
        changed[best_r] = True
        alive[best_b] = False
        left -= 1
        if timed:  # the makespan only matters to a makespan term
            m1, r1, m2 = _top2(nlen, F)
        mk_o = m2 if best_r == r1 else m1
        for b in range(nbank):
            if alive[b]:
                pb = bank[b]
                if allowed[best_r, pb]:
                    c, i, j = _best_insert(
                        pb,
                        best_r,
                        m,
                        seq,
                        nlen,
                        F,
                        B,
                        D,
                        e,
                        lt,
                        s,
                        q,
                        inv_speed,
                        cap,
                        np.inf,
                        work,
                        W,
                        obj,
                        mk_o,
                        m1,
                    )
                    if c < np.inf and lam_a > 0.0:
                        c *= 1.0 + lam_a * (1.0 - tau_a[best_r, pb])
                    if c < np.inf and noise > 0.0:
                        c = max(0.0, c + noise * (2.0 * _rand(rng) - 1.0))
                    cost[b, best_r] = c
                    ci[b, best_r] = i
                    cj[b, best_r] = j
    w = 0
    for b in range(nbank):
        if alive[b]:
            p = bank[b]
            bank[w] = p
            route_of[p] = -1
            route_of[m + p] = -1
            w += 1
    return w


@numba.njit(cache=True)
def _order(a: np.ndarray) -> np.ndarray:
    """Indices that sort ``a`` ascending (a shell sort: compiles far faster than np.argsort)."""
    n = len(a)
    idx = np.arange(n)
    gap = n // 2
    while gap > 0:
        for i in range(gap, n):
            x = idx[i]
            k = i
            while k >= gap and a[idx[k - gap]] > a[x]:
                idx[k] = idx[k - gap]
                k -= gap
            idx[k] = x
        gap //= 2
    return idx


@numba.njit(cache=True)
def _ruin(
    op: int,
    k: int,
    rng: np.ndarray,
    bank: np.ndarray,
    nbank: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    near: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> int:
    """Remove about ``k`` assigned requests by operator ``op``; returns the new bank size.

    Operators: 0 random, 1 related (Shaw), 2 worst (the largest saving of the
    objective, time terms included), 3 a whole route, 4 (a makespan term) half
    of the ``k`` (rounded up) from the latest route at random, topped up with
    requests related to them (the Shaw procedure).

    With requests in the bank, related removal starts half of the time next
    to a banked request (its nearest assigned one), so that the removal makes
    room where the bank has to go.
    """
    n = len(nlen)
    assigned = np.empty(m, np.int64)
    na = int(0)
    for p in range(m):
        if route_of[p] >= 0:
            assigned[na] = p
            na += 1
    if na == 0:
        return nbank
    if k > na:
        k = na
    chosen = np.zeros(m, np.bool_)
    picked = np.empty(m, np.int64)
    npk = int(0)
    if op == 0:  # random
        for t in range(k):
            x = t + _randint(rng, na - t)
            assigned[t], assigned[x] = assigned[x], assigned[t]
            picked[npk] = assigned[t]
            npk += 1
    elif op == 1 or op == 4:  # related (Shaw): near the requests already removed
        first = assigned[_randint(rng, na)]
        if op == 4 and obj[1] > 0.0:
            # the latest route decides the makespan: half of the requests (rounded up) are
            # its own, at random, the rest related to them
            _, r_t, _ = _top2(nlen, F)
            own = np.empty(nlen[r_t] // 2, np.int64)
            n_own = int(0)
            for t in range(1, nlen[r_t] + 1):
                x = seq[r_t, t]
                if x < m:
                    own[n_own] = x
                    n_own += 1
            k_own = (k + 1) // 2
            if k_own > n_own:
                k_own = n_own
            for t in range(k_own):
                x = t + _randint(rng, n_own - t)
                own[t], own[x] = own[x], own[t]
                chosen[own[t]] = True
                picked[npk] = own[t]
                npk += 1
        elif nbank > 0 and _rand(rng) < 0.5:
            # make room where a banked request would go: start next to it (fleet stage)
            ref = bank[_randint(rng, nbank)]
            for t in range(near.shape[1]):
                c = near[ref, t]
                if c < 0:
                    break
                if route_of[c] >= 0:
                    first = c
                    break
        elif obj[1] > 0.0 and _rand(rng) < 0.5:
            # the makespan is the last route's: start there
            _, r_last, _ = _top2(nlen, F)
            if r_last >= 0:
                x = seq[r_last, 1 + _randint(rng, nlen[r_last])]
                first = x if x < m else x - m
        if npk == 0:
            picked[0] = first
            chosen[first] = True
            npk = int(1)
        while npk < k:
            ref = picked[_randint(rng, npk)]
            y = _rand(rng)
            want = int(y**6 * (na - npk))
            cnt = 0
            got = -1
            for t in range(near.shape[1]):
                c = near[ref, t]
                if c < 0:
                    break
                if route_of[c] >= 0 and not chosen[c]:
                    if cnt == want:
                        got = c
                        break
                    cnt += 1
                    got = c
            if got < 0 or chosen[got]:
                # near list exhausted: any assigned request
                for t in range(na):
                    c = assigned[(t + _randint(rng, na)) % na]
                    if not chosen[c]:
                        got = c
                        break
            if got < 0 or chosen[got]:
                break
            chosen[got] = True
            picked[npk] = got
            npk += 1
    elif op == 2:  # worst: the costliest requests, randomised
        gain = np.empty(na)
        work = np.empty((3, SEG))
        for t in range(na):
            if obj[1] > 0.0 or obj[2] > 0.0:
                gain[t] = -_removal_value(
                    assigned[t], m, seq, nlen, F, route_of, pos_of, D, e, lt, s, q, inv_speed,
                    obj, work,
                )  # fmt: skip
            else:
                gain[t] = -_removal_gain(assigned[t], m, seq, route_of, pos_of, D)
        order = _order(gain)
        taken = np.zeros(na, np.bool_)
        for t in range(k):
            y = _rand(rng)
            want = int(y**3 * (na - t))
            cnt = 0
            for u in range(na):
                if taken[u]:
                    continue
                if cnt == want:
                    taken[u] = True
                    picked[npk] = assigned[order[u]]
                    npk += 1
                    break
                cnt += 1
    else:  # a whole route (the smaller ones more likely), topped up with related requests
        best_r = int(-1)
        best_score = np.inf
        for r in range(n):
            if nlen[r] > 0:
                score = nlen[r] * (0.5 + _rand(rng))
                if score < best_score:
                    best_score = score
                    best_r = r
        for t in range(1, nlen[best_r] + 1):
            x = seq[best_r, t]
            if x < m:
                picked[npk] = x
                npk += 1
    for t in range(npk):
        p = picked[t]
        r = route_of[p]
        _remove_from(p, r, m, seq, nlen, pos_of)
        _update_route(r, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
        changed[r] = True
        route_of[p] = -1
        route_of[m + p] = -1
        bank[nbank] = p
        nbank += 1
    return nbank


@numba.njit(cache=True)
def _total_distance(nlen: np.ndarray, F: np.ndarray) -> float:
    total = 0.0
    for r in range(len(nlen)):
        if nlen[r] > 0:
            total += F[r, nlen[r] + 1, 4]
    return total


@numba.njit(cache=True)
def _num_used(nlen: np.ndarray) -> int:
    used = 0
    for r in range(len(nlen)):
        if nlen[r] > 0:
            used += 1
    return used


@numba.njit(cache=True)
def _copy_routes(
    src_seq: np.ndarray,
    src_nlen: np.ndarray,
    src_F: np.ndarray,
    src_B: np.ndarray,
    dst_seq: np.ndarray,
    dst_nlen: np.ndarray,
    dst_F: np.ndarray,
    dst_B: np.ndarray,
    which: np.ndarray,
) -> None:
    """Copy the routes flagged in ``which`` from ``src`` to ``dst``."""
    for r in range(len(src_nlen)):
        if which[r]:
            k = src_nlen[r] + 2
            k_old = dst_nlen[r] + 2
            if k_old > k:
                k = k_old
            for h in range(k):  # loops, not slices: numba's checked slice copy compiles slowly
                dst_seq[r, h] = src_seq[r, h]
                for g in range(src_F.shape[2]):
                    dst_F[r, h, g] = src_F[r, h, g]
                for g in range(src_B.shape[2]):
                    dst_B[r, h, g] = src_B[r, h, g]
            dst_nlen[r] = src_nlen[r]


@numba.njit(cache=True)
def _reindex(
    m: int, seq: np.ndarray, nlen: np.ndarray, route_of: np.ndarray, pos_of: np.ndarray
) -> None:
    route_of[:] = -1
    for r in range(len(nlen)):
        for k in range(1, nlen[r] + 1):
            route_of[seq[r, k]] = r
            pos_of[seq[r, k]] = k


@numba.njit(cache=True)
def _take_out(
    p: int,
    r: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    obj: np.ndarray,
) -> None:
    """Take task ``p`` out of route ``r`` and refresh the route."""
    _remove_from(p, r, m, seq, nlen, pos_of)
    _update_route(r, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)


@numba.njit(cache=True)
def _put_in(
    p: int,
    r: int,
    i: int,
    j: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    obj: np.ndarray,
) -> None:
    """Insert task ``p`` into route ``r`` after positions ``i``, ``j`` and refresh the route."""
    _insert_at(p, r, i, j, m, seq, nlen)
    _update_route(r, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)


@numba.njit(cache=True)
def _move_stop(
    r: int,
    k: int,
    ins: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    obj: np.ndarray,
) -> None:
    """Put the stop at position ``k`` of route ``r`` after position ``ins`` of the route without it.

    ``ins < 0`` only takes it out (and parks it in ``seq[r, nlen[r] + 2]``,
    past the route's end); ``k = 0`` puts the parked stop back in.
    """
    n_stops = nlen[r]
    if k > 0:
        x = seq[r, k]
        for t in range(k, n_stops + 1):
            seq[r, t] = seq[r, t + 1]
        n_stops -= 1
        seq[r, n_stops + 2] = x  # parked past the route's end
    else:
        x = seq[r, n_stops + 2]
    if ins >= 0:
        for t in range(n_stops + 1, ins, -1):
            seq[r, t + 1] = seq[r, t]
        seq[r, ins + 1] = x
        n_stops += 1
    nlen[r] = n_stops
    _update_route(r, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)


@numba.njit(cache=True)
def _relocate_pass(
    order: np.ndarray,
    max_routes: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    rclass: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> float:
    """Pair relocation: move each pair to its best place anywhere if that lowers the value.

    Returns the value saved. Under a time objective a move priced by an
    estimate (a suffix with waiting) is checked on the refreshed routes and
    undone unless it really saves.
    """
    n = len(nlen)
    work = np.empty((6, SEG))
    ok = np.zeros(n, np.bool_)
    timed = obj[1] > 0.0 or obj[2] > 0.0
    saved = 0.0
    for t in range(len(order)):
        p = order[t]
        r0 = route_of[p]
        if r0 < 0:
            continue
        if timed:
            gain = _removal_value(
                p, m, seq, nlen, F, route_of, pos_of, D, e, lt, s, q, inv_speed, obj, work
            )
        else:
            gain = obj[0] * _removal_gain(p, m, seq, route_of, pos_of, D)
        if nlen[r0] == 2:
            gain += obj[3]
        if gain <= 1e-9:
            continue
        before = _value(nlen, F, obj) if timed else 0.0
        # price the pair's insertion on the route without it: take it out, reinsert if no better
        i0 = pos_of[p] - 1
        j0 = pos_of[m + p] - 2
        _take_out(p, r0, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
        _visible_routes(nlen, rclass, max_routes, ok)
        m1, r1, m2 = _top2(nlen, F) if timed else (0.0, -1, 0.0)
        bound = gain - 1e-9
        best_r = int(-1)
        bi = int(-1)
        bj = int(-1)
        for r in range(n):
            if not ok[r] or not allowed[r, p]:
                continue
            c, i, j = _best_insert(
                p, r, m, seq, nlen, F, B, D, e, lt, s, q, inv_speed, cap, bound, work, D, obj,
                m2 if r == r1 else m1, m1,
            )  # fmt: skip
            if c < bound:
                bound = c
                best_r = r
                bi = i
                bj = j
        if best_r >= 0:
            _put_in(p, best_r, bi, bj, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q,
                    inv_speed, obj)  # fmt: skip
            if not timed:
                saved += gain - bound
                changed[r0] = True
                changed[best_r] = True
                continue
            after = _value(nlen, F, obj)
            if after < before - 1e-9:
                saved += before - after
                changed[r0] = True
                changed[best_r] = True
                continue
            _take_out(
                p, best_r, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj
            )
        _put_in(p, r0, i0, j0, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
    return saved


@numba.njit(cache=True)
def _exchange_pass(
    order: np.ndarray,
    near: np.ndarray,
    num_near: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> float:
    """Pair exchange: swap a pair with a near pair of another route, each at its best place.

    Returns the value saved (checked on the refreshed routes under a time objective).
    """
    work = np.empty((6, SEG))
    timed = obj[1] > 0.0 or obj[2] > 0.0
    saved = 0.0
    for t in range(len(order)):
        a = order[t]
        for u in range(min(num_near, near.shape[1])):
            b = near[a, u]
            if b < 0:
                break
            ra = route_of[a]
            rb = route_of[b]
            if ra < 0 or rb < 0 or ra == rb or not allowed[rb, a] or not allowed[ra, b]:
                continue
            if timed:
                total_gain = _removal_value(
                    a, m, seq, nlen, F, route_of, pos_of, D, e, lt, s, q, inv_speed, obj, work
                ) + _removal_value(
                    b, m, seq, nlen, F, route_of, pos_of, D, e, lt, s, q, inv_speed, obj, work
                )  # fmt: skip
            else:
                total_gain = obj[0] * (
                    _removal_gain(a, m, seq, route_of, pos_of, D)
                    + _removal_gain(b, m, seq, route_of, pos_of, D)
                )
            if nlen[ra] == 2:
                total_gain += obj[3]
            if nlen[rb] == 2:
                total_gain += obj[3]
            if total_gain <= 1e-9:
                continue
            before = _value(nlen, F, obj) if timed else 0.0
            ia, ja = pos_of[a] - 1, pos_of[m + a] - 2
            ib, jb = pos_of[b] - 1, pos_of[m + b] - 2
            _take_out(a, ra, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
            _take_out(b, rb, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
            m1, r1, m2 = _top2(nlen, F) if timed else (0.0, -1, 0.0)
            if timed:  # what taking both out saves, exactly
                total_gain = before - _value(nlen, F, obj)
            ca, ia2, ja2 = _best_insert(
                a, rb, m, seq, nlen, F, B, D, e, lt, s, q, inv_speed, cap, total_gain, work, D,
                obj, m2 if rb == r1 else m1, m1,
            )  # fmt: skip
            ok = False
            if ca < total_gain:
                left = total_gain - ca - 1e-9
                cb, ib2, jb2 = _best_insert(
                    b, ra, m, seq, nlen, F, B, D, e, lt, s, q, inv_speed, cap, left, work, D,
                    obj, m2 if ra == r1 else m1, m1,
                )  # fmt: skip
                if cb < left:
                    _put_in(a, rb, ia2, ja2, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s,
                            q, inv_speed, obj)  # fmt: skip
                    _put_in(b, ra, ib2, jb2, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s,
                            q, inv_speed, obj)  # fmt: skip
                    ok = True
                    if timed:
                        after = _value(nlen, F, obj)
                        ok = after < before - 1e-9
                        if ok:
                            saved += before - after
                        else:
                            _take_out(a, rb, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s,
                                      q, inv_speed, obj)  # fmt: skip
                            _take_out(b, ra, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s,
                                      q, inv_speed, obj)  # fmt: skip
                    else:
                        saved += total_gain - ca - cb
                    if ok:
                        changed[ra] = True
                        changed[rb] = True
            if not ok:
                _insert_at(a, ra, ia, ja, m, seq, nlen)
                _put_in(b, rb, ib, jb, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q,
                        inv_speed, obj)  # fmt: skip
                _update_route(ra, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
    return saved


@numba.njit(cache=True)
def _stop_relocate_pass(
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> float:
    """Move single stops inside their route (a pickup stays before its drop-off).

    Returns the value saved. Distance alone prunes by the detour; a time
    objective prices every place by the route's value (a drop-off moved
    forward may drive more and deliver sooner) and checks the applied move.
    """
    n = len(nlen)
    one = np.empty(SEG)
    tmp = np.empty(SEG)
    tmp2 = np.empty(SEG)
    timed = obj[1] > 0.0 or obj[2] > 0.0
    wd = obj[0]
    saved = 0.0
    for r in range(n):
        k = int(1)  # not a literal: _move_stop compiles once
        while k <= nlen[r]:
            x = seq[r, k]
            a = seq[r, k - 1]
            b = seq[r, k + 1]
            gain = wd * (D[a, x] + D[x, b] - D[a, b])
            if gain <= 1e-9 and not timed:
                k += 1
                continue
            v = inv_speed[r]
            capr = cap[r] + EPS
            old = 0.0
            was = 0.0
            mk_other = 0.0
            if timed:
                m1, r1, m2 = _top2(nlen, F)
                mk_other = m2 if r == r1 else m1
                seg = F[r, nlen[r] + 1]
                old = _time_terms(seg, seg[8], obj, mk_other)
                was = wd * seg[4] + old
            # route without x
            _move_stop(
                r, k, int(-1), seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj
            )  # fmt: skip
            # the partner bounds where x may go: a pickup before its drop-off, and back
            if x < m:
                lo = 0
                hi = pos_of[m + x] - 1
            else:
                lo = pos_of[x - m]
                hi = nlen[r]
            best = gain - 1e-9
            best_i = -1
            _single(x, e, lt, s, q, one)
            for i in range(lo, hi + 1):
                if i == k - 1:
                    continue
                u = seq[r, i]
                w = seq[r, i + 1]
                dd = wd * (D[u, x] + D[x, w] - D[u, w])
                if dd < best or timed:
                    c = D[u, x]
                    _join(F[r, i], one, c * v, c, tmp)
                    if tmp[1] > EPS:
                        continue
                    c = D[x, w]
                    _join(tmp, B[r, i + 1], c * v, c, tmp2)
                    if tmp2[1] <= EPS and tmp2[6] <= capr:
                        if timed:
                            dl = 0.0
                            if obj[2] > 0.0:
                                pre = F[r, i, 8] + (tmp[2] + tmp[0] if x >= m else 0.0)
                                dl = _delivery_with(r, i + 1, tmp, pre, c * v, nlen[r], F, seq, s)
                            dd += _time_terms(tmp2, dl, obj, mk_other) - old
                        if dd < best:
                            best = dd
                            best_i = i
            ins = k - 1 if best_i < 0 else best_i
            _move_stop(
                r, int(0), ins, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj
            )  # fmt: skip
            if best_i >= 0 and timed:
                seg = F[r, nlen[r] + 1]
                now = wd * seg[4] + _time_terms(seg, seg[8], obj, mk_other)
                if now < was - 1e-9:
                    saved += was - now
                    changed[r] = True
                else:  # priced by an estimate that the refreshed route does not keep: undo
                    _move_stop(r, pos_of[x], k - 1, seq, nlen, F, B, route_of, pos_of, D, e, lt,
                               s, q, inv_speed, obj)  # fmt: skip
                    k += 1
            elif best_i >= 0:
                saved += gain - best
                changed[r] = True
            else:
                k += 1
    return saved


@numba.njit(cache=True)
def _drive_on(
    r_from: int,
    to: int,
    m: int,
    n: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    acc: np.ndarray,
) -> bool:
    """``acc``: route ``r_from``'s stops driven by robot ``to`` (a segment); False if infeasible."""
    k = nlen[r_from]
    v = inv_speed[to]
    one = np.empty(SEG)
    tmp = np.empty(SEG)
    prev = 2 * m + to
    _single(prev, e, lt, s, q, acc)
    acc[8] = 0.0
    if k == 0:
        return True
    total = 0.0
    for t in range(1, k + 2):
        x = seq[r_from, t] if t <= k else 2 * m + n + to
        if x < m and not allowed[to, x]:
            return False
        _single(x, e, lt, s, q, one)
        c = D[prev, x]
        _join(acc, one, c * v, c, tmp)
        for h in range(len(tmp)):
            acc[h] = tmp[h]
        if acc[1] > EPS or acc[6] > cap[to] + EPS:
            return False
        if m <= x < 2 * m:
            total += acc[2] + acc[0]
        prev = x
    acc[8] = total  # the drop-offs' completions, as in a route's prefixes
    return True


@numba.njit(cache=True)
def _pair_value(
    sa: np.ndarray, ka: int, sb: np.ndarray, kb: int, obj: np.ndarray, mk_other: float
) -> float:
    """Value of two routes (segments ``sa``, ``sb`` with ``ka``, ``kb`` stops) beside the others."""
    total = 0.0
    mk = mk_other
    if ka > 0:
        total += obj[0] * sa[4] + _ext(sa, obj)
        mk = max(mk, sa[2] + sa[0])
    if kb > 0:
        total += obj[0] * sb[4] + _ext(sb, obj)
        mk = max(mk, sb[2] + sb[0])
    return float(total + obj[1] * mk)


@numba.njit(cache=True)
def _route_swap_pass(
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    rclass: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> float:
    """Swap whole routes between two robots that differ (start, end, speed...); value saved.

    Interchangeable robots (one class) are skipped: swapping them changes
    nothing. The routes are driven stop by stop, so the price is exact.
    """
    n = len(nlen)
    saved = 0.0
    buf = np.empty(seq.shape[1], np.int64)
    sa = np.empty(SEG)
    sb = np.empty(SEG)
    timed = obj[1] > 0.0 or obj[2] > 0.0
    for a in range(n):
        for b in range(a + 1, n):
            if rclass[a] == rclass[b] or (nlen[a] == 0 and nlen[b] == 0):
                continue
            ka, kb = nlen[a], nlen[b]
            mk_other = 0.0
            if timed and obj[1] > 0.0:
                for r in range(n):
                    if r != a and r != b and nlen[r] > 0:
                        mk_other = max(mk_other, F[r, nlen[r] + 1, 2] + F[r, nlen[r] + 1, 0])
            old = _pair_value(F[a, ka + 1], ka, F[b, kb + 1], kb, obj, mk_other)
            # b's stops on robot a, a's on robot b
            if not _drive_on(b, a, m, n, seq, nlen, D, e, lt, s, q, inv_speed, cap, allowed, sa):
                continue
            if not _pair_value(sa, kb, sb, int(0), obj, 0.0) < old - 1e-9:
                continue
            if not _drive_on(a, b, m, n, seq, nlen, D, e, lt, s, q, inv_speed, cap, allowed, sb):
                continue
            new = _pair_value(sa, kb, sb, ka, obj, mk_other)
            if not new < old - 1e-9:
                continue
            for h in range(ka):
                buf[h] = seq[a, 1 + h]
            for h in range(kb):
                seq[a, 1 + h] = seq[b, 1 + h]
            seq[a, kb + 1] = 2 * m + n + a
            for h in range(ka):
                seq[b, 1 + h] = buf[h]
            seq[b, ka + 1] = 2 * m + n + b
            nlen[a], nlen[b] = kb, ka
            _update_route(a, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
            _update_route(b, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
            changed[a] = True
            changed[b] = True
            saved += old - new
    return saved


@numba.njit(cache=True)
def _tail_classes(
    m: int, n: int, D: np.ndarray, e: np.ndarray, lt: np.ndarray, s: np.ndarray,
    inv_speed: np.ndarray, allowed: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Robots that may swap route tails share a class: same speed, end and skills.

    Their starts may differ: a tail (a suffix segment, up to the route's end)
    priced for one robot is priced for the other. Capacities are checked by
    each move.
    """
    tcls = np.full(n, -1, np.int64)
    reps = np.empty(n, np.int64)
    k = 0
    for r in range(n):
        er = 2 * m + n + r
        for c in range(k):
            o = reps[c]
            eo = 2 * m + n + o
            same = inv_speed[r] == inv_speed[o] and e[er] == e[eo] and lt[er] == lt[eo]
            same = same and s[er] == s[eo]
            x = 0
            while same and x < 2 * m:
                same = D[x, er] == D[x, eo]
                x += 1
            x = 0
            while same and x < m:
                same = allowed[r, x] == allowed[o, x]
                x += 1
            if same:
                tcls[r] = c
                break
        if tcls[r] < 0:
            reps[k] = r
            tcls[r] = k
            k += 1
    return tcls


@numba.njit(cache=True)
def _zero_cuts(r: int, m: int, seq: np.ndarray, nlen: np.ndarray, zero: np.ndarray) -> None:
    """``zero[r, k]``: no request of route ``r`` is open after its position ``k`` (a cut point)."""
    num_open = 0
    zero[r, 0] = True
    for k in range(1, nlen[r] + 1):
        num_open += 1 if seq[r, k] < m else -1
        zero[r, k] = num_open == 0


@numba.njit(cache=True)
def _tail_delivery(
    r: int, k: int, pre: np.ndarray, pre_del: float, t: float, n_stops: int, F: np.ndarray,
    seq: np.ndarray, s: np.ndarray,
) -> tuple[float, bool]:  # fmt: skip
    """Drop-offs' completions of ``pre`` followed by route ``r``'s stops from ``k`` on; exact?

    Exact (:func:`_delivery_with`) when the stops arrive no earlier than
    today; earlier, a lower bound (every drop-off as much earlier as the
    first stop), which the caller makes exact by :func:`_drive_delivery`.
    """
    fk = F[r, k]
    arrive_now = fk[2] + fk[0] - s[seq[r, k]] - (fk[9] - F[r, k - 1, 9])
    delta = pre[2] + pre[0] + t - arrive_now
    if delta >= 0.0:
        return _delivery_with(r, k, pre, pre_del, t, n_stops, F, seq, s), True
    nd = F[r, n_stops + 1, 7] - F[r, k - 1, 7]
    later = F[r, n_stops + 1, 8] - F[r, k - 1, 8]
    return float(pre_del + later + nd * delta), nd == 0.0


@numba.njit(cache=True)
def _drive_delivery(
    pre: np.ndarray, pre_del: float, prev: int, r: int, k: int, n_stops: int, m: int, v: float,
    seq: np.ndarray, D: np.ndarray, e: np.ndarray, lt: np.ndarray, s: np.ndarray, q: np.ndarray,
    work: np.ndarray,
) -> float:  # fmt: skip
    """Drop-offs' completions of ``pre`` (last stop ``prev``), then route ``r``'s from ``k``."""
    acc = work[0]
    one = work[1]
    tmp = work[2]
    for h in range(BSEG):
        acc[h] = pre[h]
    total = pre_del
    for t in range(k, n_stops + 1):
        x = seq[r, t]
        _single(x, e, lt, s, q, one)
        c = D[prev, x]
        _join(acc, one, c * v, c, tmp)
        for h in range(BSEG):
            acc[h] = tmp[h]
        if x >= m:
            total += acc[2] + acc[0]
        prev = x
    return float(total)


@numba.njit(cache=True)
def _swap_tails(
    ra: int, i: int, rb: int, j: int, m: int, seq: np.ndarray, nlen: np.ndarray, F: np.ndarray,
    B: np.ndarray, route_of: np.ndarray, pos_of: np.ndarray, D: np.ndarray, e: np.ndarray,
    lt: np.ndarray, s: np.ndarray, q: np.ndarray, inv_speed: np.ndarray, obj: np.ndarray,
    buf: np.ndarray,
) -> None:  # fmt: skip
    """Route ``ra`` keeps its stops up to position ``i`` and takes ``rb``'s after ``j``; and back.

    Both routes are refreshed. Its own inverse: the same call on the new
    routes restores the old ones.
    """
    n = len(nlen)
    la = nlen[ra]
    lb = nlen[rb]
    w = 0
    for k in range(i + 1, la + 1):
        buf[w] = seq[ra, k]
        w += 1
    for k in range(j + 1, lb + 1):
        seq[ra, i + k - j] = seq[rb, k]
    seq[ra, i + lb - j + 1] = 2 * m + n + ra
    for k in range(w):
        seq[rb, j + 1 + k] = buf[k]
    seq[rb, j + w + 1] = 2 * m + n + rb
    nlen[ra] = i + lb - j
    nlen[rb] = j + w
    _update_route(ra, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)
    _update_route(rb, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)


@numba.njit(cache=True)
def _tail_value(
    ra: int, i: int, rb: int, j: int, drive: bool, m: int, seq: np.ndarray, nlen: np.ndarray,
    F: np.ndarray, B: np.ndarray, D: np.ndarray, e: np.ndarray, lt: np.ndarray, s: np.ndarray,
    q: np.ndarray, v: float, cap: np.ndarray, obj: np.ndarray, mk_other: float,
    work: np.ndarray,
) -> tuple[float, bool]:  # fmt: skip
    """Value of routes ``ra``, ``rb`` once they swap tails after ``i``, ``j``; is it exact?

    ``inf`` if a new route is late or overloaded. Distance, finish and time
    warp are exact (segments joined in O(1)); so is delivery where the new
    tail arrives no earlier than today (:func:`_tail_delivery`), else a lower
    bound, exact with ``drive`` (the tail driven stop by stop).
    """
    val = 0.0
    mk = mk_other
    exact = True
    for side in range(2):
        r1, c1, r2, c2 = (ra, i, rb, j) if side == 0 else (rb, j, ra, i)
        if c1 + nlen[r2] - c2 == 0:
            continue  # an empty route
        out = work[3 + side]
        u = seq[r1, c1]
        c = D[u, seq[r2, c2 + 1]]
        _join(F[r1, c1], B[r2, c2 + 1], c * v, c, out)
        if out[1] > EPS or out[6] > cap[r1] + EPS:
            return np.inf, True
        val += obj[0] * out[4] + obj[3]
        f = out[2] + out[0]
        if f > mk:
            mk = f
        if obj[2] > 0.0:
            if drive:
                dl = _drive_delivery(
                    F[r1, c1], F[r1, c1, 8], u, r2, c2 + 1, nlen[r2], m, v, seq, D, e, lt, s, q,
                    work,
                )  # fmt: skip
            else:
                dl, ex = _tail_delivery(
                    r2, c2 + 1, F[r1, c1], F[r1, c1, 8], c * v, nlen[r2], F, seq, s
                )  # fmt: skip
                exact = exact and ex
            val += obj[2] * dl
    return float(val + obj[1] * mk), exact


@numba.njit(cache=True)
def _tail_pass(
    max_routes: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    rclass: np.ndarray,
    tcls: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> float:
    """Tail exchange (2-opt*): two routes swap their stops after a cut where nothing is on board.

    Each route is cut only where no request is open (so every pair stays on
    one side), and only robots of one tail class (:func:`_tail_classes`)
    trade. A candidate is priced in O(1) by joining the prefix segment of one
    route with the suffix segment of the other (:func:`_tail_value`; a
    delivery bound is made exact by driving the tail, O(length), only for a
    candidate whose bound beats the best). Per pair of routes the best
    candidate is applied; under time terms the move is checked on the
    refreshed routes and undone unless it saves. Returns the value saved.
    """
    n = len(nlen)
    timed = obj[1] > 0.0 or obj[2] > 0.0
    zero = np.zeros(seq.shape, np.bool_)
    for r in range(n):
        _zero_cuts(r, m, seq, nlen, zero)
    ok = np.zeros(n, np.bool_)
    _visible_routes(nlen, rclass, max_routes, ok)
    used = _num_used(nlen)
    buf = np.empty(seq.shape[1], np.int64)
    work = np.empty((5, SEG))
    saved = 0.0
    for ra in range(n):
        for rb in range(ra + 1, n):
            la = nlen[ra]
            lb = nlen[rb]
            if tcls[ra] != tcls[rb] or not ok[ra] or not ok[rb] or la + lb == 0:
                continue
            v = inv_speed[ra]
            was = int(la > 0) + int(lb > 0)
            mk_other = 0.0
            if obj[1] > 0.0:
                for r in range(n):
                    if r != ra and r != rb and nlen[r] > 0:
                        f = F[r, nlen[r] + 1, 2] + F[r, nlen[r] + 1, 0]
                        if f > mk_other:
                            mk_other = f
            old = _pair_value(F[ra, la + 1], la, F[rb, lb + 1], lb, obj, mk_other) + obj[3] * was
            best = old - 1e-9
            bi = int(-1)
            bj = int(-1)
            for i in range(la + 1):
                if not zero[ra, i]:
                    continue
                x = seq[ra, i]
                x1 = seq[ra, i + 1]
                for j in range(lb + 1):
                    if not zero[rb, j] or (i == 0 and j == 0) or (i == la and j == lb):
                        continue
                    na = i + lb - j
                    nb = j + la - i
                    now = int(na > 0) + int(nb > 0)
                    if now > was and used - was + now > max_routes:
                        continue
                    # the distance part first: a bound (the time terms are >= 0)
                    y = seq[rb, j]
                    val = obj[3] * now
                    if na > 0:
                        val += obj[0] * (F[ra, i, 4] + D[x, seq[rb, j + 1]] + B[rb, j + 1, 4])
                    if nb > 0:
                        val += obj[0] * (F[rb, j, 4] + D[y, x1] + B[ra, i + 1, 4])
                    if not val < best:
                        continue
                    # priced by segments, then (a delivery bound only) by driving the tails;
                    # one call site and a bool variable: the kernel compiles once
                    drive = False
                    for _ in range(2):
                        val, exact = _tail_value(
                            ra, i, rb, j, drive, m, seq, nlen, F, B, D, e, lt, s, q, v, cap, obj,
                            mk_other, work,
                        )  # fmt: skip
                        if exact or not val < best:
                            break
                        drive = True
                    if val < best:
                        best = val
                        bi = i
                        bj = j
            if bi < 0:
                continue
            before = _value(nlen, F, obj) if timed else 0.0
            _swap_tails(
                ra, bi, rb, bj, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed,
                obj, buf,
            )  # fmt: skip
            gain = old - best
            if timed:
                gain = before - _value(nlen, F, obj)
                if not gain > 1e-9:  # rounding: undo
                    _swap_tails(
                        ra, bi, rb, bj, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q,
                        inv_speed, obj, buf,
                    )  # fmt: skip
                    continue
            saved += gain
            changed[ra] = True
            changed[rb] = True
            _zero_cuts(ra, m, seq, nlen, zero)
            _zero_cuts(rb, m, seq, nlen, zero)
            used = _num_used(nlen)
            _visible_routes(nlen, rclass, max_routes, ok)
    return saved


@numba.njit(cache=True)
def _move_block(
    r: int, i: int, k: int, ins: int, m: int, seq: np.ndarray, nlen: np.ndarray, F: np.ndarray,
    B: np.ndarray, route_of: np.ndarray, pos_of: np.ndarray, D: np.ndarray, e: np.ndarray,
    lt: np.ndarray, s: np.ndarray, q: np.ndarray, inv_speed: np.ndarray, obj: np.ndarray,
    blk: np.ndarray,
) -> None:  # fmt: skip
    """Take route ``r``'s stops ``i+1 .. k`` out into ``blk`` (``k > i``), or put ``blk[:-k]``
    back after position ``ins`` (``k < 0``: ``-k`` stops); the route is refreshed."""
    n_stops = nlen[r]
    if k > 0:
        w = k - i
        for t in range(w):
            blk[t] = seq[r, i + 1 + t]
        for t in range(k + 1, n_stops + 2):
            seq[r, t - w] = seq[r, t]
        nlen[r] = n_stops - w
    else:
        w = -k
        for t in range(n_stops + 1, ins, -1):
            seq[r, t + w] = seq[r, t]
        for t in range(w):
            seq[r, ins + 1 + t] = blk[t]
        nlen[r] = n_stops + w
    _update_route(r, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, obj)


@numba.njit(cache=True)
def _block_pass(
    max_routes: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    rclass: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
) -> float:
    """Block relocation: move 2-3 consecutive requests with nothing else on board to another cut.

    A block runs from one cut where no request is open to a later one (2 or 3
    requests: single pairs are the pair relocation's). It is taken out, then
    priced at every cut of every visible route (driven stop by stop from the
    cut's prefix, then joined with the suffix segment: exact) and put at the
    best place, back where it was if none saves. Returns the value saved
    (checked on the refreshed routes under time terms).
    """
    n = len(nlen)
    timed = obj[1] > 0.0 or obj[2] > 0.0
    zero = np.zeros(seq.shape, np.bool_)
    ok = np.zeros(n, np.bool_)
    blk = np.empty(6, np.int64)
    work = np.empty((5, SEG))
    acc = work[3]
    tmp = work[4]
    one = np.empty(SEG)
    saved = 0.0
    for r0 in range(n):
        i = int(0)
        tried = int(-1)  # the end of the block last tried from i
        while i < nlen[r0]:
            _zero_cuts(r0, m, seq, nlen, zero)
            if not zero[r0, i]:
                i += 1
                continue
            # the block's end: a cut 2 or 3 requests after i (the larger first)
            k = int(-1)
            for t in range(min(nlen[r0], i + 6), i + 3, -1):
                if zero[r0, t] and (tried < 0 or t < tried):
                    k = t
                    break
            if k < 0:
                tried = int(-1)
                i += 1
                continue
            tried = k
            w = k - i
            bad = False
            before = _value(nlen, F, obj)
            blk_dist = 0.0
            for t in range(i + 1, k):
                blk_dist += D[seq[r0, t], seq[r0, t + 1]]
            _move_block(r0, i, k, int(-1), m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q,
                        inv_speed, obj, blk)  # fmt: skip
            for t in range(w):
                route_of[blk[t]] = -1
            gain = before - _value(nlen, F, obj)
            if gain <= 1e-9:
                bad = True
            best = gain - 1e-9
            best_r = int(-1)
            best_c = int(-1)
            if not bad:
                _visible_routes(nlen, rclass, max_routes, ok)
                m1, r1, m2 = _top2(nlen, F)
                for r in range(n):
                    if not ok[r]:
                        continue
                    fits = True
                    for t in range(w):
                        if blk[t] < m and not allowed[r, blk[t]]:
                            fits = False
                    if not fits:
                        continue
                    _zero_cuts(r, m, seq, nlen, zero)
                    v = inv_speed[r]
                    capr = cap[r] + EPS
                    ln = nlen[r]
                    old = 0.0
                    if ln > 0:
                        seg = F[r, ln + 1]
                        old = obj[0] * seg[4] + obj[3] + (obj[2] * seg[8] if obj[2] > 0.0 else 0.0)
                    old += obj[1] * m1
                    mk_other = m2 if r == r1 else m1
                    for c in range(ln + 1):
                        if not zero[r, c] or (r == r0 and c == i):
                            continue
                        a = seq[r, c]
                        b = seq[r, c + 1]
                        # a bound first: the distance, and each of the block's drop-offs done
                        # after the prefix (the time terms only grow by an insertion)
                        dd = D[a, blk[0]] + blk_dist + D[blk[w - 1], b] - D[a, b]
                        lb = obj[0] * dd + (obj[3] if ln == 0 else 0.0)
                        lb += obj[2] * (0.5 * w) * (F[r, c, 2] + F[r, c, 0])
                        if not lb < best:
                            continue
                        for h in range(BSEG):
                            acc[h] = F[r, c, h]
                        dl = F[r, c, 8] if obj[2] > 0.0 else 0.0
                        prev = seq[r, c]
                        feasible = True
                        for t in range(w):
                            x = blk[t]
                            _single(x, e, lt, s, q, one)
                            d = D[prev, x]
                            _join(acc, one, d * v, d, tmp)
                            for h in range(BSEG):
                                acc[h] = tmp[h]
                            if acc[1] > EPS or acc[6] > capr:
                                feasible = False
                                break
                            if x >= m:
                                dl += acc[2] + acc[0]
                            prev = x
                        if not feasible:
                            continue
                        d = D[prev, seq[r, c + 1]]
                        _join(acc, B[r, c + 1], d * v, d, tmp)
                        if tmp[1] > EPS or tmp[6] > capr:
                            continue
                        val = obj[0] * tmp[4] + obj[3]
                        f = tmp[2] + tmp[0]
                        val += obj[1] * (f if f > mk_other else mk_other)
                        if obj[2] > 0.0:
                            if c + 1 <= ln:  # exact: the suffix arrives no earlier (triangle
                                # inequality; else a bound, and the applied move is checked)
                                dl = _tail_delivery(r, c + 1, acc, dl, d * v, ln, F, seq, s)[0]
                            val += obj[2] * dl
                        if val - old < best:
                            best = val - old
                            best_r = r
                            best_c = c
            if best_r >= 0:
                _move_block(best_r, int(0), -w, best_c, m, seq, nlen, F, B, route_of, pos_of, D,
                            e, lt, s, q, inv_speed, obj, blk)  # fmt: skip
                after = _value(nlen, F, obj)
                if not timed or after < before - 1e-9:
                    saved += before - after
                    changed[r0] = True
                    changed[best_r] = True
                    tried = int(-1)
                    continue  # the stops now after i: try them
                # priced by a value the refreshed routes do not keep: undo
                _move_block(best_r, best_c, best_c + w, int(-1), m, seq, nlen, F, B, route_of,
                            pos_of, D, e, lt, s, q, inv_speed, obj, blk)  # fmt: skip
            _move_block(r0, i, -w, i, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q,
                        inv_speed, obj, blk)  # fmt: skip
    return saved


@numba.njit(cache=True)
def _local_search(
    rng: np.ndarray,
    max_routes: int,
    near: np.ndarray,
    num_near: int,
    m: int,
    seq: np.ndarray,
    nlen: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    route_of: np.ndarray,
    pos_of: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    rclass: np.ndarray,
    changed: np.ndarray,
    obj: np.ndarray,
    max_passes: int,
) -> float:
    """Pair relocation and exchange, tail exchange, block and stop relocation, route swaps.

    At most ``max_passes`` passes of the six (one pass tries each once
    everywhere), fewer when a pass improves nothing.
    """
    order = np.arange(m)
    tcls = _tail_classes(m, len(nlen), D, e, lt, s, inv_speed, allowed)
    total = 0.0
    for _ in range(max_passes):
        for t in range(m - 1, 0, -1):
            x = _randint(rng, t + 1)
            order[t], order[x] = order[x], order[t]
        g = _relocate_pass(
            order, max_routes, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed,
            cap, allowed, rclass, changed, obj,
        )  # fmt: skip
        g += _exchange_pass(
            order, near, num_near, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q,
            inv_speed, cap, allowed, changed, obj,
        )  # fmt: skip
        g += _tail_pass(
            max_routes, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, cap,
            rclass, tcls, changed, obj,
        )  # fmt: skip
        g += _block_pass(
            max_routes, m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, cap,
            allowed, rclass, changed, obj,
        )  # fmt: skip
        g += _stop_relocate_pass(
            m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, cap, changed, obj
        )
        g += _route_swap_pass(
            m, seq, nlen, F, B, route_of, pos_of, D, e, lt, s, q, inv_speed, cap, allowed,
            rclass, changed, obj,
        )  # fmt: skip
        total += g
        if g <= 1e-9:
            break
    return total


@numba.njit(cache=True)
def _alns(
    num_iter: int,
    temperature: float,
    temp_factor: float,
    bank_penalty: float,
    q_min: int,
    q_max: int,
    noise: float,
    max_routes: int,
    weights: np.ndarray,
    rng: np.ndarray,
    m: int,
    cur: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    cur_bank: np.ndarray,
    cur_nbank: np.ndarray,
    best: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    best_bank: np.ndarray,
    best_nbank: np.ndarray,
    best_value: np.ndarray,
    D: np.ndarray,
    e: np.ndarray,
    lt: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    inv_speed: np.ndarray,
    cap: np.ndarray,
    allowed: np.ndarray,
    rclass: np.ndarray,
    near: np.ndarray,
    num_near: int,
    polish_passes: int,
    obj: np.ndarray,
    W: np.ndarray,
    tau_a: np.ndarray,
    lam_a: float,
    bank_w: np.ndarray,
) -> float:
    """``num_iter`` ALNS iterations from ``cur``; improves ``best`` in place.

    ``bank_w[p]`` (the fleet stage's ejection counts, Nagata & Braysy 2009)
    grows by one for each iteration that request ``p`` spends in the current
    bank; the acceptance prices a banked request at ``bank_penalty * (1 +
    bank_w[p])`` and the insertion puts the most ejected requests first, so
    that the search trades a request it cannot place for others instead of
    idling on the same one. ``best`` is kept by the plain penalty (fewest
    banked, then distance).

    Solutions are ``(seq, nlen, F, B)``; the value of one is its objective
    value (``obj``, see :func:`_value`) plus ``bank_penalty`` per banked
    request; ``best`` is kept by value, then distance (``best_value``).
    Operators are drawn by ``weights`` (removal then insertion operators; 0
    turns one off); the last insertion operator is the colony's (regret-2
    priced on ``W`` and ``tau_a``, see :func:`_recreate`).
    The temperature is multiplied by ``temp_factor`` per iteration; the last
    temperature is returned.
    """
    seq, nlen, F, B = cur
    n = len(nlen)
    # the working copy
    wseq = seq.copy()
    wnlen = nlen.copy()
    wF = F.copy()
    wB = B.copy()
    route_of = np.full(2 * m, -1, np.int64)
    pos_of = np.zeros(2 * m, np.int64)
    _reindex(m, wseq, wnlen, route_of, pos_of)
    wbank = np.empty(m, np.int64)
    changed = np.zeros(n, np.bool_)
    all_routes = np.ones(n, np.bool_)
    nb_cur = cur_nbank[0]
    cur_value = _value(nlen, F, obj) + bank_penalty * nb_cur
    for t in range(nb_cur):
        cur_value += bank_penalty * bank_w[cur_bank[t]]
    T = temperature
    for _ in range(num_iter):
        # choose operators by roulette
        tot = 0.0
        for k in range(NUM_REMOVALS):
            tot += weights[k]
        x = _rand(rng) * tot
        op_r = 0  # (a rounding that passes every weight: not a switched-off operator)
        for k in range(NUM_REMOVALS):
            x -= weights[k]
            if x <= 0.0:
                op_r = k
                break
        tot = 0.0
        for k in range(NUM_INSERTIONS):
            tot += weights[NUM_REMOVALS + k]
        x = _rand(rng) * tot
        op_i = NUM_INSERTIONS - 1
        for k in range(NUM_INSERTIONS):
            x -= weights[NUM_REMOVALS + k]
            if x <= 0.0:
                op_i = k
                break
        use_noise = _rand(rng) < 0.5
        k_rm = q_min + _randint(rng, q_max - q_min + 1)
        changed[:] = False
        nb = nb_cur
        for h in range(nb):
            wbank[h] = cur_bank[h]
        nb = _ruin(
            op_r,
            k_rm,
            rng,
            wbank,
            nb,
            m,
            wseq,
            wnlen,
            wF,
            wB,
            route_of,
            pos_of,
            D,
            e,
            lt,
            s,
            q,
            inv_speed,
            near,
            changed,
            obj,
        )
        colony = op_i == NUM_INSERTIONS - 1  # the colony's regret-2, priced on W with lambda
        nb = _recreate(
            wbank,
            nb,
            2 if colony else op_i + 1,
            noise if use_noise else 0.0,
            rng,
            max_routes,
            m,
            wseq,
            wnlen,
            wF,
            wB,
            route_of,
            pos_of,
            D,
            e,
            lt,
            s,
            q,
            inv_speed,
            cap,
            allowed,
            rclass,
            changed,
            W if colony else D,
            obj,
            tau_a,
            lam_a if colony else 0.0,
            bank_w,
        )
        value = _value(wnlen, wF, obj) + bank_penalty * nb
        dist_w = _total_distance(wnlen, wF)
        w_value = value
        for t in range(nb):
            w_value += bank_penalty * bank_w[wbank[t]]
        accept = False
        if value < best_value[0] - 1e-9 or (
            value <= best_value[0] + 1e-9 and dist_w < best_value[1] - 1e-9
        ):
            if polish_passes > 0 and nb == 0:
                _local_search(
                    rng,
                    max_routes,
                    near,
                    num_near,
                    m,
                    wseq,
                    wnlen,
                    wF,
                    wB,
                    route_of,
                    pos_of,
                    D,
                    e,
                    lt,
                    s,
                    q,
                    inv_speed,
                    cap,
                    allowed,
                    rclass,
                    changed,
                    obj,
                    polish_passes,
                )
                value = _value(wnlen, wF, obj) + bank_penalty * nb
                dist_w = _total_distance(wnlen, wF)
            accept = True
            w_value = value
            for t in range(nb):
                w_value += bank_penalty * bank_w[wbank[t]]
            best_value[0] = value
            best_value[1] = dist_w
            _copy_routes(wseq, wnlen, wF, wB, best[0], best[1], best[2], best[3], all_routes)
            for h in range(nb):
                best_bank[h] = wbank[h]
            best_nbank[0] = nb
        elif w_value < cur_value - 1e-9 or (
            w_value > cur_value + 1e-9
            and T > 0.0
            and _rand(rng) < math.exp(-(w_value - cur_value) / T)
        ):
            accept = True
        if accept:
            _copy_routes(wseq, wnlen, wF, wB, seq, nlen, F, B, changed)
            for h in range(nb):
                cur_bank[h] = wbank[h]
            nb_cur = nb
            cur_value = w_value
        else:
            _copy_routes(seq, nlen, F, B, wseq, wnlen, wF, wB, changed)
            _reindex(m, wseq, wnlen, route_of, pos_of)
        if nb_cur > 0:  # the ejection counts of what stays banked grow; so does its price
            for t in range(nb_cur):
                bank_w[cur_bank[t]] += 1.0
            cur_value += bank_penalty * nb_cur
        T *= temp_factor
    cur_nbank[0] = nb_cur
    return T


# -- the Python driver ------------------------------------------------------------
# -- the Python driver ------------------------------------------------------------

State = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass
class EngineResult:
    """What :func:`search` returns.

    Attributes
    ----------
    routes
        Per robot, its stops (node numbers of the engine: task ``j``'s pickup
        is ``j``, its drop-off ``m + j``).
    distance
        Total distance.
    num_robots
        Robots used.
    unassigned
        Tasks the search could not place (empty for a complete plan).
    num_iterations
        ALNS iterations run.
    history
        ``(seconds, robots, distance)`` each time the best plan improved.
    fleet_attempts
        The fleet stage's attempts, each ``(seconds at its end, robots it
        tried, requests it removed, requests it left unplaced)``; 0 left
        unplaced is a success.
    fleet_seconds
        Seconds from the start to the end of the fleet stage (0 without one).
    """

    routes: list[list[int]]
    distance: float
    num_robots: int
    unassigned: list[int]
    num_iterations: int
    history: list[tuple[float, int, float]] = field(default_factory=list)
    fleet_attempts: list[tuple[float, int, int, int]] = field(default_factory=list)
    fleet_seconds: float = 0.0


@dataclass(frozen=True)
class EngineParams:
    """Knobs of the ALNS (defaults after Ropke & Pisinger 2006, tuned on Li & Lim).

    Attributes
    ----------
    q_max_fraction
        Most requests removed per iteration, as a share of the tasks (at least 4).
    q_max
        Most requests removed per iteration, absolute.
    fleet_q_max
        The same in the fleet stage, whose attempts want many quick
        iterations more than large ruins.
    noise
        Insertion noise, as a share of the largest distance.
    time_noise
        The same under a makespan or delivery term, as a share of the time
        of the longest leg (measured on 30 small instances with brute-force
        optima: 0.3 found 27, 1 found 28, 3 found 29).
    start_worse
        A plan this much worse (relative) than the start is accepted with
        probability 1/2 at the start temperature.
    end_temperature_fraction
        Final temperature as a share of the start temperature.
    fleet_fraction
        Most of the time spent removing robots (``robots`` objective).
    fleet_patience
        An attempt to remove a robot gives up when its bank of unplaced
        requests has not shrunk for this share of the time.
    fleet_far_failures
        The fleet stage ends (before its share of the time) after this many
        failed attempts at one fleet size that never came close: whose bank
        never held as few as ``max(2, fleet_close * removed)`` requests. An
        attempt that came close is tried again (on the next of the shortest
        routes) until the share runs out.
    fleet_close
        What counts as close, as a share of the requests an attempt removed.
    chunk
        ALNS iterations between two looks at the clock.
    num_near
        Near pairs tried by the pair exchange.
    polish
        Run the local search (pair relocation and exchange, tail exchange,
        block and stop relocation, route swaps) on each new best plan.
    colony
        Run the colony's insertion operator (pheromone on task -> robot and
        stop -> stop, learnt from the best plans).
    evaporation
        Share of the pheromone that evaporates per chunk (and the weight of
        the best plan's deposit).
    pheromone_weight
        How much pheromone discounts a price: an arc with full sequence
        pheromone costs ``1 - pheromone_weight`` of its distance, a task on a
        robot without assignment pheromone ``1 + pheromone_weight`` times its price.
    makespan_q_max
        Most requests removed per iteration under a makespan term (replaces
        ``q_max`` there): many small ruins beat few large ones, since one
        route decides the value (capacity 1, 10 x 100 tasks, 10 s, 5 runs:
        1.020 times the timed path's makespan at 10 with the late removal,
        1.033 at 40 without it).
    late_removal
        Under a makespan term, a removal operator that takes requests of the
        latest route (half of them, rounded up) and related ones. Measured
        for delivery too (the route whose drop-offs complete latest in all,
        and smaller ruins): no gain beyond the noise, so delivery keeps the
        distance settings (its ``worst`` removal prices each request's
        delivery exactly).
    """

    q_max_fraction: float = 0.6
    q_max: int = 40
    fleet_q_max: int = 20
    noise: float = 0.025
    time_noise: float = 3.0
    start_worse: float = 0.05
    end_temperature_fraction: float = 0.002
    fleet_fraction: float = 0.5
    fleet_patience: float = 0.1
    fleet_far_failures: int = 2
    fleet_close: float = 0.1
    chunk: int = 50
    num_near: int = 12
    polish: bool = True
    colony: bool = False
    evaporation: float = 0.1
    pheromone_weight: float = 0.3
    makespan_q_max: int = 10
    late_removal: bool = True

    def __post_init__(self) -> None:
        for name in (
            "q_max_fraction", "fleet_fraction", "fleet_patience", "fleet_close", "evaporation",
        ):  # fmt: skip
            v = getattr(self, name)
            if not (math.isfinite(v) and 0 <= v <= 1):
                raise ValueError(f"{name} must lie in [0, 1], got {v}")
        for name in (
            "noise",
            "time_noise",
            "start_worse",
            "end_temperature_fraction",
            "pheromone_weight",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be >= 0, got {v}")
        if self.pheromone_weight >= 1:
            raise ValueError(f"pheromone_weight must be < 1, got {self.pheromone_weight}")
        for name in (
            "q_max", "fleet_q_max", "makespan_q_max", "fleet_far_failures", "chunk", "num_near",
        ):  # fmt: skip
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")


#: Under time terms alone, distance breaks ties at this weight per metre (normalised units).
DISTANCE_TIE = 1e-6


def objective_array(data: StopData, weights: Sequence[float]) -> tuple[np.ndarray, float]:
    """The kernels' objective ``obj`` of ``(distance, makespan, delivery, robots)`` weights.

    Returns ``(obj, scale)``: ``obj = (w_dist, w_mk, w_del, fixed)`` divided
    by ``scale`` (the distance weight, else the first time weight), so that
    the distance objective prices in metres as before; ``fixed`` is the cost
    per robot used. (A share of every route's finish beside the makespan, as
    a surrogate for moves that leave the largest finish as it is, found
    fewer optima on 30 small instances with brute-force optima: with the
    insertion noise at 0.3, 24 and 22 of 30 at shares 0.1 and 0.5 per
    robot, against 27 without.) Without a distance weight,
    distance breaks ties (:data:`DISTANCE_TIE`). Weights all 0 but robots:
    distance (the fleet stage handles the robots).

    Raises
    ------
    ValueError
        For a negative or non-finite weight.
    """
    w = [float(x) for x in weights]
    if len(w) != 4 or not all(math.isfinite(x) and x >= 0 for x in w):
        raise ValueError(f"objective weights must be 4 numbers >= 0, got {weights}")
    wd, wmk, wdel, wr = w
    if wd == wmk == wdel == 0.0:
        wd = 1.0
    scale = wd if wd > 0 else (wmk if wmk > 0 else wdel)
    obj = np.array([wd / scale, wmk / scale, wdel / scale, wr / scale])
    if wd == 0.0:
        obj[_W_DIST] = DISTANCE_TIE
    return obj, scale


def related(data: StopData, max_near: int = 200) -> np.ndarray:
    """``near[a]``: the other tasks by relatedness to task ``a`` (Shaw), most related first.

    Relatedness mixes the distance between the pickups and between the
    drop-offs (between each drop-off and the other's pickup where no pickup
    reaches another: capacity-1 stops), the gap between their windows and
    between their demands, each normalised (weights 9, 3, 2 as in Ropke & Pisinger 2006).
    """
    m = data.num_tasks
    if m <= 1:
        return np.full((max(m, 1), 1), -1, np.int64)
    D = data.dist
    P = np.arange(m)
    dd = D[np.ix_(P, P)] + D[np.ix_(P + m, P + m)]
    if not np.isfinite(dd[~np.eye(m, dtype=np.bool_)]).any():
        # capacity-1 stops (:func:`mrta.costs.capacity_one_stops`) drive no pickup -> pickup
        # leg: tasks are near when one's drop-off is near the other's pickup
        X = D[np.ix_(P + m, P)]
        dd = X + X.T
    finite = np.isfinite(dd)
    dd = np.where(finite, dd, dd[finite].max() if finite.any() else 1.0)
    dd = dd / max(float(dd.max()), 1e-12)
    mid_p = _window_mid(data.earliest[:m], data.latest[:m])
    mid_d = _window_mid(data.earliest[m : 2 * m], data.latest[m : 2 * m])
    tt = np.abs(mid_p[:, None] - mid_p[None, :]) + np.abs(mid_d[:, None] - mid_d[None, :])
    tt = tt / max(float(tt.max()), 1e-12)
    dem = data.demand[:m]
    qq = np.abs(dem[:, None] - dem[None, :])
    qq = qq / max(float(qq.max()), 1e-12)
    rel = 9 * dd + 3 * tt + 2 * qq
    np.fill_diagonal(rel, np.inf)
    k = min(m - 1, max_near)
    near = np.argsort(rel, axis=1, kind="stable")[:, :k]
    return np.ascontiguousarray(near, dtype=np.int64)


def _window_mid(e: np.ndarray, lt: np.ndarray) -> np.ndarray:
    finite_l = np.where(np.isfinite(lt), lt, e)
    return np.asarray(0.5 * (e + finite_l))


class Engine:
    """The ALNS engine on one :class:`StopData`, with its generator and pheromone.

    Parameters
    ----------
    data
        The problem.
    seed
        Seed of the engine's generator.
    params
        ALNS knobs.
    fixed_cost
        Cost of each robot used, in distance units (a weighted ``robots`` term).
    weights
        The objective, ``(distance, makespan, delivery, robots)`` weights
        (see :func:`objective_array`); default distance plus ``fixed_cost``
        per robot.
    """

    def __init__(
        self,
        data: StopData,
        seed: int,
        params: EngineParams | None = None,
        fixed_cost: float = 0.0,
        weights: Sequence[float] | None = None,
    ) -> None:
        self.data = data
        self.params = EngineParams() if params is None else params
        self.rng = rng_state(seed)
        n, m = data.num_robots, data.num_tasks
        self.m, self.n = m, n
        self.width = 2 * m + 2
        self.inv_speed = np.ascontiguousarray(1.0 / data.speed)
        D = data.dist
        finite = D[np.isfinite(D)]
        self.max_dist = float(finite.max()) if finite.size else 1.0
        if weights is None:
            weights = (1.0, 0.0, 0.0, float(fixed_cost))
        self.obj, self.scale = objective_array(data, weights)
        self.fixed = float(self.obj[_W_FIXED])
        # the settings a makespan term changes (the one place): one route decides its value,
        # so the ALNS ruins little and often, and often there
        makespan = bool(self.obj[_W_MK] > 0)
        #: True when the removal of the latest route's requests runs (a makespan term).
        self.late_removal = makespan and self.params.late_removal
        #: Most requests one ruin removes (the share ``q_max_fraction`` of the tasks caps it too).
        self.ruin_cap = self.params.makespan_q_max if makespan else self.params.q_max
        #: A typical price of one request, in the objective's units (noise, penalties).
        self.cost_unit = self._cost_unit()
        self.near = related(data)
        self.arrays = (
            data.dist,
            data.earliest,
            data.latest,
            data.service,
            data.demand,
            self.inv_speed,
        )
        self.rest = (data.capacity, data.allowed, data.robot_class)
        # the colony's memory: stop -> stop and task -> robot, in [0, 1]
        self.tau_s = np.zeros((len(D), len(D)))
        self.tau_a = np.zeros((n, max(m, 1)))
        self.W = np.array(D, dtype=np.float64)

    def _cost_unit(self) -> float:
        """The objective's price of a longest leg: distance, and time for the time terms."""
        o, d = self.obj, self.data
        service = float(d.service.max(initial=0.0))
        leg_time = self.max_dist * float(self.inv_speed.max()) + 2.0 * service
        return float(o[_W_DIST] * self.max_dist + (o[_W_MK] + o[_W_DEL]) * leg_time) or 1.0

    @property
    def is_timed(self) -> bool:
        """True when the objective has a makespan or delivery term."""
        return bool(self.obj[_W_MK] > 0 or self.obj[_W_DEL] > 0)

    def value(self, state: State) -> float:
        """The objective's value of ``state``, in the engine's units (:func:`objective_array`)."""
        return float(_value(state[1], state[2], self.obj))

    def cost(self, state: State) -> float:
        """:meth:`value` without the fixed cost of the robots, in the objective's own units."""
        return (self.value(state) - self.fixed * self.num_used(state)) * self.scale

    # -- states
    def empty_state(self) -> State:
        """``(seq, nlen, F, B)`` of the plan with every route empty."""
        return self.state_from_routes([[] for _ in range(self.n)])

    def state_from_routes(self, routes: Sequence[Sequence[int]]) -> State:
        """The state of ``routes`` (stops per robot)."""
        n, m = self.n, self.m
        seq = np.zeros((n, self.width), np.int64)
        nlen = np.zeros(n, np.int64)
        # the schedule fields of the prefixes serve the time terms only
        F = np.zeros((n, self.width, SEG if self.is_timed else BSEG))
        B = np.zeros((n, self.width, BSEG))
        route_of = np.full(2 * m, -1, np.int64)
        pos_of = np.zeros(2 * m, np.int64)
        for r in range(n):
            stops = routes[r] if r < len(routes) else []
            k = len(stops)
            seq[r, 0] = 2 * m + r
            seq[r, 1 : k + 1] = stops
            seq[r, k + 1] = 2 * m + n + r
            nlen[r] = k
            _update_route(r, seq, nlen, F, B, route_of, pos_of, *self.arrays, self.obj)
        return seq, nlen, F, B

    def routes_of(self, state: State) -> list[list[int]]:
        """Stops per robot of ``state``."""
        seq, nlen, _, _ = state
        return [[int(x) for x in seq[r, 1 : nlen[r] + 1]] for r in range(self.n)]

    def is_feasible(self, state: State) -> bool:
        """True if every route keeps its windows, its shift and its capacity."""
        _, nlen, F, _ = state
        for r in range(self.n):
            seg = F[r, nlen[r] + 1]
            if seg[_TW] > EPS or seg[_PEAK] > self.data.capacity[r] + EPS:
                return False
        return True

    def distance(self, state: State) -> float:
        """Total distance of ``state``."""
        return float(_total_distance(state[1], state[2]))

    def num_used(self, state: State) -> int:
        """Robots used by ``state``."""
        return int(_num_used(state[1]))

    def _index(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        route_of = np.full(2 * self.m, -1, np.int64)
        pos_of = np.zeros(2 * self.m, np.int64)
        _reindex(self.m, state[0], state[1], route_of, pos_of)
        return route_of, pos_of

    def insert_all(
        self,
        state: State,
        tasks: Sequence[int],
        k_regret: int = 1,
        max_routes: int | None = None,
        batch: int | None = None,
    ) -> list[int]:
        """Insert ``tasks`` into ``state`` by regret-k insertion (1: cheapest); those left over.

        With ``batch``, ``batch`` requests at a time, the hardest first (the
        longest pickup leg from the nearest start plus the loaded leg): each
        step of regret insertion prices every request left against the route
        that changed, so one batch of all ``m`` costs ``O(m^2)`` route scans
        and batches of ``b`` cost ``O(m b)``.
        """
        todo = [int(j) for j in tasks]
        if batch is not None and len(todo) > batch:
            D, m, n = self.data.dist, self.m, self.n
            starts = D[2 * m : 2 * m + n][:, todo].min(axis=0)
            hard = starts + D[todo, [m + j for j in todo]]
            todo = [todo[k] for k in np.argsort(-hard, kind="stable")]
        size = len(todo) if batch is None else max(1, batch)
        seq, nlen, F, B = state
        route_of, pos_of = self._index(state)
        bank = np.zeros(max(self.m, 1), np.int64)
        changed = np.zeros(self.n, np.bool_)
        left_over: list[int] = []
        for k in range(0, len(todo), max(size, 1)):
            part = todo[k : k + size]
            bank[: len(part)] = part
            left = _recreate(
                bank, len(part), k_regret, 0.0, self.rng,
                self.n if max_routes is None else max_routes, self.m, seq, nlen, F, B,
                route_of, pos_of, *self.arrays, *self.rest, changed, self.data.dist, self.obj,
                self.tau_a, 0.0, np.zeros(max(self.m, 1)),
            )  # fmt: skip
            left_over += [int(x) for x in bank[:left]]
        return left_over

    def local_search(
        self, state: State, max_routes: int | None = None, max_passes: int = POLISH_PASSES
    ) -> float:
        """Polish ``state`` in place (the moves of :func:`_local_search`); value saved.

        At most ``max_passes`` passes (the default: until no move improves).
        """
        seq, nlen, F, B = state
        route_of, pos_of = self._index(state)
        changed = np.zeros(self.n, np.bool_)
        return float(
            _local_search(
                self.rng, self.n if max_routes is None else max_routes, self.near,
                self.params.num_near, self.m, seq, nlen, F, B, route_of, pos_of, *self.arrays,
                *self.rest, changed, self.obj, int(max_passes),
            )
        )  # fmt: skip

    def deposit(self, state: State) -> None:
        """Evaporate the pheromone, then lay some on the arcs and assignments of ``state``."""
        rho = self.params.evaporation
        self.tau_s *= 1.0 - rho
        self.tau_a *= 1.0 - rho
        seq, nlen, _, _ = state
        for r in range(self.n):
            k = int(nlen[r])
            if k == 0:
                continue
            row = seq[r, : k + 2]
            self.tau_s[row[:-1], row[1:]] += rho
            tasks = row[1:-1][row[1:-1] < self.m]
            self.tau_a[r, tasks] += rho
        np.multiply(self.data.dist, 1.0 - self.params.pheromone_weight * self.tau_s, out=self.W)

    def _passes(self, polish: int | None) -> int:
        """Local-search passes on each new best plan: ``polish``, or the parameters' default."""
        if polish is not None:
            return polish
        return POLISH_PASSES if self.params.polish else 0

    def alns(
        self,
        state: State,
        bank: Sequence[int],
        seconds: float,
        max_routes: int,
        *,
        stop_when_empty: bool = False,
        patience: float = math.inf,
        max_iterations: int | None = None,
        should_stop: Callable[[], bool] | None = None,
        on_best: Callable[[State, list[int]], None] | None = None,
        q_max: int | None = None,
        polish: int | None = None,
        first_chunk: int | None = None,
        route_removal: bool = True,
    ) -> tuple[State, list[int], int]:
        """ALNS from ``state`` (``bank`` unplaced) for ``seconds``: ``(best, bank, iterations)``.

        With ``stop_when_empty`` it returns as soon as a plan with an empty
        bank is found (the fleet stage), or when the bank has not shrunk for
        ``patience`` seconds. ``q_max``: most requests removed per iteration
        (default :attr:`ruin_cap`: ``params.q_max``, or ``params.makespan_q_max`` under a
        makespan term); ``polish``: most passes of the local search
        on each new best plan (0: none; default :data:`POLISH_PASSES` if
        ``params.polish``); ``first_chunk``: iterations before the
        first look at the clock (default ``params.chunk``; later chunks follow
        the measured rate, each at most twice the one before);
        ``route_removal``: whether the removal of a whole route is one of the
        operators.
        """
        p = self.params
        m = self.m
        cur: State = tuple(a.copy() for a in state)  # type: ignore[assignment]
        best: State = tuple(a.copy() for a in state)  # type: ignore[assignment]
        cur_bank = np.zeros(max(m, 1), np.int64)
        cur_bank[: len(bank)] = bank
        best_bank = cur_bank.copy()
        cur_nbank = np.array([len(bank)], np.int64)
        best_nbank = cur_nbank.copy()
        unit = self.cost_unit
        # a banked request costs more than any insertion (a time term: one that delays all)
        spread = 1.0 if not self.obj[_W_DEL] > 0 else float(max(m, 1))
        penalty = 20.0 * unit * spread + self.fixed + 1.0
        dist0 = float(_value(state[1], state[2], self.obj))
        best_value = np.array(
            [float(_value(state[1], state[2], self.obj)) + penalty * len(bank),
             self.distance(state)]
        )  # fmt: skip
        scale = dist0 if dist0 > 0 else unit * max(1, len(bank))
        temperature = -p.start_worse * scale / math.log(0.5)
        end_t = temperature * p.end_temperature_fraction
        weights = np.ones(NUM_REMOVALS + NUM_INSERTIONS)
        if not self.late_removal:
            weights[4] = 0.0
        if not p.colony:
            weights[-1] = 0.0
        if not route_removal:
            weights[3] = 0.0  # the whole-route removal
        bank_w = np.zeros(max(m, 1))  # ejection counts, per call
        q_top = self.ruin_cap if q_max is None else q_max
        q_max = max(1, min(q_top, max(4, int(p.q_max_fraction * m)), m))
        q_min = min(4, q_max)
        start = time.perf_counter()
        iterations = 0
        rate = 0.0  # iterations per second, learnt from the chunks; cooling follows the clock
        last_chunk = 0
        fewest, since = int(best_nbank[0]), start
        while True:
            now = time.perf_counter()
            elapsed = now - start
            if elapsed >= seconds or (max_iterations is not None and iterations >= max_iterations):
                break
            if best_nbank[0] < fewest:
                fewest, since = int(best_nbank[0]), now
            elif stop_when_empty and now - since > patience:
                break
            if (should_stop is not None and should_stop()) or (
                stop_when_empty and best_nbank[0] == 0
            ):
                break
            n_it = p.chunk if max_iterations is None else min(p.chunk, max_iterations - iterations)
            if first_chunk is not None:  # grow from first_chunk: slow iterations vary
                n_it = min(n_it, first_chunk if rate == 0 else 2 * last_chunk)
            if rate > 0 and max_iterations is None:
                # no chunk runs far past the clock: at most what fits in half the time left
                # and in CHUNK_S (iterations vary: on long routes one may take 0.3 s)
                fits = rate * min(CHUNK_S, 0.5 * (seconds - elapsed))
                n_it = max(1, min(n_it, int(fits)))
            if max_iterations is not None:
                left_its = float(max_iterations - iterations)
            else:
                left_its = max(1.0, rate * (seconds - elapsed)) if rate > 0 else 0.0
            factor = 1.0
            if left_its > 0 and temperature > end_t:
                factor = (end_t / temperature) ** (1.0 / left_its)
            before, before_d = float(best_value[0]), float(best_value[1])
            t_chunk = time.perf_counter()
            temperature = _alns(
                n_it, temperature, factor, penalty, q_min, q_max,
                (p.time_noise if self.is_timed else p.noise) * unit,
                max_routes, weights, self.rng, m, cur, cur_bank, cur_nbank, best,
                best_bank, best_nbank, best_value, *self.arrays, *self.rest, self.near,
                p.num_near, int(self._passes(polish)), self.obj, self.W, self.tau_a,
                p.pheromone_weight if p.colony else 0.0, bank_w,
            )  # fmt: skip
            iterations += n_it
            last_chunk = n_it
            spent = time.perf_counter() - t_chunk
            if spent > 0:
                rate = n_it / spent
            improved = best_value[0] < before - 1e-9 or (
                best_value[0] <= before + 1e-9 and best_value[1] < before_d - 1e-9
            )
            if p.colony and best_nbank[0] == 0:
                self.deposit(best)
            if improved and on_best is not None:
                on_best(best, [int(x) for x in best_bank[: best_nbank[0]]])
        return best, [int(x) for x in best_bank[: best_nbank[0]]], iterations


def search(
    data: StopData,
    seconds: float,
    seed: int = 0,
    *,
    minimise_robots: bool = True,
    fixed_cost: float = 0.0,
    weights: Sequence[float] | None = None,
    params: EngineParams | None = None,
    initial: Sequence[Sequence[int]] | None = None,
    max_iterations: int | None = None,
    should_stop: Callable[[], bool] | None = None,
    on_best: Callable[[int, float], None] | None = None,
) -> EngineResult:
    """Solve ``data``: fewest robots first (if asked), then least cost, for ``seconds``.

    Parameters
    ----------
    data
        The problem.
    seconds
        Wall-clock seconds for the whole search.
    seed
        Seed of the search.
    minimise_robots
        Spend a share of the time removing robots (the lexicographic
        ``robots`` objective): each success is a plan with one robot fewer.
    fixed_cost
        Cost of each robot used, added to the distance (a weighted ``robots`` term).
    weights
        The objective as ``(distance, makespan, delivery, robots)`` weights
        (replaces ``fixed_cost``; see :func:`objective_array`).
    params
        ALNS knobs.
    initial
        Stops per robot of a plan to start from (its tasks kept if feasible).
    max_iterations
        Cap on ALNS iterations per stage (for tests; ``None``: the clock decides).
    should_stop
        Polled between chunks; True ends the search with its best plan.
    on_best
        Called as ``on_best(robots, cost)`` when the best complete plan improves
        (``cost``: :meth:`Engine.cost`, the distance for the distance objective).

    Examples
    --------
    >>> data = StopData.from_points([[0, 0]], [[1, 0], [2, 0]], [[1, 1], [2, 1]],
    ...                             capacity=[2.0])
    >>> res = search(data, 1.0, seed=0, max_iterations=20)
    >>> res.num_robots, res.unassigned, round(res.distance, 3)
    (1, [], 4.0)
    """
    start = time.perf_counter()
    eng = Engine(data, seed, params, fixed_cost, weights)
    p = eng.params
    m, n = data.num_tasks, data.num_robots
    history: list[tuple[float, int, float]] = []

    def left() -> float:
        return max(0.0, seconds - (time.perf_counter() - start))

    def note(state: State, bank: list[int]) -> None:
        if bank:
            return
        used, dist = eng.num_used(state), eng.distance(state)
        if history and history[-1][1:] == (used, dist):
            return
        history.append((time.perf_counter() - start, used, dist))
        if on_best is not None:
            on_best(used, eng.cost(state))

    batch = insert_batch(m)
    if initial is not None:
        state = eng.state_from_routes(initial)
        if not eng.is_feasible(state):
            state = eng.empty_state()
        placed = {x for r in eng.routes_of(state) for x in r if x < m}
        todo = [j for j in range(m) if j not in placed]
        bank = eng.insert_all(state, todo, k_regret=2, batch=batch)
    else:
        # open robots one at a time: a compact first plan for the fleet stage
        state = eng.empty_state()
        max_r = min(n, _fleet_lower_bound(data)) if minimise_robots else n
        bank = eng.insert_all(state, list(range(m)), k_regret=2, max_routes=max_r, batch=batch)
        while bank and max_r < n:
            # open about half the routes that the requests left over would fill at the
            # current tasks per route (one at a time near the end)
            num_placed = m - len(bank)
            est = math.ceil(len(bank) * max_r / num_placed) if num_placed > 0 else len(bank)
            max_r = min(n, max_r + max(1, est // 2))
            bank = eng.insert_all(state, bank, k_regret=2, max_routes=max_r, batch=batch)
    # Long routes make every step dear (a local-search pass scans every route for every
    # request): on them, or when the construction took a visible share of the time, the
    # ALNS reads the clock after its first iteration; on long routes one local-search pass
    # is timed, new best plans get only the passes that fit in a small share of the time,
    # and ruins are small and never a whole route.
    stops_per_route = 2 * (m - len(bank)) / max(1, eng.num_used(state))
    long_routes = stops_per_route > LONG_ROUTE_STOPS
    large = long_routes or time.perf_counter() - start > LARGE_SHARE * seconds
    polish: int | None = None
    first_chunk = 1 if large else None
    pass_s = 0.0
    if long_routes and left() > 0:
        t_pass = time.perf_counter()
        eng.local_search(state, eng.num_used(state) if minimise_robots else n, max_passes=1)
        pass_s = time.perf_counter() - t_pass
        fit = int(POLISH_SHARE * seconds / max(pass_s, 1e-9))
        polish = min(POLISH_PASSES, fit) if p.polish else 0
    q_large = LARGE_Q_MAX if long_routes else None
    total_its = 0
    if bank:  # the construction left requests over: let the search place them
        state, bank, its = eng.alns(
            state, bank, left() * 0.5, n, stop_when_empty=True,
            max_iterations=max_iterations, should_stop=should_stop, q_max=q_large,
            polish=polish, first_chunk=first_chunk, route_removal=not long_routes,
        )  # fmt: skip
        total_its += its
    note(state, bank)
    best_state, best_bank = state, bank
    attempts: list[tuple[float, int, int, int]] = []
    fleet_seconds = 0.0
    if minimise_robots and not bank:
        # Two stages as in Ropke & Pisinger (2006) and Nagata & Braysy (2009): remove
        # robots, then shorten routes. Each attempt empties a short route and searches
        # until its bank of requests is empty. The stage ends at its share of the time
        # or after fleet_far_failures attempts at one fleet size that never came close
        # (their bank stayed large: the fleet will hardly shrink), so that the time it
        # would spend failing goes to the distance. Attempts that came close (a request
        # or two left over) go on: at 30 s, smaller fleets came after those, never
        # after the others.
        fleet_end = start + p.fleet_fraction * seconds
        lower = _fleet_lower_bound(data)
        failures = 0  # attempts at the current fleet size that gave up
        far = 0  # those of them that never came close
        while True:
            used = eng.num_used(best_state)
            span = fleet_end - time.perf_counter()
            if used <= lower or span <= 0 or (should_stop is not None and should_stop()):
                break
            if far >= p.fleet_far_failures:
                break
            if max_iterations is not None and failures >= 1:
                break  # an iteration-capped run (tests) tries each fleet size once
            routes = eng.routes_of(best_state)
            # empty a short route (the shortest first, after a failure the next one up);
            # its requests go to the bank
            by_size = sorted((k for k in range(n) if routes[k]), key=lambda k: len(routes[k]))
            r = by_size[failures % min(len(by_size), 3)]
            removed = [x for x in routes[r] if x < m]
            routes[r] = []
            found, fbank, its = eng.alns(
                eng.state_from_routes(routes), removed, span, used - 1, stop_when_empty=True,
                patience=p.fleet_patience * seconds, max_iterations=max_iterations,
                should_stop=should_stop, q_max=min(p.fleet_q_max, q_large or p.fleet_q_max),
                polish=polish, first_chunk=first_chunk, route_removal=not long_routes,
            )  # fmt: skip
            total_its += its
            # the best plan of an attempt has its fewest banked requests
            attempts.append((time.perf_counter() - start, used - 1, len(removed), len(fbank)))
            if fbank:
                failures += 1
                if len(fbank) > max(2.0, p.fleet_close * len(removed)):
                    far += 1
                continue
            failures = far = 0
            best_state, best_bank = found, fbank
            note(best_state, best_bank)
        fleet_seconds = time.perf_counter() - start
    if not best_bank and left() > 0 and not (should_stop is not None and should_stop()):
        cap_routes = eng.num_used(best_state) if minimise_robots else n
        if not long_routes:
            eng.local_search(best_state, cap_routes)
        else:  # pass by pass while the time allows one more
            while left() > 2.0 * pass_s:
                if eng.local_search(best_state, cap_routes, max_passes=1) <= 1e-9:
                    break
        final, fbank, its = eng.alns(
            best_state, [], left(), cap_routes, max_iterations=max_iterations,
            should_stop=should_stop, on_best=note, q_max=q_large, polish=polish,
            first_chunk=first_chunk, route_removal=not long_routes,
        )  # fmt: skip
        total_its += its
        if not fbank and eng.value(final) <= eng.value(best_state):
            best_state = final
        note(best_state, best_bank)
    return EngineResult(
        routes=eng.routes_of(best_state),
        distance=eng.distance(best_state),
        num_robots=eng.num_used(best_state),
        unassigned=sorted(best_bank),
        num_iterations=total_its,
        history=history,
        fleet_attempts=attempts,
        fleet_seconds=fleet_seconds,
    )


def _fleet_lower_bound(data: StopData) -> int:
    """Robots needed at least: 1 if there is any task.

    The total demand over the capacity is no bound here: a drop-off frees its
    load, so one robot may carry far more than its capacity over its route
    (a bound from it stopped the fleet stage above the fewest robots).
    """
    return 1 if data.num_tasks > 0 else 0


# -- the solvers' entry: cost matrices and the evaluator -> the engine -------------

#: Objective terms the engine optimises on the full model (weighted sums of them too).
FULL_OBJECTIVES = frozenset({"distance", "makespan", "delivery", "robots"})


def stop_data(evaluator: CostEvaluator) -> StopData:
    """The engine's arrays of the full model held by ``evaluator`` (and its ``costs.D``).

    Windows of the robots' starts and ends are ``[depart, shift end]`` (the
    robot leaves at the later of its ``ready`` and its shift's start and must
    be at its end by the shift's end); an open route's end is 0 away from
    every stop, so it only bounds the last service.

    A capacity-1 problem without ``D`` (today's model, on any metric) gets
    the one built from ``S``, ``T``, ``L`` by
    :func:`mrta.costs.capacity_one_stops`.
    """
    c = evaluator.costs
    D = evaluator.stop_matrix
    n, m = c.num_robots, c.num_tasks
    big_n = 2 * m + 2 * n
    earliest = np.zeros(big_n)
    latest = np.full(big_n, np.inf)
    service = np.zeros(big_n)
    demand = np.zeros(big_n)
    pw, dw = np.asarray(evaluator.pickup_window), np.asarray(evaluator.dropoff_window)
    earliest[:m], latest[:m] = pw[:, 0], pw[:, 1]
    earliest[m : 2 * m], latest[m : 2 * m] = dw[:, 0], dw[:, 1]
    service[:m], service[m : 2 * m] = evaluator.pickup_service, evaluator.dropoff_service
    demand[:m], demand[m : 2 * m] = evaluator.demand, -np.asarray(evaluator.demand)
    shift = np.asarray(evaluator.shift)
    for off in (2 * m, 2 * m + n):
        earliest[off : off + n] = evaluator.depart
        latest[off : off + n] = shift[:, 1]
    return StopData(
        np.asarray(D, np.float64),
        earliest,
        latest,
        service,
        demand,
        np.asarray(evaluator.capacity, np.float64),
        np.asarray(evaluator.speed, np.float64),
        np.asarray(evaluator.allowed, np.bool_),
    )


def uses_engine(evaluator: CostEvaluator) -> bool:
    """True when a plan must be searched over stops: the full model, or the ``robots`` term.

    Raises
    ------
    InputError
        For the ``robots`` term without the stop matrix ``D``.
    """
    if getattr(evaluator, "full", False):
        return True
    return "robots" in evaluator.objective.components


def usable_stops(
    initial: list[list[int]] | None, evaluator: CostEvaluator
) -> list[list[int]] | None:
    """Stops of a warm start given as task routes (each drop-off after its pickup), or None."""
    if initial is None:
        return None
    n, m = evaluator.costs.num_robots, evaluator.costs.num_tasks
    if len(initial) != n or sorted(int(j) for r in initial for j in r) != list(range(m)):
        return None
    return [[x for j in r for x in (int(j), m + int(j))] for r in initial]


def check_full_objective(solver_name: str, evaluator: CostEvaluator) -> None:
    """Raise ``InputError`` if the full model is asked to optimise a term the engine lacks.

    The engine optimises every term and weighted sums of them; lexicographic
    levels as ``robots`` (optional, first), then one term, then ``distance``
    (the tie-break it always applies).
    """
    obj = evaluator.objective
    extra = sorted(obj.components - FULL_OBJECTIVES)
    if extra:
        raise InputError(
            f"solver {solver_name!r} optimises {', '.join(sorted(FULL_OBJECTIVES))} on the "
            f"full model (loads, windows, ends), not {', '.join(extra)}"
        )
    levels = list(getattr(obj, "levels", ()))
    rest = levels[1:] if levels and levels[0] == "robots" else levels
    if any(name != "distance" for name in rest[1:]):
        raise InputError(
            f"solver {solver_name!r} ranks levels as robots (optional, first), then one of "
            f"distance, makespan, delivery, then distance; not {','.join(levels)}"
        )


def objective_weights(evaluator: CostEvaluator) -> tuple[bool, tuple[float, float, float, float]]:
    """``(robots first, (distance, makespan, delivery, robots) weights)`` for the engine.

    A lexicographic objective that puts ``robots`` first removes robots
    (the fleet stage) before it optimises its next level; a weighted
    ``robots`` term is a fixed cost per robot used; ``robots`` alone is
    robots first, then distance.
    """
    obj = evaluator.objective
    levels = tuple(getattr(obj, "levels", ()))
    if levels:
        first_robots = levels[0] == "robots"
        rest = levels[1:] if first_robots else levels
        term = rest[0] if rest else "distance"
        w = {"distance": 0.0, "makespan": 0.0, "delivery": 0.0, term: 1.0}
        return first_robots, (w["distance"], w["makespan"], w["delivery"], 0.0)
    wd, wmk, wdel = (obj.weight(t) for t in ("distance", "makespan", "delivery"))
    if wd == wmk == wdel == 0.0:  # robots alone
        return True, (1.0, 0.0, 0.0, 0.0)
    return False, (wd, wmk, wdel, obj.weight("robots"))


def solve_full(
    solver_name: str,
    evaluator: CostEvaluator,
    seed: int,
    budget: Budget,
    *,
    params: EngineParams | None = None,
    max_iterations: int | None = None,
    initial: list[list[int]] | None = None,
) -> SolverOutput:
    """Run :func:`search` on the full model of ``evaluator`` within ``budget``.

    The objective reaches the engine by :func:`objective_weights`.

    Raises
    ------
    InputError
        For an objective the engine does not optimise.
    NoSolutionError
        If some task fits no robot (windows, capacity, shift or skills).
    """
    check_full_objective(solver_name, evaluator)
    minimise_robots, weights = objective_weights(evaluator)
    lexicographic = bool(getattr(evaluator.objective, "levels", ()))
    data = stop_data(evaluator)
    history: list[float] = []

    def on_best(robots: int, cost: float) -> None:
        value = float(robots) if minimise_robots and lexicographic else weights[3] * robots + cost
        history.append(value)
        budget.report(len(history), value)

    seconds = budget.remaining()
    res = search(
        data,
        seconds,
        seed,
        minimise_robots=minimise_robots,
        weights=weights,
        params=params,
        initial=initial,
        max_iterations=max_iterations if not math.isfinite(seconds) else None,
        should_stop=budget.exhausted,
        on_best=on_best,
    )
    if res.unassigned:
        ids = ", ".join(str(j) for j in res.unassigned[:5])
        more = f" and {len(res.unassigned) - 5} more" if len(res.unassigned) > 5 else ""
        raise NoSolutionError(
            f"{solver_name}: no feasible plan found; task index(es) {ids}{more} fit no robot "
            "(time windows, capacity, shift end or skills)"
        )
    stops = res.routes
    status = "interrupted" if budget.stop_requested else "feasible"
    return stops_output(
        evaluator, stops, num_iterations=res.num_iterations, history=history, status=status
    )


def stops_output(
    evaluator: CostEvaluator,
    stops: list[list[int]],
    num_iterations: int,
    history: list[float],
    status: str,
    note: str | None = None,
) -> SolverOutput:
    """A solver's output of the plan ``stops``: today's task routes when capacity is 1.

    A capacity-1 plan keeps today's format (task routes, each drop-off
    right after its pickup); the full model's lists its stops.
    """
    m = evaluator.costs.num_tasks
    routes = [[x for x in r if x < m] for r in stops]
    return SolverOutput(
        routes, float(evaluator.stop_value(stops)), num_iterations=num_iterations,
        history=history, status=status, stops=stops if evaluator.full else None, note=note,
    )  # fmt: skip


def _insertion_prices(weights: Sequence[float]) -> list[tuple[float, ...]]:
    """The prices :func:`insertion_plans` tries: ``weights``, then distance under time terms."""
    prices = [tuple(weights)]
    if weights[1] > 0 or weights[2] > 0:
        prices.append((1.0, 0.0, 0.0, weights[3]))
    return prices


def insertion_plans(
    data: StopData, weights: Sequence[float], regrets: Sequence[int] = (1,)
) -> Iterator[tuple[Engine, State]]:
    """Complete plans of regret-k insertion of every task, for each ``k`` of ``regrets``.

    Priced by ``weights`` first and then, under time terms, by distance: priced
    by time, the first insertions may use up the windows that others need
    (lr101 for delivery). Plans that leave a task over are skipped.
    """
    for w in _insertion_prices(weights):
        for k in regrets:
            eng = Engine(data, 0, weights=w)
            state = eng.empty_state()
            todo = list(range(data.num_tasks))
            if not eng.insert_all(state, todo, k_regret=k, batch=insert_batch(data.num_tasks)):
                yield eng, state


def greedy_full(evaluator: CostEvaluator) -> SolverOutput:
    """Cheapest feasible pair insertion on the full model (the ``greedy`` solver).

    Each step inserts the task whose cheapest feasible insertion (pickup and
    drop-off at their best positions in any route) adds the least to the
    objective (distance, the time terms, a fixed cost per robot). If a time
    objective's prices leave a task without a feasible place, the plan is
    built again priced by distance.

    Raises
    ------
    NoSolutionError
        If some task fits no robot.
    """
    check_full_objective("greedy", evaluator)
    data = stop_data(evaluator)
    _, weights = objective_weights(evaluator)
    plan = next(insertion_plans(data, weights), None)
    if plan is None:  # name the tasks that the last try left over
        eng = Engine(data, 0, weights=_insertion_prices(weights)[-1])
        todo = list(range(data.num_tasks))
        left = eng.insert_all(eng.empty_state(), todo, k_regret=1, batch=insert_batch(len(todo)))
        raise NoSolutionError(
            f"greedy: task index(es) {', '.join(map(str, left[:5]))} fit no robot after "
            "cheapest insertion (time windows, capacity, shift end or skills)"
        )
    eng, state = plan
    stops = eng.routes_of(state)
    m = data.num_tasks
    cost = float(evaluator.stop_value(stops))
    return SolverOutput(
        [[x for x in r if x < m] for r in stops], cost, num_iterations=1, history=[cost],
        stops=stops,
    )  # fmt: skip


_warmed_up = False


def _warm_up_data() -> StopData:
    """A tiny problem (two robots, one with an end, windows and loads) that runs every kernel."""
    return StopData.from_points(
        [[0.0, 0.0], [1.0, 1.0]],
        [[1.0, 0.0], [2.0, 0.0], [0.0, 2.0]],
        [[1.0, 1.0], [2.0, 1.0], [1.0, 2.0]],
        [(0.0, 0.0), None],
        capacity=[2.0, 2.0],
        pickup_window=[[0, 100], [0, 100], [0, 100]],
    )


def warm_up_construction() -> None:
    """Compile (or load) the construction's kernels (regret insertion): the first stage.

    :mod:`mrta.solvers.warm` records it apart, so that a solve whose time
    runs out on a cold cache can still build its plan by regret insertion.
    """
    eng = Engine(_warm_up_data(), 0)
    eng.insert_all(eng.empty_state(), [0, 1, 2], k_regret=1)


def warm_up_ruin() -> None:
    """Compile (or load) the removal operators' kernel: the construction child's second share.

    On a cold cache :mod:`mrta.solvers.warm`'s first child runs it after the
    construction, while the second compiles the local search; the search's
    own kernel, which calls both, comes last.
    """
    eng = Engine(_warm_up_data(), 0)
    seq, nlen, F, B = eng.state_from_routes([[0, 3, 1, 4], [2, 5]])
    route_of, pos_of = eng._index((seq, nlen, F, B))
    bank = np.zeros(eng.m, np.int64)
    changed = np.zeros(eng.n, np.bool_)
    _ruin(
        int(0), int(1), eng.rng, bank, int(0), eng.m, seq, nlen, F, B, route_of, pos_of,
        *eng.arrays, eng.near, changed, eng.obj,
    )  # fmt: skip


def warm_up_local_search() -> None:
    """Compile (or load) the local search's kernels first: one compiling child's share.

    :mod:`mrta.solvers.warm` runs this in a second process beside
    :func:`warm_up` on a cold cache, so that two cores compile the engine.
    """
    eng = Engine(_warm_up_data(), 0)
    eng.local_search(eng.state_from_routes([[0, 3, 1, 4], [2, 5]]))


def warm_up() -> float:
    """Load (or compile) every kernel of the engine once per process; seconds taken."""
    global _warmed_up
    if _warmed_up:
        return 0.0
    t0 = time.perf_counter()
    data = _warm_up_data()
    for colony in (False, True):
        # no clock (iterations only): with one, a slow compile used up the seconds before
        # the last stage, so its kernel (_alns) was compiled later, inside a real solve
        search(data, math.inf, 0, params=EngineParams(colony=colony, chunk=5), max_iterations=10)
    _warmed_up = True
    return time.perf_counter() - t0
