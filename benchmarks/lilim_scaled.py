"""Li & Lim-like PDPTW instances of any size, built the way Li & Lim built theirs.

Li & Lim (ICTAI 2001) made their pickup-and-delivery instances from VRPTW
solutions: they took the routes of a good solution of a Solomon (100
customers) or Gehring & Homberger (200 to 1000) instance and paired the
customers of each route, the earlier one becoming the pickup, so that the
solution stays feasible. We have no 200- or 400-customer files (and no
Gehring & Homberger instances), so this script makes both steps itself:

1. **customers** in the three Solomon layouts: ``c`` (clusters, service 90),
   ``r`` (uniform, service 10), ``rc`` (half each, service 10), on a square
   whose side grows as ``sqrt(n / 100)`` (Solomon's 100 x 100 for ``c``,
   70 x 70 for ``r`` and ``rc``), the depot in the middle; the horizon of
   Solomon's classes scaled the same way (type 1, short: 1236 / 230 / 240;
   type 2, long: 3390 / 1000 / 960);
2. **routes**: a randomised nearest-neighbour tour per vehicle from the
   depot, as long as it is back before the horizon (so the horizon, as in
   Solomon's classes, sets how many customers a vehicle can serve: about 10
   for type 1, 30 to 50 for type 2);
3. **windows** around each customer's arrival time on its route (width
   about 60 / 20 / 30 for type 1, 160 / 120 / 120 for type 2, times a random
   factor of 0.5 to 2, a quarter of the customers with four times that),
   so that the route arrives inside every window;
4. **pairs**: along each route, a customer either opens a request (a pickup,
   demand 10 to 40) or closes one of the requests open on board (chosen at
   random, so that requests interleave), keeping the load under the
   capacity (200 for type 1, 700 for ``c`` type 2, 1000 for ``r``/``rc``
   type 2, as Li & Lim).

The routes of step 2 are a feasible solution of the instance by
construction; they are written beside it (``NAME.construction.sol``, node
ids as SINTEF's format) and their vehicle count is an upper bound on the
fewest vehicles (it is not a best-known value: nobody has searched these
instances). Run::

    PYTHONPATH=src python benchmarks/lilim_scaled.py --size 200 --out DIR [--seed 0]

writes the six classes (``lc1``, ``lc2``, ``lr1``, ``lr2``, ``lrc1``,
``lrc2``; files ``lc1_2_1.txt`` ... as Li & Lim's own 200-customer names,
``_4_`` for 400) and ``construction.csv``, then checks each file with
:func:`mrta.lilim.check_solution` and prints a table. The files are then a
folder for ``mrta bench lilim DIR --peers``.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from mrta.lilim import check_solution, format_sol, parse_lilim

#: Per class: side of the square for 100 customers, horizon (type 1, type 2), service time.
LAYOUTS = {
    "c": (100.0, (1236.0, 3390.0), 90.0),
    "r": (70.0, (230.0, 1000.0), 10.0),
    "rc": (70.0, (240.0, 960.0), 10.0),
}
#: Per class: window width for 100 customers (type 1, type 2).
WIDTHS = {"c": (60.0, 160.0), "r": (20.0, 120.0), "rc": (30.0, 120.0)}
#: Per class: capacity (type 1, type 2).
CAPACITIES = {"c": (200.0, 700.0), "r": (200.0, 1000.0), "rc": (200.0, 1000.0)}


def _points(layout: str, n: int, side: float, rng: np.random.Generator) -> np.ndarray:
    """Integer customer coordinates in the Solomon layouts."""

    def clustered(k: int) -> np.ndarray:
        centres = rng.uniform(0.1 * side, 0.9 * side, size=(max(2, k // 10), 2))
        which = rng.integers(len(centres), size=k)
        return centres[which] + rng.normal(0.0, 0.04 * side, size=(k, 2))

    if layout == "c":
        pts = clustered(n)
    elif layout == "r":
        pts = rng.uniform(0, side, size=(n, 2))
    else:
        half = n // 2
        pts = np.vstack([clustered(half), rng.uniform(0, side, size=(n - half, 2))])
    return np.clip(np.rint(pts), 0, side)


def _routes(
    pts: np.ndarray, depot: np.ndarray, horizon: float, service: float, rng: np.random.Generator
) -> tuple[list[list[int]], list[list[float]]]:
    """Nearest-neighbour routes (one of the 3 nearest at random), each of an even length.

    Returns the customers of each route and their arrival (= service start) times.
    """
    n = len(pts)
    left = np.ones(n, bool)
    routes: list[list[int]] = []
    times: list[list[float]] = []
    back = np.hypot(*(pts - depot).T)
    while left.any():
        route: list[int] = []
        arrive: list[float] = []
        pos, t = depot, 0.0
        while True:
            cand = np.flatnonzero(left)
            if len(cand) == 0:
                break
            d = np.hypot(*(pts[cand] - pos).T)
            ok = t + d + service + back[cand] <= horizon
            if not ok.any():
                break
            cand, d = cand[ok], d[ok]
            near = np.argsort(d)[:3]
            k = near[rng.integers(len(near))]
            j = int(cand[k])
            t += float(d[k])
            route.append(j)
            arrive.append(t)
            t += service
            pos = pts[j]
            left[j] = False
        if len(route) % 2:  # an odd route gives its last customer back
            left[route.pop()] = True
            arrive.pop()
        if not route:
            raise ValueError("a customer cannot be paired within the horizon (try another seed)")
        routes.append(route)
        times.append(arrive)
    return routes, times


def make_instance(
    layout: str, kind: int, n: int, seed: int, name: str
) -> tuple[str, list[list[int]]]:
    """The text of one instance and its construction routes (node ids, depot left out).

    Parameters
    ----------
    layout
        ``"c"``, ``"r"`` or ``"rc"``.
    kind
        1 (short horizon) or 2 (long horizon).
    n
        Customers (even): ``n / 2`` requests.
    seed
        Seed of the generator.
    name
        Instance name (for error messages).
    """
    if n < 2 or n % 2:
        raise ValueError(f"the number of customers must be even and >= 2, got {n}")
    rng = np.random.default_rng(seed)
    scale = math.sqrt(n / 100)
    side100, horizons, service = LAYOUTS[layout]
    side = side100 * scale
    horizon = float(round(horizons[kind - 1] * scale))
    width = WIDTHS[layout][kind - 1] * scale
    cap = CAPACITIES[layout][kind - 1]
    depot = np.array([round(side / 2), round(side / 2)], float)
    pts = _points(layout, n, side, rng)
    routes, times = _routes(pts, depot, horizon, service, rng)
    ids = rng.permutation(n) + 1  # customer j is node ids[j]
    earliest = np.zeros(n)
    latest = np.zeros(n)
    demand = np.zeros(n)
    partner = np.zeros(n, int)
    is_pickup = np.zeros(n, bool)
    back = np.hypot(*(pts - depot).T)
    for route, arrive in zip(routes, times, strict=True):
        for j, a in zip(route, arrive, strict=True):
            w = width * rng.uniform(0.5, 2.0) * (4.0 if rng.random() < 0.25 else 1.0)
            lo = max(0.0, math.floor(a - rng.random() * w))
            hi = min(lo + math.ceil(w), math.floor(horizon - service - back[j]))
            earliest[j], latest[j] = lo, max(hi, math.ceil(a))
        on_board: list[int] = []
        load = 0.0
        for k, j in enumerate(route):
            remaining = len(route) - k
            must_close = len(on_board) >= remaining
            can_open = not must_close and cap - load >= 10
            if on_board and (must_close or not can_open or rng.random() < 0.5):
                p = on_board.pop(int(rng.integers(len(on_board))))
                partner[p], partner[j] = j, p
                demand[j] = -demand[p]
                load -= demand[p]
            else:
                demand[j] = float(rng.integers(10, int(min(40, cap - load)) + 1))
                is_pickup[j] = True
                load += demand[j]
                on_board.append(j)
    order = np.argsort(ids)
    lines = [
        f"{max(25, n // 4)}\t{cap:g}\t1",
        f"0\t{depot[0]:g}\t{depot[1]:g}\t0\t0\t{horizon:g}\t0\t0\t0",
    ]
    for j in order:
        pick = 0 if is_pickup[j] else int(ids[partner[j]])
        deliv = int(ids[partner[j]]) if is_pickup[j] else 0
        lines.append(
            f"{ids[j]}\t{pts[j, 0]:g}\t{pts[j, 1]:g}\t{demand[j]:g}\t{earliest[j]:g}\t"
            f"{latest[j]:g}\t{service:g}\t{pick}\t{deliv}"
        )
    sol = [[int(ids[j]) for j in route] for route in routes]
    return "\n".join(lines) + "\n", sol


def main() -> None:
    """Write one instance per class and print the construction's vehicles and distance."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=200, help="customers per instance (even)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-class", type=int, default=1, help="instances per class")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    tag = args.size // 100
    rows = []
    for cls in ("lc1", "lc2", "lr1", "lr2", "lrc1", "lrc2"):
        layout, kind = cls[1:-1], int(cls[-1])
        for k in range(1, args.per_class + 1):
            name = f"{cls}_{tag}_{k}"
            seed = args.seed * 1000 + 17 * k + len(rows)
            text, sol = make_instance(layout, kind, args.size, seed, name)
            (args.out / f"{name}.txt").write_text(text)
            (args.out / f"{name}.construction.sol").write_text(
                format_sol(sol, name, "lilim_scaled.py construction")
            )
            check = check_solution(parse_lilim(text, name), sol)
            if not check.is_feasible:
                raise SystemExit(f"{name}: construction infeasible: {check.errors[0]}")
            rows.append((name, check.num_vehicles, round(check.distance, 2)))
    with open(args.out / "construction.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["instance", "vehicles", "distance"])
        w.writerows(rows)
    print(f"{'instance':<12} {'vehicles':>8} {'distance':>10}  (construction, feasible)")
    for name, v, d in rows:
        print(f"{name:<12} {v:>8} {d:>10.2f}")


if __name__ == "__main__":
    main()
