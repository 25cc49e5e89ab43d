"""Occupancy grids: ROS ``map_server`` maps, inflation and free space.

A map is a YAML file beside an image, exactly as ROS ``map_server`` (ROS 1)
and ``nav2_map_server`` (ROS 2) read it::

    image: warehouse.pgm        # path relative to this file (or absolute)
    resolution: 0.05            # metres per pixel
    origin: [-0.5, -0.5, 0.0]   # pose (x, y, yaw) of the LOWER-LEFT pixel
    negate: 0                   # 1: white is occupied, black is free
    occupied_thresh: 0.65       # occupancy above this: occupied (100)
    free_thresh: 0.196          # occupancy below this: free (0)
    mode: trinary               # trinary | scale | raw (optional, default trinary)

Conventions (as ``nav2_map_server``): the image's top row is the largest
``y``; a pixel's *occupancy* is ``1 - shade`` (``shade`` in 0..1 is its
brightness, the mean of its colour channels), or ``shade`` with ``negate``.
``trinary``: occupancy above ``occupied_thresh`` -> occupied, below
``free_thresh`` -> free, else unknown. ``scale``: the same, except that values
in between scale linearly to 1..99 and a transparent pixel is unknown.
``raw``: the pixel value 0..100 is the cell value, anything else unknown.

Cell values follow ``nav_msgs/OccupancyGrid``: ``-1`` unknown, ``0..100``
occupancy. For planning, a cell is *blocked* when it is occupied (100) or
**unknown (treated as occupied)**; values 0..99 are driveable, as in Nav2's
static layer with its default ``trinary_costmap``.

Rotated maps (origin yaw != 0) are not supported and are rejected.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mrta.errors import InputError, MrtaWarning
from mrta.io import read_text, write_file, write_with
from mrta.limits import MAX_NESTING, as_float, check_nesting, coordinate, env_limit

#: Radius of a TurtleBot3 Burger's footprint, in metres.
DEFAULT_ROBOT_RADIUS = 0.105
#: Cell values (``nav_msgs/OccupancyGrid``).
FREE, OCCUPIED, UNKNOWN = 0, 100, -1
MAP_MODES = ("trinary", "scale", "raw")
#: Largest robot radius or safety margin accepted for inflating a map, in metres.
MAX_INFLATION_M = 100.0
#: Map resolutions accepted, in metres per pixel (0.1 mm to 1 km).
MIN_RESOLUTION_M = 1e-4
MAX_RESOLUTION_M = 1e3
#: The embedded default map: a 10 m x 15 m warehouse (see :func:`default_map`).
DEFAULT_MAP_PATH = Path(str(resources.files("mrta") / "data" / "warehouse.yaml"))

#: Clearances this close (metres) to the required one count as meeting it (rounding).
_CLEAR_TOL = 1e-9

_YAML_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class OccupancyGrid:
    """A 2-D occupancy grid with metric placement (immutable).

    Parameters
    ----------
    data
        ``(height, width)`` cell values as in ``nav_msgs/OccupancyGrid``:
        ``-1`` unknown, ``0..100`` occupancy. **Row 0 is the bottom row**
        (smallest ``y``), i.e. the image flipped upside down.
    resolution
        Cell side in metres.
    origin
        World ``(x, y)`` in metres of the lower-left corner of cell ``(0, 0)``.

    Examples
    --------
    >>> g = OccupancyGrid.from_blocked(np.zeros((20, 40), bool), 0.05, (-1.0, 0.0))
    >>> g.width, g.height, g.bounds
    (40, 20, (-1.0, 1.0, 0.0, 1.0))
    >>> g.cell_of(0.01, 0.01)
    (0, 20)
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.shape[0] < 1 or data.shape[1] < 1:
            raise InputError(f"map data must be a non-empty 2-D array, got shape {data.shape}")
        if not np.issubdtype(data.dtype, np.integer):
            raise InputError(f"map data must be integer cell values, got dtype {data.dtype}")
        bad = (data < -1) | (data > 100)
        if bad.any():
            raise InputError(
                f"map data must hold -1 (unknown) or 0..100, found {int(data[bad][0])}"
            )
        res = self.resolution
        if isinstance(res, bool) or not isinstance(res, (int, float, np.number)):
            raise InputError(f"map resolution must be a number, got {res!r}")
        if not math.isfinite(res) or res <= 0:
            raise InputError(f"map resolution must be positive and finite, got {res}")
        origin = tuple(float(c) for c in self.origin)
        if len(origin) != 2 or not all(math.isfinite(c) for c in origin):
            raise InputError(f"map origin must be a finite (x, y), got {self.origin!r}")
        object.__setattr__(self, "data", _readonly(data.astype(np.int8)))
        object.__setattr__(self, "resolution", float(res))
        object.__setattr__(self, "origin", origin)

    @classmethod
    def from_blocked(
        cls, blocked: np.ndarray, resolution: float, origin: tuple[float, float] = (0.0, 0.0)
    ) -> OccupancyGrid:
        """Grid with occupied cells where ``blocked`` (row 0 at the bottom) and free elsewhere."""
        blocked = np.asarray(blocked, dtype=bool)
        return cls(np.where(blocked, OCCUPIED, FREE).astype(np.int8), resolution, origin)

    @property
    def height(self) -> int:
        """Number of rows (cells along ``y``)."""
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        """Number of columns (cells along ``x``)."""
        return int(self.data.shape[1])

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the covered area in metres."""
        x0, y0 = self.origin
        return (x0, x0 + self.width * self.resolution, y0, y0 + self.height * self.resolution)

    @property
    def occupied(self) -> np.ndarray:
        """Cells with occupancy 100."""
        out: np.ndarray = np.asarray(self.data == OCCUPIED)
        return out

    @property
    def unknown(self) -> np.ndarray:
        """Cells of unknown occupancy (-1)."""
        out: np.ndarray = np.asarray(self.data == UNKNOWN)
        return out

    @property
    def blocked(self) -> np.ndarray:
        """Cells a robot may not enter: occupied or unknown (before inflation)."""
        out: np.ndarray = np.asarray((self.data == OCCUPIED) | (self.data == UNKNOWN))
        return out

    def to_cells(self, xy: np.ndarray) -> np.ndarray:
        """World points ``(k, 2)`` in metres -> continuous cell coordinates ``(u, v)``.

        Cell ``(row, col)`` spans ``col <= u < col + 1``, ``row <= v < row + 1``.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        out: np.ndarray = (xy - np.asarray(self.origin)) / self.resolution
        return out

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        """Continuous cell coordinates ``(k, 2)`` -> world points in metres."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        out: np.ndarray = uv * self.resolution + np.asarray(self.origin)
        return out

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """``(row, col)`` of the cell holding world point ``(x, y)`` (may be off the grid)."""
        u, v = self.to_cells(np.array([x, y]))[0]
        return math.floor(v), math.floor(u)

    def cell_centre(self, row: int, col: int) -> tuple[float, float]:
        """World ``(x, y)`` of the centre of cell ``(row, col)``."""
        x0, y0 = self.origin
        return (x0 + (col + 0.5) * self.resolution, y0 + (row + 0.5) * self.resolution)

    def contains(self, x: float, y: float) -> bool:
        """True if world point ``(x, y)`` lies on the grid."""
        r, c = self.cell_of(x, y)
        return 0 <= r < self.height and 0 <= c < self.width

    def clearance(self, xy: np.ndarray, within: float) -> np.ndarray:
        """Distance in metres from each point ``(k, 2)`` to the nearest blocked cell's square.

        Occupied and unknown cells count as solid squares; the distance is 0
        inside one. Only squares closer than ``within`` metres are looked at:
        a point with none that close gets ``within``.

        Examples
        --------
        >>> blocked = np.zeros((10, 10), bool)
        >>> blocked[:, 5:] = True                      # wall face at x = 0.5
        >>> g = OccupancyGrid.from_blocked(blocked, 0.1)
        >>> g.clearance(np.array([[0.38, 0.5], [0.7, 0.5], [0.0, 0.5]]), 0.3).round(3)
        array([0.12, 0.  , 0.3 ])
        """
        within = _check_length("clearance limit", within, 2 * MAX_INFLATION_M)
        pts = np.asarray(xy, dtype=float).reshape(-1, 2)
        res = self.resolution
        reach = math.ceil(within / res) + 1
        offsets = np.arange(-reach, reach + 1)
        out = np.full(len(pts), within)
        x0, y0 = self.origin
        raw = self.blocked
        chunk = max(1, 2**20 // len(offsets) ** 2)
        for a in range(0, len(pts), chunk):
            p = pts[a : a + chunk]
            cols = np.floor((p[:, 0] - x0) / res).astype(np.int64)[:, None] + offsets
            rows = np.floor((p[:, 1] - y0) / res).astype(np.int64)[:, None] + offsets
            cin = (cols >= 0) & (cols < self.width)
            rin = (rows >= 0) & (rows < self.height)
            hit = (
                raw[
                    np.clip(rows, 0, self.height - 1)[:, :, None],
                    np.clip(cols, 0, self.width - 1)[:, None, :],
                ]
                & rin[:, :, None]
                & cin[:, None, :]
            )
            left = x0 + cols * res  # (k, n): left edge of each column
            bottom = y0 + rows * res
            dx = np.maximum(np.maximum(left - p[:, :1], 0.0), p[:, :1] - (left + res))
            dy = np.maximum(np.maximum(bottom - p[:, 1:], 0.0), p[:, 1:] - (bottom + res))
            d = np.hypot(dy[:, :, None], dx[:, None, :])
            d = np.where(hit, d, np.inf).reshape(len(p), -1).min(axis=1)
            out[a : a + chunk] = np.minimum(d, within)
        return out

    def inflate(
        self, robot_radius: float = DEFAULT_ROBOT_RADIUS, safety_margin: float = 0.0
    ) -> FreeSpace:
        """Where a round robot's centre may be; see :func:`inflate`."""
        return inflate(self, robot_radius, safety_margin)


def _check_length(name: str, value: Any, limit: float = 0.0) -> float:
    limit = limit or MAX_INFLATION_M
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise InputError(f"{name} must be a number of metres, got {value!r}")
    if not math.isfinite(value) or value < 0:
        raise InputError(f"{name} must be >= 0 and finite, got {value}")
    if value > limit:
        raise InputError(f"{name} must be at most {limit:g} m, got {value:g}")
    return float(value)


@dataclass(frozen=True)
class FreeSpace:
    """The cells where a round robot's centre may be: a grid inflated by its radius.

    Build it with :func:`inflate`, which states the rule: a cell is free only
    if every point of it is at least :attr:`inflation` metres from every
    occupied or unknown cell's square. ``blocked`` is read-only; row 0 is the
    bottom.
    """

    grid: OccupancyGrid
    robot_radius: float
    safety_margin: float
    blocked: np.ndarray = field(repr=False)

    @property
    def inflation(self) -> float:
        """Total inflation radius in metres (robot radius + safety margin)."""
        return self.robot_radius + self.safety_margin

    def describe(self) -> str:
        """How the obstacles were inflated, for messages."""
        if self.safety_margin:
            return (
                f"inflated by {self.inflation:g} m: robot radius {self.robot_radius:g} m "
                f"+ margin {self.safety_margin:g} m"
            )
        return f"inflated by {self.robot_radius:g} m"

    def is_free(self, x: float, y: float) -> bool:
        """True if ``(x, y)`` lies in a free cell.

        A robot centred there then clears every obstacle by at least
        :attr:`inflation` (see :func:`inflate`); near an obstacle a point with
        that clearance may still lie in a blocked cell and be refused.
        """
        r, c = self.grid.cell_of(x, y)
        g = self.grid
        return 0 <= r < g.height and 0 <= c < g.width and not self.blocked[r, c]

    def free_mask(self, xy: np.ndarray) -> np.ndarray:
        """:meth:`is_free` for each of the points ``(k, 2)``."""
        uv = np.floor(self.grid.to_cells(xy)).astype(np.int64)
        c, r = uv[:, 0], uv[:, 1]
        inside = (r >= 0) & (r < self.grid.height) & (c >= 0) & (c < self.grid.width)
        out = np.zeros(len(uv), dtype=bool)
        out[inside] = ~self.blocked[r[inside], c[inside]]
        return out

    def check_point(self, point: tuple[float, float], where: str) -> None:
        """Raise :class:`InputError` naming ``where`` unless a robot fits at ``point``.

        Examples
        --------
        >>> space = OccupancyGrid.from_blocked(np.zeros((10, 10), bool), 0.1).inflate()
        >>> try:
        ...     space.check_point((1.5, 0.5), "task 't3': pickup")
        ... except InputError as exc:
        ...     print(exc)
        task 't3': pickup (1.5, 0.5) lies outside the map (x 0..1 m, y 0..1 m)
        """
        x, y = point
        g = self.grid
        r, c = g.cell_of(x, y)
        at = f"{where} ({x:g}, {y:g})"
        if not (0 <= r < g.height and 0 <= c < g.width):
            x0, x1, y0, y1 = g.bounds
            raise InputError(f"{at} lies outside the map (x {x0:g}..{x1:g} m, y {y0:g}..{y1:g} m)")
        if not self.blocked[r, c]:
            return
        value = int(g.data[r, c])
        if value == UNKNOWN:
            raise InputError(f"{at} lies in unknown space (unknown cells count as obstacles)")
        if value == OCCUPIED:
            raise InputError(f"{at} lies in an obstacle")
        need = self.inflation
        gap = float(g.clearance(np.array([x, y]), need)[0])
        if gap < need - _CLEAR_TOL:
            why = f"{gap:.3f} m from the nearest obstacle cell, less than {need:g} m"
        else:
            why = (
                f"at least {need:g} m from every obstacle cell, but part of its "
                f"{g.resolution:g} m map cell is closer and the planner needs the whole cell clear"
            )
        raise InputError(f"{at} lies in an obstacle ({self.describe()}): {why}")

    def components(self) -> np.ndarray:
        """Label of each free cell's connected region (0 on blocked cells).

        Connectivity is 4-neighbour, which is what the planners use: a
        diagonal step needs a free side cell, so it never joins two regions.
        """
        from scipy import ndimage  # type: ignore[import-untyped]

        labels, _ = ndimage.label(~self.blocked)
        return np.asarray(labels)


def inflate(
    grid: OccupancyGrid,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    safety_margin: float = 0.0,
) -> FreeSpace:
    """Free space of a round robot: cells whose whole square clears every obstacle.

    **The rule.** Let ``R = robot_radius + safety_margin`` and treat every
    occupied or unknown cell as the solid square it covers. A cell is left
    free only if *every point of its (closed) square* is at least ``R`` from
    every such square; otherwise it is blocked. So a robot of radius
    ``robot_radius`` centred anywhere in a free cell, or on a straight
    segment that crosses free cells only (every path of :mod:`mrta.geodesic`
    and :mod:`mrta.paths`), keeps at least ``safety_margin`` from the walls'
    faces and corners. Being exactly ``R`` away (touching, with no margin)
    counts as clear.

    Two squares whose cells are ``(di, dj)`` apart lie
    ``resolution * hypot(max(|di| - 1, 0), max(|dj| - 1, 0))`` apart, so a
    cell is blocked when that gap to some obstacle cell is below ``R``:
    computed exactly as the Euclidean distance transform of the obstacles
    grown by one cell. Along a straight wall this blocks a band of
    ``ceil(R / resolution)`` cells (0.105 m at 0.05 m cells: 3 cells, 0.15 m),
    i.e. the free space is at most one cell (and at most ``resolution * sqrt(2)``
    anywhere) more conservative than the exact one; a point at least ``R +
    resolution * sqrt(2)`` from every obstacle always lies in a free cell.

    This is stricter than Nav2's costmap inflation, which compares ``R`` with
    distances between cell centres: there a robot centred in a free cell can
    come up to a cell's diagonal closer to an obstacle than ``R`` (at 0.05 m
    cells and ``R`` = 0.105 m, as close as 0.05 m).

    The map border is not an obstacle; points off the map are rejected
    separately.

    Parameters
    ----------
    grid
        The map.
    robot_radius
        Radius of the robot's footprint in metres (default 0.105, TurtleBot3 Burger).
    safety_margin
        Extra clearance in metres.

    Raises
    ------
    InputError
        If a radius is negative or not finite.

    Examples
    --------
    One obstacle cell at 0.05 m cells, robot radius 0.105 m: along a row, the
    3 cells on each side are blocked (gaps 0, 0.05 and 0.10 m < 0.105 m), the
    fourth (gap 0.15 m) is free.

    >>> blocked = np.zeros((1, 9), bool)
    >>> blocked[0, 4] = True
    >>> inflate(OccupancyGrid.from_blocked(blocked, 0.05)).blocked.astype(int)[0]
    array([0, 1, 1, 1, 1, 1, 1, 1, 0])
    """
    from scipy import ndimage

    radius = _check_length("robot radius", robot_radius)
    margin = _check_length("safety margin", safety_margin)
    raw = grid.blocked
    reach = radius + margin
    if raw.any() and reach > 0:
        # Cells whose square touches an obstacle square (gap 0), then, from
        # them, the centre-to-centre distance: equal to the square-to-square gap.
        grown = ndimage.binary_dilation(raw, structure=np.ones((3, 3), dtype=bool))
        gap = ndimage.distance_transform_edt(~grown) * grid.resolution
        blocked = raw | (gap < reach - _CLEAR_TOL)
    else:
        blocked = raw.copy()
    return FreeSpace(grid, radius, margin, _readonly(blocked))


def as_free_space(
    grid: OccupancyGrid | FreeSpace,
    robot_radius: float | None = None,
    safety_margin: float | None = None,
) -> FreeSpace:
    """``grid`` inflated (default radius 0.105 m, no margin), or a :class:`FreeSpace` as is.

    Raises
    ------
    InputError
        If ``grid`` is already inflated and a radius or margin is given too.
    """
    if isinstance(grid, FreeSpace):
        if robot_radius is not None or safety_margin is not None:
            raise InputError("the map is already inflated; do not pass a radius or margin again")
        return grid
    if not isinstance(grid, OccupancyGrid):
        raise InputError(f"expected an OccupancyGrid, got {type(grid).__name__}")
    return inflate(
        grid,
        DEFAULT_ROBOT_RADIUS if robot_radius is None else robot_radius,
        0.0 if safety_margin is None else safety_margin,
    )


# --- reading and writing ROS maps ------------------------------------------------------


@dataclass(frozen=True)
class MapMetadata:
    """The fields of a ``map_server`` YAML file (see the module docstring)."""

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


class _MapYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e-3`` as a number as YAML 1.2 and map_server do.

    (PyYAML follows YAML 1.1, where a float needs a dot, so ``1e-3`` would be a string.)
    A key given twice in one mapping is an error, as in instance JSON.
    """

    def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:  # an unhashable key: PyYAML's own error follows
                break
            if duplicate:
                line = key_node.start_mark.line + 1
                raise InputError(f"key {key!r} appears twice in one mapping (line {line})")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_MapYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _number(doc: Mapping[str, Any], key: str, where: str) -> float:
    if key not in doc:
        raise InputError(f"{where}: missing field {key!r}")
    value = as_float(doc[key], f"{where}: {key!r}")
    if not math.isfinite(value):
        raise InputError(f"{where}: {key!r} must be finite, got {value}")
    return value


def metadata_from_dict(doc: Any, where: str, base_dir: Path) -> MapMetadata:
    """Check parsed map YAML and resolve its image path against ``base_dir``.

    Raises
    ------
    InputError
        For a missing or bad field, thresholds out of order, an unknown mode or
        a rotated origin (yaw != 0, unsupported).
    """
    if not isinstance(doc, Mapping):
        raise InputError(f"{where}: expected a YAML mapping of map fields")
    unknown = sorted(set(map(str, doc)) - _YAML_KEYS)
    if unknown:
        warnings.warn(
            f"{where}: ignoring unknown key(s) {', '.join(map(repr, unknown))}",
            MrtaWarning,
            stacklevel=3,
        )
    if "image" not in doc:
        raise InputError(f"{where}: missing field 'image'")
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise InputError(f"{where}: 'image' must be a file name, got {image!r}")
    resolution = _number(doc, "resolution", where)
    if resolution <= 0:
        raise InputError(f"{where}: 'resolution' must be positive, got {resolution:g}")
    if not MIN_RESOLUTION_M <= resolution <= MAX_RESOLUTION_M:
        raise InputError(
            f"{where}: 'resolution' must lie in [{MIN_RESOLUTION_M:g}, {MAX_RESOLUTION_M:g}] "
            f"m per pixel, got {resolution:g}"
        )
    if "origin" not in doc:
        raise InputError(f"{where}: missing field 'origin'")
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError(f"{where}: 'origin' must be [x, y, yaw], got {origin!r}")
    if any(isinstance(c, bool) or not isinstance(c, (int, float)) for c in origin):
        raise InputError(f"{where}: 'origin' must hold three numbers, got {origin!r}")
    origin = [as_float(c, f"{where}: 'origin'") for c in origin]
    if not all(math.isfinite(c) for c in origin):
        raise InputError(f"{where}: 'origin' must be finite, got {origin!r}")
    for c, name in zip(origin[:2], ("x", "y"), strict=True):
        coordinate(c, f"{where}: 'origin' {name}")
    if abs(origin[2]) > 1e-9:
        raise InputError(
            f"{where}: origin yaw {origin[2]:g} rad is not supported; only maps with yaw 0 are"
        )
    if "negate" not in doc:
        raise InputError(f"{where}: missing field 'negate'")
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise InputError(f"{where}: 'negate' must be 0 or 1, got {negate!r}")
    occ = _number(doc, "occupied_thresh", where)
    free = _number(doc, "free_thresh", where)
    for key, value in (("occupied_thresh", occ), ("free_thresh", free)):
        if not 0.0 <= value <= 1.0:
            raise InputError(f"{where}: {key!r} must lie in [0, 1], got {value:g}")
    if free >= occ:
        raise InputError(
            f"{where}: 'free_thresh' ({free:g}) must be below 'occupied_thresh' ({occ:g})"
        )
    mode = doc.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise InputError(f"{where}: 'mode' must be one of {', '.join(MAP_MODES)}, got {mode!r}")
    path = Path(image)
    if not path.is_absolute():
        path = base_dir / path
    return MapMetadata(
        path, resolution, (float(origin[0]), float(origin[1]), 0.0), bool(negate), occ, free, mode
    )


def grid_from_pixels(
    shade: np.ndarray, opaque: np.ndarray | None, meta: MapMetadata
) -> OccupancyGrid:
    """Cell values from pixel brightness, as ``nav2_map_server`` computes them.

    Parameters
    ----------
    shade
        ``(rows, cols)`` brightness in 0..1, image order (row 0 at the top).
    opaque
        ``(rows, cols)`` True where the pixel is fully opaque, or ``None``
        when the image has no alpha channel.
    meta
        Thresholds, negate and mode.
    """
    occ = shade if meta.negate else 1.0 - shade
    if meta.mode == "raw":
        value = np.rint(shade * 255.0)
        data = np.where((value >= 0) & (value <= 100), value, UNKNOWN)
    else:
        data = np.full(shade.shape, UNKNOWN, dtype=np.int16)
        if meta.mode == "scale":
            between = np.rint(
                (occ - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh) * 100.0
            )
            data = between.astype(np.int16)
        data = np.where(occ > meta.occupied_thresh, OCCUPIED, data)
        data = np.where(occ < meta.free_thresh, FREE, data)
        if meta.mode == "scale" and opaque is not None:
            data = np.where(opaque, data, UNKNOWN)
    data = np.clip(data, -1, 100).astype(np.int8)
    return OccupancyGrid(np.flipud(data), meta.resolution, meta.origin[:2])


def _read_image(meta: MapMetadata, where: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Brightness (0..1) and opacity of the map image, channels averaged as map_server does."""
    from PIL import Image, UnidentifiedImageError

    path = meta.image
    if not path.is_file():
        raise InputError(f"{where}: image file {str(path)!r} not found")
    limit = int(env_limit("MRTA_MAX_MAP_PIXELS"))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            opened_ = Image.open(path)
        with opened_ as opened:
            width, height = opened.size  # from the header: nothing decoded yet
            if width * height > limit:
                raise InputError(
                    f"{where}: image {str(path)!r} has {width} x {height} = {width * height} "
                    f"pixels, more than the limit of {limit} (set MRTA_MAX_MAP_PIXELS to raise it)"
                )
            opened.load()
            img: Image.Image = opened
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
                mode = img.mode
            if mode == "1":
                img = img.convert("L")
                mode = "L"
            if mode not in ("L", "LA", "RGB", "RGBA", "I;16", "I;16B", "I"):
                raise InputError(f"{where}: image {str(path)!r} has unsupported mode {mode!r}")
            pixels = np.asarray(img)
    except Image.DecompressionBombError:  # Pillow's own cap, above ours by default
        raise InputError(
            f"{where}: image {str(path)!r} has more than {2 * (Image.MAX_IMAGE_PIXELS or 0)} "
            f"pixels, more than the limit of {limit} (MRTA_MAX_MAP_PIXELS)"
        ) from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise InputError(f"{where}: cannot read image {str(path)!r}: {exc}") from None
    if mode in ("I;16", "I;16B", "I"):
        return pixels.astype(float) / 65535.0, None
    pixels = pixels.astype(float) / 255.0
    if mode == "L":
        return pixels, None
    has_alpha = mode in ("LA", "RGBA")
    colour = pixels[..., :-1] if has_alpha else pixels
    if mode == "LA":
        colour = np.repeat(colour, 3, axis=-1)
    if has_alpha and meta.mode == "trinary":
        # nav2_map_server averages the opacity in with the colours in trinary mode.
        return (colour.sum(axis=-1) + pixels[..., -1]) / 4.0, None
    opaque = pixels[..., -1] >= 1.0 if has_alpha else None
    return colour.mean(axis=-1), opaque


def _check_bracket_depth(text: str, where: str) -> None:
    """Refuse YAML whose ``[`` / ``{`` nest deeper than :data:`~mrta.limits.MAX_NESTING`.

    PyYAML's parser recurses once per level and takes seconds to fail on a
    few thousand; this counts the brackets first (it over-counts brackets in
    quoted strings, which map files do not nest).
    """
    depth = deepest = 0
    for ch in re.sub(r"[^\[\]{}]", "", text):
        depth = depth + 1 if ch in "[{" else max(depth - 1, 0)
        deepest = max(deepest, depth)
    if deepest > MAX_NESTING:
        raise InputError(f"{where} is nested more than {MAX_NESTING} levels deep")


def read_map(path: str | Path) -> OccupancyGrid:
    """Read a ROS ``map_server`` map (YAML + image).

    Raises
    ------
    InputError
        If the YAML is unreadable or malformed, a field is missing or wrong,
        the image is missing or unreadable, or the origin is rotated.

    Examples
    --------
    >>> g = read_map(DEFAULT_MAP_PATH)
    >>> g.resolution, g.bounds
    (0.05, (-0.5, 10.5, -0.5, 15.5))
    """
    path = Path(path)
    where = f"map {str(path)!r}"
    text = read_text(path, "map")
    _check_bracket_depth(text, where)
    try:
        doc = yaml.load(text, Loader=_MapYamlLoader)
    except InputError as exc:  # a duplicate key
        raise InputError(f"{where}: {exc}") from None
    except RecursionError:
        raise InputError(f"{where} is nested too deeply to be read") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        raise InputError(f"{where} is not valid YAML: {problem}{at}") from None
    check_nesting(doc, where)
    meta = metadata_from_dict(doc, where, path.parent)
    shade, opaque = _read_image(meta, where)
    return grid_from_pixels(shade, opaque, meta)


def write_map(grid: OccupancyGrid, path: str | Path, *, image_format: str = "pgm") -> Path:
    """Write ``grid`` as a ``map_server`` YAML file and an image beside it.

    A grid holding only free, occupied and unknown cells is written in
    ``trinary`` mode (free 254, occupied 0, unknown 205, thresholds
    0.65/0.196, as ROS map_saver does); any other grid in ``raw`` mode (the
    pixel is the cell value, 255 for unknown). Both read back exactly.

    Parameters
    ----------
    grid
        The map.
    path
        The YAML file; the image gets the same name with ``image_format``'s suffix.
    image_format
        ``"pgm"`` or ``"png"``.

    Returns
    -------
    Path
        The image file written.
    """
    from PIL import Image

    if image_format not in ("pgm", "png"):
        raise InputError(f"image format must be 'pgm' or 'png', got {image_format!r}")
    path = Path(path)
    image_path = path.with_suffix("." + image_format)
    data = np.flipud(np.asarray(grid.data, dtype=np.int16))
    trinary = bool(np.isin(data, (FREE, OCCUPIED, UNKNOWN)).all())
    if trinary:
        pixels = np.select([data == FREE, data == OCCUPIED], [254, 0], 205)
    else:
        pixels = np.where(data == UNKNOWN, 255, data)
    image = Image.fromarray(pixels.astype(np.uint8))
    write_with(image_path, "map image", image.save)
    x0, y0 = grid.origin
    doc = {
        "image": image_path.name,
        "mode": "trinary" if trinary else "raw",
        "resolution": grid.resolution,
        "origin": [x0, y0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    write_file(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None), "map")
    return image_path


def default_map() -> OccupancyGrid:
    """The embedded warehouse map of the paper's scenario.

    11 m x 16 m at 0.05 m cells with origin (-0.5, -0.5), so that the paper's
    10 m x 15 m area (0..10 m x 0..15 m) lies inside it with the robots'
    starts (0, 0), (5, 0), (0, 4), which sit on that area's border, in free
    space (0.4 m from the nearest wall): outer walls, two blocks of five
    shelf racks with 1.2 m aisles, a partition with two 1.2 m doorways across
    the middle, an office in the top-right corner with a 0.8 m door, and two
    pillars. Inflated by the default 0.105 m (a 0.15 m band along each wall,
    see :func:`inflate`), its free space is one connected region.
    """
    return read_map(DEFAULT_MAP_PATH)


def load_map(spec: str | Path) -> OccupancyGrid:
    """A map by path, or the embedded one for ``"default"`` (as the CLI's ``--map``)."""
    if str(spec) == "default":
        return default_map()
    return read_map(spec)
