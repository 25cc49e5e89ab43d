"""The ir-sim world the fleet drives in: differential-drive robots, an obstacle grid.

ir-sim (PyPI ``ir-sim``, import ``irsim``) integrates the unicycle kinematics
under velocity and acceleration limits and checks every robot's body against
the other robots and the obstacle map each step. mrta's own follower and
traffic rules (see :mod:`mrta.sim.engine`) decide the velocity commands.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mrta.errors import InputError


@dataclass(frozen=True)
class SimObstacles:
    """Static obstacles as an occupancy grid.

    Parameters
    ----------
    occupied
        Boolean array ``(rows, cols)``; row ``r``, column ``c`` covers
        ``x in [x0 + c * resolution, x0 + (c + 1) * resolution)`` and
        ``y in [y0 + r * resolution, ...)``: row 0 is the *bottom* row, as in
        ``nav_msgs/OccupancyGrid`` (a PGM image read top-down is flipped).
    resolution
        Cell size in metres.
    origin
        World coordinates ``(x0, y0)`` of the lower-left corner of cell (0, 0).
    """

    occupied: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.size == 0:
            raise InputError(f"obstacle grid must be a non-empty 2-D array, got shape {occ.shape}")
        occ = occ.astype(bool)
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        res = float(self.resolution)
        if not np.isfinite(res) or res <= 0:
            raise InputError(f"obstacle grid resolution must be positive, got {self.resolution}")
        object.__setattr__(self, "resolution", res)
        ox, oy = (float(v) for v in self.origin)
        object.__setattr__(self, "origin", (ox, oy))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the grid in metres."""
        rows, cols = self.occupied.shape
        x0, y0 = self.origin
        return (x0, x0 + cols * self.resolution, y0, y0 + rows * self.resolution)

    def is_free(self, x: float, y: float, clearance: float = 0.0) -> bool:
        """Whether a disc of radius ``clearance`` at ``(x, y)`` touches no occupied cell.

        Only occupied cells are walls: beyond the grid's edge is free (a map
        that should be closed has walls of its own).
        """
        res = self.resolution
        x0, y0 = self.origin
        c_lo = int(np.floor((x - clearance - x0) / res))
        c_hi = int(np.floor((x + clearance - x0) / res))
        r_lo = int(np.floor((y - clearance - y0) / res))
        r_hi = int(np.floor((y + clearance - y0) / res))
        rows, cols = self.occupied.shape
        block = self.occupied[
            max(r_lo, 0) : min(r_hi, rows - 1) + 1, max(c_lo, 0) : min(c_hi, cols - 1) + 1
        ]
        if not block.any():
            return True
        # exact test: distance from the point to each occupied cell's square
        rr, cc = np.nonzero(block)
        cx0 = x0 + (cc + max(c_lo, 0)) * res
        cy0 = y0 + (rr + max(r_lo, 0)) * res
        dx = np.maximum(np.maximum(cx0 - x, 0.0), x - (cx0 + res))
        dy = np.maximum(np.maximum(cy0 - y, 0.0), y - (cy0 + res))
        return bool(np.all(dx * dx + dy * dy > clearance * clearance))

    def segment_is_free(
        self, a: Sequence[float], b: Sequence[float], clearance: float = 0.0
    ) -> bool:
        """Whether the straight move ``a -> b`` keeps ``clearance`` from every occupied cell."""
        length = float(np.hypot(b[0] - a[0], b[1] - a[1]))
        n = max(2, int(np.ceil(length / (self.resolution / 2))) + 1)
        return all(
            self.is_free(a[0] + (b[0] - a[0]) * k, a[1] + (b[1] - a[1]) * k, clearance)
            for k in np.linspace(0.0, 1.0, n)
        )


def cell_rectangles(occupied: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the ``True`` cells exactly with rectangles ``(row0, row1, col0, col1)``, ends open.

    Runs of occupied cells in each row are merged with identical runs in the
    rows above, which turns walls, racks and rooms into a handful of pieces.

    Examples
    --------
    >>> occ = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 1]], dtype=bool)
    >>> cell_rectangles(occ)
    [(0, 2, 0, 2), (2, 3, 2, 3)]
    """
    occ = np.asarray(occupied, dtype=bool)
    open_runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> first row
    out: list[tuple[int, int, int, int]] = []
    for r in range(occ.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if r < occ.shape[0]:
            row = np.concatenate([[False], occ[r], [False]])
            edges = np.flatnonzero(row[1:] != row[:-1])
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for run in sorted(set(open_runs) - runs):
            out.append((open_runs.pop(run), r, run[0], run[1]))
        for run in runs - set(open_runs):
            open_runs[run] = r
    return sorted(out)


def _import_irsim() -> Any:
    """Import ir-sim quietly: on import it probes GUI backends and prints the failures."""
    import matplotlib

    backend = matplotlib.get_backend()
    with contextlib.redirect_stdout(io.StringIO()):
        import irsim
    if matplotlib.get_backend() != backend:  # ir-sim switched it; mrta draws with its own
        with contextlib.suppress(Exception):
            matplotlib.use(backend)
    return irsim


class IrsimWorld:
    """An ir-sim environment holding one circular differential-drive robot per mrta robot.

    Parameters
    ----------
    starts
        ``(x, y, yaw)`` of every robot.
    max_speeds
        Linear speed limit of every robot in m/s.
    radius, max_angular, accel, angular_accel, dt
        Body radius, angular speed limit, acceleration limits and step, as in
        :class:`~mrta.sim.config.SimConfig`.
    bounds
        ``(xmin, xmax, ymin, ymax)`` of the world (ir-sim needs a size).
    obstacles
        Static obstacles, or ``None``.
    """

    def __init__(
        self,
        starts: Sequence[tuple[float, float, float]],
        max_speeds: Sequence[float],
        *,
        radius: float,
        max_angular: float,
        accel: float,
        angular_accel: float,
        dt: float,
        bounds: tuple[float, float, float, float],
        obstacles: SimObstacles | None = None,
    ) -> None:
        irsim = _import_irsim()
        xmin, xmax, ymin, ymax = bounds
        world = (
            "world:\n"
            f"  width: {xmax - xmin!r}\n"
            f"  height: {ymax - ymin!r}\n"
            f"  offset: [{xmin!r}, {ymin!r}]\n"
            f"  step_time: {dt!r}\n"
            f"  sample_time: {dt!r}\n"
            # mrta counts contacts itself and lets the robots go on, so a run
            # reports every collision instead of freezing at the first one
            "  collision_mode: unobstructed\n"
            "  control_mode: auto\n"
        )
        with tempfile.TemporaryDirectory(prefix="mrta-irsim-") as tmp:
            path = Path(tmp) / "world.yaml"
            path.write_text(world, encoding="utf-8")
            self.env = irsim.make(str(path), headless=True, log_level="ERROR")
        self.names = [f"mrta_robot_{k}" for k in range(len(starts))]
        robots = [
            self.env.create_robot(
                kinematics={"name": "diff"},
                shape={"name": "circle", "radius": radius},
                state=[float(x), float(y), float(yaw)],
                vel_max=[float(v), max_angular],
                vel_min=[-float(v), -max_angular],
                acce=[accel, angular_accel],
                name=name,
            )
            for (x, y, yaw), v, name in zip(starts, max_speeds, self.names, strict=True)
        ]
        self.env.add_objects(robots)
        self._robots = robots
        self._ids = [r.id for r in robots]
        self._index = {name: k for k, name in enumerate(self.names)}
        if obstacles is not None and obstacles.occupied.any():
            # The occupied cells become a few static rectangles (exact squares'
            # union). ir-sim's own grid map object would do too, but it tests
            # its one huge boundary geometry against every robot each step,
            # which made a run on the 11 x 16 m warehouse map ~3x slower.
            res = obstacles.resolution
            x0, y0 = obstacles.origin
            walls = [
                self.env.create_obstacle(
                    shape={
                        "name": "rectangle",
                        "length": (c1 - c0) * res,
                        "width": (r1 - r0) * res,
                    },
                    state=[x0 + (c0 + c1) * res / 2, y0 + (r0 + r1) * res / 2, 0.0],
                    static=True,
                    name=f"mrta_wall_{k}",
                )
                for k, (r0, r1, c0, c1) in enumerate(cell_rectangles(obstacles.occupied))
            ]
            self.env.add_objects(walls)

    def states(self) -> np.ndarray:
        """``(n, 3)`` array of ``(x, y, yaw)``."""
        return np.array([r.state[:3, 0] for r in self._robots])

    def velocities(self) -> np.ndarray:
        """``(n, 2)`` array of the ``(v, w)`` executed in the last step."""
        return np.array([r.velocity[:2, 0] for r in self._robots])

    def step(self, commands: np.ndarray) -> None:
        """Apply ``(n, 2)`` commands ``(v, w)`` for one step (ir-sim clips them to the limits)."""
        actions = [np.array([[v], [w]]) for v, w in commands]
        for robot, (v, w) in zip(self._robots, commands, strict=True):
            # A robot that stands and is told to stand is skipped by ir-sim's
            # kinematics (its documented ``stop_flag``; with collision_mode
            # "unobstructed" nothing else sets it). Its body still takes part
            # in the collision checks. This saves most of the time of parked robots.
            robot.stop_flag = v == 0.0 and w == 0.0 and not robot.velocity.any()
        self.env.step(actions, action_id=self._ids)

    def contacts(self) -> list[set[str]]:
        """Per robot, what its body touches now: ``"robot:<k>"`` or ``"obstacle"``."""
        out: list[set[str]] = []
        for r in self._robots:
            hits: set[str] = set()
            for obj in r.collision_obj:
                k = self._index.get(obj.name)
                hits.add(f"robot:{k}" if k is not None else "obstacle")
            out.append(hits)
        return out

    def close(self) -> None:
        """End the ir-sim environment (drops its log sinks)."""
        with contextlib.redirect_stdout(io.StringIO()):
            self.env.end(ending_time=0.0)
