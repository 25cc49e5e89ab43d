"""Time and memory of the geodesic cost matrices on a 300 x 200 cell map.

The map is 15 m x 10 m at 0.05 m cells with six columns of shelf racks in two
rows (a warehouse); 50 robots and 100 or 1000 tasks are drawn uniformly in its
free space (inflated by 0.105 m). For each size, in a fresh process, it prints
the median wall time of ``mrta.geodesic.geodesic_costs`` over the repeats,
its CPU time (all threads; less sensitive than wall time to other
load on the machine), the peak memory traced by ``tracemalloc`` (numpy arrays made in Python) and
the growth of the process's peak resident memory (``ru_maxrss``, which also
covers the compiled kernels' work buffers), next to the size of the
matrices themselves. Compilation is done (and cached) before timing.

For comparison it times, on the 100-task case, one full search per pickup
with scipy's Dijkstra on the 8-connected grid and, if installed, with
scikit-fmm; both single-threaded, as they are.

Usage::

    python benchmarks/geodesic_speed.py              # 100 and 1000 tasks
    python benchmarks/geodesic_speed.py --repeats 5 --sizes 100,1000
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc

import numba
import numpy as np

from mrta.geodesic import geodesic_costs
from mrta.maps import FreeSpace, OccupancyGrid
from mrta.problem import Problem, Robot, Task

RES = 0.05
H, W = 200, 300
NUM_ROBOTS = 50


def warehouse_300x200() -> OccupancyGrid:
    """15 m x 10 m: border walls and two rows of six 0.6 m x 3 m racks."""
    blocked = np.zeros((H, W), dtype=bool)
    blocked[:2, :] = blocked[-2:, :] = blocked[:, :2] = blocked[:, -2:] = True
    for c0 in range(30, 270, 40):
        for r0 in (30, 110):
            blocked[r0 : r0 + 60, c0 : c0 + 12] = True
    return OccupancyGrid.from_blocked(blocked, RES)


def free_points(space: FreeSpace, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` points uniform in the free space."""
    out: list[np.ndarray] = []
    x0, x1, y0, y1 = space.grid.bounds
    while sum(len(o) for o in out) < k:
        cand = rng.random((4 * k, 2)) * [x1 - x0, y1 - y0] + [x0, y0]
        out.append(cand[space.free_mask(cand)])
    return np.concatenate(out)[:k]


def instance(space: FreeSpace, num_tasks: int, seed: int) -> Problem:
    """50 robots and ``num_tasks`` tasks in the free space."""
    rng = np.random.default_rng(seed)
    s = free_points(space, NUM_ROBOTS, rng)
    p = free_points(space, num_tasks, rng)
    d = free_points(space, num_tasks, rng)
    robots = [Robot(f"r{i}", tuple(s[i])) for i in range(NUM_ROBOTS)]
    tasks = [Task(f"t{j}", tuple(p[j]), tuple(d[j])) for j in range(num_tasks)]
    return Problem(tuple(robots), tuple(tasks), f"speed-{num_tasks}")


def run_one(num_tasks: int, repeats: int) -> dict[str, float]:
    """Measure one size in this process; returns the figures."""
    space = warehouse_300x200().inflate()
    problem = instance(space, num_tasks, seed=1)
    geodesic_costs(instance(space, 5, seed=2), space)  # compile / load the kernels
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    times, cpu = [], []
    tracemalloc.start()
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        costs = geodesic_costs(problem, space)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    matrices = costs.S.nbytes + costs.T.nbytes + costs.L.nbytes
    return {
        "time_s": statistics.median(times),
        "cpu_s": statistics.median(cpu),
        "traced_mib": peak / 2**20,
        "rss_growth_mib": (rss - base_rss) / 1024,
        "matrices_mib": matrices / 2**20,
        "free_cells": float((~space.blocked).sum()),
        "threads": float(numba.get_num_threads()),
    }


def baselines(num_tasks: int) -> dict[str, float]:
    """Seconds for one full single-threaded search per pickup with scipy / scikit-fmm."""
    from geodesic_accuracy import grid_graph  # the benchmark beside this one
    from scipy.sparse import csgraph

    space = warehouse_300x200().inflate()
    problem = instance(space, num_tasks, seed=1)
    graph, index = grid_graph(space.blocked)
    graph = graph * RES  # cells -> metres
    cells = np.floor(space.grid.to_cells(problem.pickups())).astype(np.int64)
    sources = index[cells[:, 1], cells[:, 0]]
    out = {}
    t0 = time.perf_counter()
    for a in range(0, len(sources), 50):  # chunks keep memory bounded
        csgraph.dijkstra(graph, directed=True, indices=sources[a : a + 50])
    out["dijkstra_s"] = time.perf_counter() - t0
    try:
        import skfmm
    except ImportError:
        return out
    yy, xx = np.mgrid[0:H, 0:W]
    t0 = time.perf_counter()
    for px, py in problem.pickups():
        phi = np.hypot((xx + 0.5) * RES - px, (yy + 0.5) * RES - py) - 2 * RES
        skfmm.distance(np.ma.MaskedArray(phi, space.blocked), dx=RES, order=2)
    out["skfmm_s"] = time.perf_counter() - t0
    return out


def main() -> None:
    """Run every size in a fresh process and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default="100,1000", help="task counts, comma-separated")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per size")
    parser.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--baseline", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args.one, args.repeats)))
        return
    if args.baseline is not None:
        print(json.dumps(baselines(args.baseline)))
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    print(
        f"geodesic matrices, {W} x {H} cells (0.05 m), {NUM_ROBOTS} robots, "
        f"median of {args.repeats} runs"
    )
    header = (
        f"{'tasks':>6} {'searches':>8} {'time (s)':>9} {'CPU (s)':>8} {'traced peak (MiB)':>18} "
        f"{'RSS growth (MiB)':>17} {'matrices (MiB)':>15} {'threads':>7}"
    )
    print(header)
    for m in sizes:
        res = subprocess.run(
            [sys.executable, __file__, "--one", str(m), "--repeats", str(args.repeats)],
            check=True,
            capture_output=True,
            text=True,
        )
        f = json.loads(res.stdout.strip().splitlines()[-1])
        print(
            f"{m:>6} {m:>8} {f['time_s']:>9.2f} {f['cpu_s']:>8.2f} {f['traced_mib']:>18.1f} "
            f"{f['rss_growth_mib']:>17.1f} {f['matrices_mib']:>15.1f} {int(f['threads']):>7}"
        )
    m0 = min(sizes)
    res = subprocess.run(
        [sys.executable, __file__, "--baseline", str(m0)],
        check=True,
        capture_output=True,
        text=True,
    )
    b = json.loads(res.stdout.strip().splitlines()[-1])
    print(f"\nfor comparison, {m0} single-threaded full searches (one per pickup), no sampling:")
    print(f"  scipy csgraph Dijkstra, 8-connected: {b['dijkstra_s']:.2f} s")
    if "skfmm_s" in b:
        print(f"  scikit-fmm, order 2:                {b['skfmm_s']:.2f} s")


if __name__ == "__main__":
    main()
