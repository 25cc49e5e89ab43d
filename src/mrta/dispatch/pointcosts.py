"""Distances between the points a dispatcher plans over, cached per task.

A dispatcher re-plans on every event, but between two events only a few
points move: the robots driving to a pickup. Task-to-task distances
(drop-off of one task to pickup of another, and each loaded leg) never change
while a task is open, so :class:`PointCosts` computes them once, when the
task arrives, and keeps them in a growing matrix. Each re-plan then only
measures the rows of the robots that are not at a task's drop-off.

The metric is a function ``distances(sources, targets) -> (k, l)`` array in
metres: straight lines by default, or the obstacle-aware distances of a map
(:func:`geodesic_metric`). ``inf`` marks a pair that cannot be driven.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import InputError

if TYPE_CHECKING:
    from mrta.maps import FreeSpace

#: ``distances(sources (k, 2), targets (l, 2)) -> (k, l)`` metres.
Metric = Callable[[np.ndarray, np.ndarray], np.ndarray]
Point = tuple[float, float]


def euclidean_metric(sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Straight-line distances, computed as :func:`mrta.costs.euclidean_costs` does."""
    out: np.ndarray = np.linalg.norm(targets[None, :, :] - sources[:, None, :], axis=2)
    return out


def geodesic_metric(space: FreeSpace) -> Metric:
    """Shortest collision-free distances on an inflated map (:mod:`mrta.geodesic`)."""
    from mrta.geodesic import geodesic_distances

    def distances(sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
        return geodesic_distances(space, sources, targets)

    return distances


class PointCosts:
    """Cost matrices of changing sub-problems, with task-to-task distances cached.

    Parameters
    ----------
    metric
        How two point sets become distances (see :data:`Metric`).
    name
        Metric name written into the :class:`~mrta.costs.CostMatrices`.
    check
        Optional ``check(point, where)`` raising :class:`InputError` for a
        point a robot cannot occupy (e.g. inside an obstacle).
    """

    def __init__(
        self,
        metric: Metric = euclidean_metric,
        name: str = "euclidean",
        check: Callable[[Point, str], None] | None = None,
    ) -> None:
        self.metric = metric
        self.name = name
        self._check = check
        self._slot: dict[str, int] = {}
        self._free: list[int] = []
        cap = 16
        self._pick = np.zeros((cap, 2))
        self._drop = np.zeros((cap, 2))
        self._T = np.full((cap, cap), np.inf)  # T[a, b] = c(drop_a, pick_b)

    def __contains__(self, task_id: object) -> bool:
        return task_id in self._slot

    def check_point(self, point: Point, where: str) -> str | None:
        """Why ``point`` cannot be used (``None`` if it can)."""
        if self._check is None:
            return None
        try:
            self._check(point, where)
        except InputError as exc:
            return str(exc)
        return None

    def _grow(self) -> None:
        cap = len(self._pick)
        new = 2 * cap
        self._pick = np.vstack([self._pick, np.zeros((cap, 2))])
        self._drop = np.vstack([self._drop, np.zeros((cap, 2))])
        T = np.full((new, new), np.inf)
        T[:cap, :cap] = self._T
        self._T = T

    def add(self, task_id: str, pickup: Point, dropoff: Point) -> float:
        """Store a task's points and distances to the stored tasks; return its loaded leg.

        A task already stored is replaced (its pickup may have moved).
        """
        if task_id in self._slot:
            self.remove(task_id)
        if not self._free:
            start = len(self._slot)
            if start == len(self._pick):
                self._grow()
            self._free = list(range(len(self._pick) - 1, start - 1, -1))
        s = self._free.pop()
        self._slot[task_id] = s
        self._pick[s] = pickup
        self._drop[s] = dropoff
        used = np.fromiter(self._slot.values(), dtype=np.intp)
        # Rows from the new drop-off to every pickup, columns from every
        # drop-off to the new pickup (the metric is symmetric: c(a, b) = c(b, a)).
        both = self.metric(
            np.array([dropoff, pickup], float), np.vstack([self._pick[used], self._drop[used]])
        )
        k = len(used)
        self._T[s, used] = both[0, :k]
        self._T[used, s] = both[1, k:]
        return float(self._T[s, s])

    def remove(self, task_id: str) -> None:
        """Forget a task (delivered or rejected)."""
        s = self._slot.pop(task_id)
        self._T[s, :] = np.inf
        self._T[:, s] = np.inf
        self._free.append(s)

    def loaded_leg(self, task_id: str) -> float:
        """Pickup-to-drop-off distance of a stored task."""
        s = self._slot[task_id]
        return float(self._T[s, s])

    def from_points(self, points: np.ndarray, task_ids: list[str]) -> np.ndarray:
        """Distances from ``points`` to the pickups of stored tasks."""
        cols = np.array([self._slot[t] for t in task_ids], dtype=np.intp)
        if len(points) == 0 or len(cols) == 0:
            return np.zeros((len(points), len(cols)))
        return self.metric(np.asarray(points, float).reshape(-1, 2), self._pick[cols])

    def from_dropoff(self, task_id: str, task_ids: list[str]) -> np.ndarray:
        """Distances from a stored task's drop-off to the pickups of ``task_ids``."""
        cols = np.array([self._slot[t] for t in task_ids], dtype=np.intp)
        out: np.ndarray = self._T[self._slot[task_id], cols]
        return out

    def matrices(self, S: np.ndarray, task_ids: list[str]) -> CostMatrices:
        """:class:`CostMatrices` of the stored ``task_ids`` given the robots' rows ``S``."""
        idx = np.array([self._slot[t] for t in task_ids], dtype=np.intp)
        T = self._T[np.ix_(idx, idx)] if len(idx) else np.zeros((0, 0))
        L = np.diag(T).copy() if len(idx) else np.zeros(0)
        return CostMatrices(S, T, L, metric=self.name)
