"""Cost matrices: the only thing a solver sees of a problem.

For robots ``i`` and tasks ``j, k``:

- ``S[i, j] = c(s_i, p_j)``: start of robot ``i`` to pickup of task ``j``;
- ``T[j, k] = c(d_j, p_k)``: drop-off of task ``j`` to pickup of task ``k``;
- ``L[j] = c(p_j, d_j)``: the loaded leg of task ``j`` (the same in every plan).

An infinite entry means the move is impossible (e.g. walled off on a map);
every solver must respect it.

The full pickup-and-delivery model (loads, windows, robot ends; see
:attr:`mrta.problem.Problem.is_classic`) lets a robot carry several items, so
a route is a sequence of *stops* and needs distances between any two of
them. ``D`` is one ``(2m + 2n)``-square matrix over the nodes

- ``j`` (``0 <= j < m``): pickup of task ``j`` (:func:`pickup_node`);
- ``m + j``: drop-off of task ``j`` (:func:`dropoff_node`);
- ``2m + i``: start of robot ``i`` (:func:`start_node`);
- ``2m + n + i``: end of robot ``i`` (:func:`end_node`); for a robot without
  an ``end`` (an open route) every entry of its column is 0.

It is built only for problems that are not classic (at 10 000 tasks it
would take 3.2 GB); ``S``, ``T`` and ``L`` are always there and agree with it.

Memory: ``T`` is the only matrix that grows with ``m**2``. It is stored in
float64 up to :data:`FLOAT32_ABOVE_TASKS` tasks and in float32 above (half
the memory: 400 MB instead of 800 MB at 10 000 tasks). A float32 entry is
within a relative 6e-8 of the float64 distance, and every sum over entries
(route costs, move deltas) is taken in float64, so a plan's distance moves
by a relative 1e-7 or less (measured in ``benchmarks/scale.py``). ``S`` and
``L`` stay float64. The matrices are built by a compiled kernel, without
``m x m`` temporaries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from mrta.errors import InputError
from mrta.problem import Problem

#: Matrices up to this many entries are computed and checked in numpy (their
#: float64 temporaries are small), larger ones by the compiled kernels.
NUMPY_MAX_ENTRIES = 1 << 20

#: Instances with more tasks than this get a float32 ``T`` (see the module docstring).
FLOAT32_ABOVE_TASKS = 1000


def _readonly(a: np.ndarray, allow_float32: bool = False) -> np.ndarray:
    keep = allow_float32 and a.dtype == np.float32
    a = np.ascontiguousarray(a, dtype=np.float32 if keep else np.float64)
    if a.flags.writeable:
        a.setflags(write=False)
    return a


@numba.njit(cache=True)
def _count_bad(a: np.ndarray) -> int:
    """Number of NaN or negative entries of the 2-D array ``a`` (one pass, no temporary)."""
    bad = 0
    for i in range(a.shape[0]):
        row = a[i]
        for j in range(row.shape[0]):
            x = row[j]
            if not x >= 0:  # NaN or negative
                bad += 1
    return bad


def _has_bad(a: np.ndarray) -> bool:
    """True if the 2-D array ``a`` holds a NaN or a negative entry."""
    if a.size <= NUMPY_MAX_ENTRIES:
        return bool(np.count_nonzero(~(a >= 0)))
    return bool(_count_bad(a))


@numba.njit(cache=True)
def _pairwise(
    ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray, out: np.ndarray
) -> None:
    """``out[i, j] = |a_i - b_j|`` (coordinates as 1-D arrays), in float64 then cast."""
    for i in range(ax.shape[0]):
        x = ax[i]
        y = ay[i]
        row = out[i]
        for j in range(bx.shape[0]):
            dx = x - bx[j]
            dy = y - by[j]
            row[j] = math.sqrt(dx * dx + dy * dy)


def pairwise_distances(a: np.ndarray, b: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """Straight-line distances between the rows of ``(k, 2)`` point arrays ``a`` and ``b``.

    Each entry is ``sqrt(dx * dx + dy * dy)`` in float64 (bit for bit what
    ``numpy.linalg.norm`` gives), stored as ``dtype``.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    out: np.ndarray = np.empty((len(a), len(b)), dtype=dtype)
    ax, ay, bx, by = (np.ascontiguousarray(p[:, k]) for p in (a, b) for k in (0, 1))
    if out.size <= NUMPY_MAX_ENTRIES:
        # no kernel to compile (a cold start's set-up); the same operations, so the same bits
        dx = ax[:, None] - bx[None, :]
        dy = ay[:, None] - by[None, :]
        out[:] = np.sqrt(dx * dx + dy * dy)
    else:  # no (k, k) float64 temporaries
        _pairwise(ax, ay, bx, by, out)
    return out


def matrix_dtype(num_tasks: int) -> type:
    """The dtype of ``T`` for an instance of ``num_tasks`` tasks."""
    return np.float32 if num_tasks > FLOAT32_ABOVE_TASKS else np.float64


@dataclass(frozen=True)
class CostMatrices:
    """Start, transition and task-length costs (metres) of one problem.

    Parameters
    ----------
    S
        ``(n, m)`` start-to-pickup costs.
    T
        ``(m, m)`` drop-off-to-pickup costs; the diagonal is never used.
        Kept as float32 when given so (large instances), else float64.
    L
        ``(m,)`` pickup-to-drop-off costs.
    metric
        Name of the metric that produced the matrices (``"euclidean"``, ...).
    D
        ``(2m + 2n, 2m + 2n)`` stop-to-stop costs (see the module docstring),
        or ``None`` (the classic model needs only ``S``, ``T``, ``L``).
    """

    S: np.ndarray
    T: np.ndarray
    L: np.ndarray
    metric: str = "euclidean"
    D: np.ndarray | None = None

    def __post_init__(self) -> None:
        S = _readonly(np.asarray(self.S))
        T = _readonly(np.asarray(self.T), allow_float32=True)
        L = _readonly(np.asarray(self.L))
        if S.ndim != 2 or S.shape[0] < 1:
            raise InputError(f"S must be an (n, m) matrix with n >= 1, got shape {S.shape}")
        m = S.shape[1]
        if T.shape != (m, m):
            raise InputError(f"T must have shape ({m}, {m}), got {T.shape}")
        if L.shape != (m,):
            raise InputError(f"L must have shape ({m},), got {L.shape}")
        for name, a in (("S", S), ("T", T), ("L", L)):
            if a.size and _has_bad(a.reshape(len(a), -1)):
                raise InputError(f"{name} must hold non-negative costs (inf allowed), not NaN")
        if not np.isfinite(L).all():
            j = int(np.flatnonzero(~np.isfinite(L))[0])
            raise InputError(
                f"L[{j}] is infinite: task {j}'s drop-off cannot be reached from its pickup"
            )
        object.__setattr__(self, "S", S)
        object.__setattr__(self, "T", T)
        object.__setattr__(self, "L", L)
        if self.D is not None:
            D = _readonly(np.asarray(self.D))
            size = 2 * m + 2 * S.shape[0]
            if D.shape != (size, size):
                raise InputError(f"D must have shape ({size}, {size}), got {D.shape}")
            if D.size and _has_bad(D):
                raise InputError("D must hold non-negative costs (inf allowed), not NaN")
            object.__setattr__(self, "D", D)

    @property
    def num_robots(self) -> int:
        """Number of robots ``n``."""
        return int(self.S.shape[0])

    @property
    def num_tasks(self) -> int:
        """Number of tasks ``m``."""
        return int(self.S.shape[1])

    def route_cost(self, robot: int, route: Sequence[int]) -> float:
        """Distance of one robot driving ``route`` (task indices), eq. (5)."""
        if len(route) == 0:
            return 0.0
        r = np.asarray(route, dtype=np.intp)
        legs = self.T[r[:-1], r[1:]].sum(dtype=np.float64)
        return float(self.S[robot, r[0]] + self.L[r].sum() + legs)

    def total_cost(self, routes: Sequence[Sequence[int]]) -> float:
        """Total distance of a plan given as one index route per robot, eq. (4)."""
        return float(sum(self.route_cost(i, route) for i, route in enumerate(routes)))


def check_stop_memory(num_robots: int, num_tasks: int) -> None:
    """Refuse a stop matrix ``D`` (and a copy of it) that would not fit in memory."""
    from mrta.limits import check_memory

    size = 2 * (num_tasks + num_robots)
    check_memory(
        2 * 8.0 * size * size,
        f"the stop matrix of {num_tasks} tasks x {num_robots} robots (the full model: every "
        "pickup, drop-off, start and end to every other)",
        "split the instance into smaller ones",
    )


def pickup_node(j: int) -> int:
    """Node of task ``j``'s pickup in ``D``."""
    return j


def dropoff_node(j: int, num_tasks: int) -> int:
    """Node of task ``j``'s drop-off in ``D``."""
    return num_tasks + j


def start_node(i: int, num_tasks: int) -> int:
    """Node of robot ``i``'s start in ``D``."""
    return 2 * num_tasks + i


def end_node(i: int, num_tasks: int, num_robots: int) -> int:
    """Node of robot ``i``'s end in ``D`` (a column of zeros on an open route)."""
    return 2 * num_tasks + num_robots + i


def stop_points(problem: Problem) -> np.ndarray:
    """``(2m + 2n, 2)`` points of the nodes of ``D``; an open route's end repeats its start."""
    ends = np.array(
        [r.start if r.end is None else r.end for r in problem.robots], dtype=float
    ).reshape(-1, 2)
    return np.vstack([problem.pickups(), problem.dropoffs(), problem.starts(), ends])


def open_ends(problem: Problem, D: np.ndarray) -> np.ndarray:
    """``D`` with the end column (and row) of every robot without an ``end`` set to 0."""
    m, n = problem.num_tasks, problem.num_robots
    for i, r in enumerate(problem.robots):
        if r.end is None:
            k = end_node(i, m, n)
            D[:, k] = 0.0
            D[k, :] = 0.0
    return D


def capacity_one_stops(costs: CostMatrices) -> np.ndarray:
    """The stop matrix ``D`` of a capacity-1 problem with open routes, from ``S``, ``T``, ``L``.

    With one item on board at a time a route only ever drives start ->
    pickup (``S``), pickup -> its own drop-off (``L``), drop-off -> pickup
    (``T``) and ends anywhere (0 to its open end); every other leg (pickup ->
    pickup, drop-off -> drop-off, pickup -> another task's drop-off) would
    carry two items and is infinite here. So the route-search engine can
    search a classic problem on any metric (maps included) without a second
    distance computation; the engine's moves never drive an infinite leg.

    Raises
    ------
    InputError
        If the matrix would not fit in memory (:func:`check_stop_memory`).

    Examples
    --------
    >>> c = CostMatrices(np.array([[5.0]]), np.array([[0.0]]), np.array([4.0]))
    >>> capacity_one_stops(c)[[2, 0, 1], [0, 1, 3]].tolist()
    [5.0, 4.0, 0.0]
    """
    n, m = costs.num_robots, costs.num_tasks
    check_stop_memory(n, m)
    D = np.full((2 * m + 2 * n, 2 * m + 2 * n), np.inf)
    D[2 * m : 2 * m + n, :m] = costs.S
    D[np.arange(m), m + np.arange(m)] = costs.L
    D[m : 2 * m, :m] = costs.T
    np.fill_diagonal(D[m : 2 * m, :m], np.inf)
    D[:, 2 * m + n :] = 0.0  # any stop (or an idle robot's start) may end an open route
    return D


def euclidean_costs(
    problem: Problem, dtype: type | None = None, *, stops: bool | None = None
) -> CostMatrices:
    """Straight-line cost matrices of ``problem``.

    ``dtype`` of ``T``: float64 up to :data:`FLOAT32_ABOVE_TASKS` tasks,
    float32 above, unless given. ``stops``: build ``D`` too (default: when
    the problem is not classic).

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (3, 4), (3, 0))])
    >>> c = euclidean_costs(p)
    >>> float(c.S[0, 0]), float(c.L[0])
    (5.0, 4.0)
    """
    s, p, d = problem.starts(), problem.pickups(), problem.dropoffs()
    S = pairwise_distances(s, p)
    T = pairwise_distances(d, p, matrix_dtype(len(p)) if dtype is None else dtype)
    L = np.linalg.norm(p - d, axis=1)
    D = None
    if (not problem.is_classic) if stops is None else stops:
        check_stop_memory(problem.num_robots, problem.num_tasks)
        pts = stop_points(problem)
        D = open_ends(problem, pairwise_distances(pts, pts))
    return CostMatrices(S, T, L, metric="euclidean", D=D)
