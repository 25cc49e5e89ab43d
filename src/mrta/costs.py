"""Cost matrices: the only thing a solver sees of a problem.

For robots ``i`` and tasks ``j, k``:

- ``S[i, j] = c(s_i, p_j)``: start of robot ``i`` to pickup of task ``j``;
- ``T[j, k] = c(d_j, p_k)``: drop-off of task ``j`` to pickup of task ``k``;
- ``L[j] = c(p_j, d_j)``: the loaded leg of task ``j`` (the same in every plan).

An infinite entry means the move is impossible (e.g. walled off on a map);
every solver must respect it.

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
    """

    S: np.ndarray
    T: np.ndarray
    L: np.ndarray
    metric: str = "euclidean"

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
            if a.size and _count_bad(a.reshape(len(a), -1)):
                raise InputError(f"{name} must hold non-negative costs (inf allowed), not NaN")
        if not np.isfinite(L).all():
            j = int(np.flatnonzero(~np.isfinite(L))[0])
            raise InputError(
                f"L[{j}] is infinite: task {j}'s drop-off cannot be reached from its pickup"
            )
        object.__setattr__(self, "S", S)
        object.__setattr__(self, "T", T)
        object.__setattr__(self, "L", L)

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


def euclidean_costs(problem: Problem, dtype: type | None = None) -> CostMatrices:
    """Straight-line cost matrices of ``problem``.

    ``dtype`` of ``T``: float64 up to :data:`FLOAT32_ABOVE_TASKS` tasks,
    float32 above, unless given.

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
    return CostMatrices(S, T, L, metric="euclidean")
