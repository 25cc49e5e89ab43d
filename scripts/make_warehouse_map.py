"""Build the embedded default map, src/mrta/data/warehouse.yaml + warehouse.pgm.

An 11 m x 16 m warehouse at 0.05 m cells with origin (-0.5, -0.5): the paper's
10 m x 15 m area (0..10 x 0..15 m) lies inside, and the paper's robot starts
(0, 0), (5, 0) and (0, 4), which sit on that area's border, are 0.4 m or more
from every wall. Contents (x and y ranges in metres):

- outer walls 0.1 m thick along the map border;
- two blocks of five shelf racks, 0.6 m x 4.5 m, with 1.2 m aisles:
  racks at x = 1.4, 3.2, 5.0, 6.8, 8.6 (+0.6), y 2.0..6.5 and 8.5..13.0;
- a partition across the middle, y 7.45..7.55, with doorways at x 0.0..1.2
  and 5.8..7.0, so the two shelf blocks connect only through them;
- an office in the top-right corner (x 7.6..10.4, y 13.8..15.4) with a door
  at x 8.6..9.4;
- two pillars, 0.3 m x 0.3 m, at (7.5, 1.0) and (2.6, 14.2).

Usage::

    PYTHONPATH=src python scripts/make_warehouse_map.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrta.maps import OccupancyGrid, write_map

RESOLUTION = 0.05
ORIGIN = (-0.5, -0.5)
SIZE = (11.0, 16.0)

# (x_min, x_max, y_min, y_max) in metres.
WALLS = [
    (-0.5, 10.5, -0.5, -0.4),
    (-0.5, 10.5, 15.4, 15.5),
    (-0.5, -0.4, -0.5, 15.5),
    (10.4, 10.5, -0.5, 15.5),
    # Partition with doorways at x 0.0..1.2 and 5.8..7.0.
    (-0.4, 0.0, 7.45, 7.55),
    (1.2, 5.8, 7.45, 7.55),
    (7.0, 10.4, 7.45, 7.55),
    # Office: west wall and south wall with a door at x 8.6..9.4.
    (7.6, 7.7, 13.8, 15.4),
    (7.6, 8.6, 13.8, 13.9),
    (9.4, 10.4, 13.8, 13.9),
]
RACKS = [
    (x, x + 0.6, y0, y1)
    for x in (1.4, 3.2, 5.0, 6.8, 8.6)
    for (y0, y1) in ((2.0, 6.5), (8.5, 13.0))
]
PILLARS = [(7.35, 7.65, 0.85, 1.15), (2.45, 2.75, 14.05, 14.35)]


def build() -> OccupancyGrid:
    """The warehouse as an occupancy grid."""
    width = round(SIZE[0] / RESOLUTION)
    height = round(SIZE[1] / RESOLUTION)
    blocked = np.zeros((height, width), dtype=bool)
    for x0, x1, y0, y1 in WALLS + RACKS + PILLARS:
        c0 = round((x0 - ORIGIN[0]) / RESOLUTION)
        c1 = round((x1 - ORIGIN[0]) / RESOLUTION)
        r0 = round((y0 - ORIGIN[1]) / RESOLUTION)
        r1 = round((y1 - ORIGIN[1]) / RESOLUTION)
        blocked[r0:r1, c0:c1] = True
    return OccupancyGrid.from_blocked(blocked, RESOLUTION, ORIGIN)


def main() -> None:
    """Write the map into the package data folder."""
    out = Path(__file__).resolve().parents[1] / "src" / "mrta" / "data" / "warehouse.yaml"
    image = write_map(build(), out)
    print(f"wrote {out} and {image}")


if __name__ == "__main__":
    main()
