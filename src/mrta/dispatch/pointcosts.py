"""Distances between the points a dispatcher plans over, cached per task.

A dispatcher re-plans on every event, but between two events only a few
points move: the robots driving to a pickup. Task-to-task distances
(drop-off of one task to pickup of another, and each loaded leg) never change
while a task is open, so :class:`PointCosts` computes them once, when the
task arrives, and keeps them in a growing matrix. Each re-plan then only
measures the rows of the robots that are not at a task's drop-off.

The metric is a function ``distances(sources, targets) -> (k, l)`` array in
metres (straight lines by default); on a map :class:`GeodesicCosts` keeps
one distance field per open task instead. ``inf`` marks a pair that cannot
be driven.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numba
import numpy as np

from mrta._grid_kernels import visible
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
        self._metric = metric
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
        to_picks, from_drops = self._on_add(s, used)
        self._T[s, used] = to_picks
        self._T[used, s] = from_drops
        return float(self._T[s, s])

    def _on_add(self, s: int, used: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances from the new drop-off to the pickups ``used`` and from their
        drop-offs to the new pickup (``used`` includes the new slot ``s``)."""
        # The metric is symmetric: c(a, b) = c(b, a), so both come from the new points.
        both = self._metric(
            np.array([self._drop[s], self._pick[s]]),
            np.vstack([self._pick[used], self._drop[used]]),
        )
        k = len(used)
        return both[0, :k], both[1, k:]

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
        return self._to_pickups(np.asarray(points, float).reshape(-1, 2), cols)

    def _to_pickups(self, points: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return self._metric(points, self._pick[cols])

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


class GeodesicCosts(PointCosts):
    """:class:`PointCosts` on a map: one fast march per task, from its pickup.

    The distance field of each open task's pickup is kept, so a robot's
    distance to every pickup, wherever the robot is, is a lookup in those
    fields (interpolated and exact in line of sight, as
    :func:`mrta.geodesic.geodesic_costs` computes them), and a new task costs
    one march. A point inside an inflated obstacle (a robot pushed there by
    traffic in the simulator) is measured from the nearest free cell.
    """

    def __init__(self, space: FreeSpace) -> None:
        from scipy import ndimage  # type: ignore[import-untyped]

        from mrta import _grid_kernels as kernels
        from mrta.geodesic import SEED_RADIUS_CELLS

        # Every distance comes from the fields (the straight line only where visible).
        super().__init__(euclidean_metric, "geodesic", space.check_point)
        self.space = space
        self._k = kernels
        self._seed_radius = SEED_RADIUS_CELLS
        self._blocked = np.ascontiguousarray(space.blocked, dtype=np.bool_)
        self._flat, self._Wp = kernels.pad(self._blocked)
        self._buf = kernels.MarchBuffers(self._flat.shape[0], SEED_RADIUS_CELLS)
        self._fields = np.zeros((len(self._pick), self._flat.shape[0]))
        _, nearest = ndimage.distance_transform_edt(self._blocked, return_indices=True)
        self._nearest = nearest  # (2, H, W): row, col of the nearest free cell

    def _grow(self) -> None:
        super()._grow()
        extra = np.zeros((len(self._pick) - len(self._fields), self._fields.shape[1]))
        self._fields = np.vstack([self._fields, extra])

    def _cells(self, points: np.ndarray) -> np.ndarray:
        """Cell coordinates of ``points``, moved into the nearest free cell where blocked."""
        g = self.space.grid
        uv = g.to_cells(np.asarray(points, float).reshape(-1, 2))
        H, W = self._blocked.shape
        for k, (u, v) in enumerate(uv):
            r = min(max(int(np.floor(v)), 0), H - 1)
            c = min(max(int(np.floor(u)), 0), W - 1)
            if self._blocked[r, c] or not (0 <= u < W and 0 <= v < H):
                rr, cc = int(self._nearest[0, r, c]), int(self._nearest[1, r, c])
                uv[k] = (cc + 0.5, rr + 0.5)
        return uv

    def _march(self, s: int) -> None:
        k, buf = self._k, self._buf
        (su, sv) = self._cells(self._pick[s : s + 1])[0]
        seeds, values = k.point_seeds(self._blocked, su, sv, self._seed_radius)
        self._fields[s] = buf.march(self._flat, self._Wp, seeds, values)

    def _lookup(self, points: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """``(len(points), len(cols))`` metres from ``points`` to the pickups in slots ``cols``."""
        tgt = self._cells(points)
        src = self._cells(self._pick[cols])
        idx, wts = self._k.target_stencils(self._blocked, tgt[:, 0], tgt[:, 1])
        out = np.empty((len(points), len(cols)))
        _sample_fields(
            self._blocked,
            self._fields,
            np.ascontiguousarray(cols, dtype=np.int64),
            np.ascontiguousarray(src[:, 0]),
            np.ascontiguousarray(src[:, 1]),
            np.ascontiguousarray(tgt[:, 0]),
            np.ascontiguousarray(tgt[:, 1]),
            idx,
            wts,
            out,
        )
        straight = euclidean_metric(np.asarray(points, float), self._pick[cols])
        res = self.space.grid.resolution
        with np.errstate(invalid="ignore"):
            return np.where(out < 0, straight, np.maximum(out * res, straight))

    def _on_add(self, s: int, used: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._march(s)
        to_picks = self._lookup(self._drop[s : s + 1], used)[0]
        from_drops = self._lookup(self._drop[used], np.array([s]))[:, 0]
        return to_picks, from_drops

    def _to_pickups(self, points: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return self._lookup(points, cols)


@numba.njit(cache=True)
def _sample_fields(
    blocked: np.ndarray,
    fields: np.ndarray,
    cols: np.ndarray,
    src_u: np.ndarray,
    src_v: np.ndarray,
    tgt_u: np.ndarray,
    tgt_v: np.ndarray,
    idx: np.ndarray,
    wts: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out[t, a]``: field of pickup slot ``cols[a]`` at target ``t`` (cells; -1 if visible)."""
    for a in range(cols.shape[0]):
        f = fields[cols[a]]
        for t in range(tgt_u.shape[0]):
            if visible(blocked, src_u[a], src_v[a], tgt_u[t], tgt_v[t]):
                out[t, a] = -1.0
            else:
                num = 0.0
                den = 0.0
                for q in range(4):
                    if wts[t, q] > 0.0:
                        num += wts[t, q] * f[idx[t, q]]
                        den += wts[t, q]
                out[t, a] = num / den if den > 0.0 else np.inf
