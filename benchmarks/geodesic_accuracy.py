"""Accuracy of grid geodesics against maps whose shortest paths are known exactly.

Compares, on 0.05 m cells:

- ``mrta`` fast marching (``mrta.geodesic``), with and without the exact
  line-of-sight shortcut;
- Dijkstra on the 8-connected grid without corner cutting
  (``scipy.sparse.csgraph.dijkstra``), the points snapped to their cell
  centres and the sub-cell remainders added, floored at the Euclidean distance;
- scikit-fmm second-order fast marching, if ``scikit-fmm`` is installed.

Maps (no inflation, so the free space is exactly the union of free cells):

- *open*: a 10 m x 6 m empty map; the truth is the straight line;
- *wall*: the same map with a wall x 4.9..5.1 m, y 0..4 m; source left of it,
  targets right of it; the truth wraps around the wall's top corners
  (4.9, 4.0) and (5.1, 4.0);
- *wall-c*: the same pairs against the path that wraps around the nearest
  free cell *centres* instead, (4.875, 4.025) and (5.125, 4.025): what a grid
  can resolve. The difference between the two rows is the obstacle's
  discretisation (half a cell at each corner), not the method's error.

Prints the relative error (geodesic / truth - 1) in percent over 10 sources
x 200 targets per map (pairs closer than 0.5 m left out; the same seed gives
the same points for every method).

Usage::

    python benchmarks/geodesic_accuracy.py
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from mrta.geodesic import _distances
from mrta.maps import OccupancyGrid

RES = 0.05
W_M, H_M = 10.0, 6.0


def grid_graph(blocked: np.ndarray) -> tuple[sparse.csr_matrix, np.ndarray]:
    """8-connected graph of the free cells (no corner cutting), edge lengths in cells."""
    H, W = blocked.shape
    free = ~blocked
    index = -np.ones((H, W), dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    rows, cols, lengths = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, c0 = np.nonzero(free)
        r1, c1 = r0 + dr, c0 + dc
        ok = (r1 < H) & (c1 >= 0) & (c1 < W)
        r0, c0, r1, c1 = r0[ok], c0[ok], r1[ok], c1[ok]
        ok = free[r1, c1]
        if dr and dc:
            ok &= free[r0, c1] & free[r1, c0]
        rows.append(index[r0[ok], c0[ok]])
        cols.append(index[r1[ok], c1[ok]])
        lengths.append(np.full(int(ok.sum()), np.hypot(dr, dc)))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(lengths)
    n = int(free.sum())
    g = sparse.csr_matrix((np.r_[w, w], (np.r_[r, c], np.r_[c, r])), shape=(n, n))
    return g, index


def dijkstra8(blocked: np.ndarray, src: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Snap-to-centre Dijkstra distances (metres), floored at the straight line."""
    g, index = grid_graph(blocked)

    def cell(p: np.ndarray) -> tuple[int, int]:
        return int(p[1] // RES), int(p[0] // RES)

    def centre(rc: tuple[int, int]) -> np.ndarray:
        return np.array([(rc[1] + 0.5) * RES, (rc[0] + 0.5) * RES])

    cs = cell(src)
    d = csgraph.dijkstra(g, directed=True, indices=[index[cs]])[0] * RES
    out = []
    for q in targets:
        cq = cell(q)
        out.append(np.linalg.norm(src - centre(cs)) + d[index[cq]] + np.linalg.norm(q - centre(cq)))
    return np.maximum(np.array(out), np.linalg.norm(targets - src, axis=1))


def skfmm_distances(blocked: np.ndarray, src: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """scikit-fmm (order 2) from a small disc around ``src``, bilinear at the targets."""
    import skfmm
    from scipy.ndimage import map_coordinates

    H, W = blocked.shape
    yy, xx = np.mgrid[0:H, 0:W]
    r0 = 2.0 * RES
    phi = np.hypot((xx + 0.5) * RES - src[0], (yy + 0.5) * RES - src[1]) - r0
    d = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=RES, order=2)
    field = np.ma.filled(d, np.nan) + r0
    # Bilinear interpolation at the targets (cell-centre coordinates).
    coords = np.vstack([targets[:, 1] / RES - 0.5, targets[:, 0] / RES - 0.5])
    vals = map_coordinates(np.nan_to_num(field, nan=1e9), coords, order=1, mode="nearest")
    return np.maximum(vals, np.linalg.norm(targets - src, axis=1))


def wall_truth(src: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Shortest path around the top of the wall x 4.9..5.1, y 0..4 (all points below y 4)."""
    a, b = np.array([4.9, 4.0]), np.array([5.1, 4.0])
    return np.linalg.norm(src - a) + 0.2 + np.linalg.norm(targets - b, axis=1)


def wall_centre_truth(src: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """As :func:`wall_truth`, wrapping around the free cell centres next to the corners."""
    a, b = np.array([4.875, 4.025]), np.array([5.125, 4.025])
    return np.linalg.norm(src - a) + 0.25 + np.linalg.norm(targets - b, axis=1)


def main() -> None:
    """Print the error table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    H, W = round(H_M / RES), round(W_M / RES)
    open_map = np.zeros((H, W), dtype=bool)
    wall_map = open_map.copy()
    wall_map[0:80, 98:102] = True  # x 4.9..5.1, y 0..4.0
    try:
        import skfmm  # noqa: F401

        have_skfmm = True
    except ImportError:
        have_skfmm = False
    methods = ["mrta FMM (no line of sight)", "mrta FMM (default)", "Dijkstra 8-connected"]
    if have_skfmm:
        methods.append("scikit-fmm order 2")
    print(f"relative error (%) of the geodesic distance, {RES} m cells, 10 x 200 pairs per map")
    print(f"{'map':<6} {'method':<28} {'mean':>7} {'p95':>7} {'max':>7} {'min':>7}")
    for name, blocked in (("open", open_map), ("wall", wall_map), ("wall-c", wall_map)):
        space = OccupancyGrid.from_blocked(blocked, RES).inflate(0.0)
        errors: dict[str, list[np.ndarray]] = {m: [] for m in methods}
        for _ in range(10):
            if name == "open":
                src = rng.random(2) * [W_M, H_M]
                tgt = rng.random((200, 2)) * [W_M, H_M]
                truth = np.linalg.norm(tgt - src, axis=1)
                keep = truth > 0.5
                tgt, truth = tgt[keep], truth[keep]
            else:
                src = rng.random(2) * [4.5, 3.5]
                tgt = np.column_stack([5.5 + rng.random(200) * 4.4, rng.random(200) * 3.5])
                truth = (wall_truth if name == "wall" else wall_centre_truth)(src, tgt)
            got = {
                methods[0]: _distances(space, src[None], tgt, exact_visible=False)[0],
                methods[1]: _distances(space, src[None], tgt)[0],
                methods[2]: dijkstra8(blocked, src, tgt),
            }
            if have_skfmm:
                got[methods[3]] = skfmm_distances(blocked, src, tgt)
            for m in methods:
                errors[m].append(100 * (got[m] / truth - 1))
        for m in methods:
            e = np.concatenate(errors[m])
            print(
                f"{name:<6} {m:<28} {e.mean():7.3f} {np.percentile(e, 95):7.3f} "
                f"{e.max():7.3f} {e.min():7.3f}"
            )


if __name__ == "__main__":
    main()
