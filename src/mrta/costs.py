"""Cost matrices: the only thing a solver sees of a problem.

For robots ``i`` and tasks ``j, k``:

- ``S[i, j] = c(s_i, p_j)``: start of robot ``i`` to pickup of task ``j``;
- ``T[j, k] = c(d_j, p_k)``: drop-off of task ``j`` to pickup of task ``k``;
- ``L[j] = c(p_j, d_j)``: the loaded leg of task ``j`` (the same in every plan).

An infinite entry means the move is impossible (e.g. walled off on a map);
every solver must respect it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrta.errors import InputError
from mrta.problem import Problem


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class CostMatrices:
    """Start, transition and task-length costs (metres) of one problem.

    Parameters
    ----------
    S
        ``(n, m)`` start-to-pickup costs.
    T
        ``(m, m)`` drop-off-to-pickup costs; the diagonal is never used.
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
        S, T, L = (_readonly(np.asarray(a)) for a in (self.S, self.T, self.L))
        if S.ndim != 2 or S.shape[0] < 1:
            raise InputError(f"S must be an (n, m) matrix with n >= 1, got shape {S.shape}")
        m = S.shape[1]
        if T.shape != (m, m):
            raise InputError(f"T must have shape ({m}, {m}), got {T.shape}")
        if L.shape != (m,):
            raise InputError(f"L must have shape ({m},), got {L.shape}")
        for name, a in (("S", S), ("T", T), ("L", L)):
            if np.isnan(a).any() or (a < 0).any():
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
        return float(self.S[robot, r[0]] + self.L[r].sum() + self.T[r[:-1], r[1:]].sum())

    def total_cost(self, routes: Sequence[Sequence[int]]) -> float:
        """Total distance of a plan given as one index route per robot, eq. (4)."""
        return float(sum(self.route_cost(i, route) for i, route in enumerate(routes)))


def euclidean_costs(problem: Problem) -> CostMatrices:
    """Straight-line cost matrices of ``problem``.

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (3, 4), (3, 0))])
    >>> c = euclidean_costs(p)
    >>> float(c.S[0, 0]), float(c.L[0])
    (5.0, 4.0)
    """
    s, p, d = problem.starts(), problem.pickups(), problem.dropoffs()
    S = np.linalg.norm(s[:, None, :] - p[None, :, :], axis=2)
    T = np.linalg.norm(d[:, None, :] - p[None, :, :], axis=2)
    L = np.linalg.norm(p - d, axis=1)
    return CostMatrices(S, T, L, metric="euclidean")
