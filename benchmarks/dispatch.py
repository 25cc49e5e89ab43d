"""Online dispatch: delivery time of every policy against the offered load.

Two fleets: the paper's 3 robots in 10 m x 15 m (straight-line distances)
and 10 robots on the embedded warehouse map (paths around the shelves).
Tasks arrive as a Poisson stream (``mrta generate --scenario stream``) at an
offered load of 50, 80 and 95 % of the fleet's capacity, and every policy
plays the same streams with exact kinematic execution.

Capacity: a task costs a robot an empty leg and a loaded leg; both are taken
as the mean distance between two random task points (drop-off to pickup and
pickup to drop-off, measured on the map for the warehouse), driven at the
robot's speed. The fleet serves ``num_robots / task time`` tasks per second;
``load * capacity`` is the arrival rate. (Policies that pick near pickups
drive shorter empty legs, so the real utilisation is lower than the load.)

Usage::

    python benchmarks/dispatch.py                       # both fleets, 5 seeds
    python benchmarks/dispatch.py --fleets paper --seeds 2 --duration 600
    python benchmarks/dispatch.py --replan-iterations 20 --csv runs.csv

Prints, per fleet, load and policy, the mean over seeds of the mean and p95
delivery time (drop-off - release), the distance driven, the re-plan latency
p95 (largest over seeds) and lost tasks; writes a plot of the mean delivery
time against the load, one line per policy (``--plot``).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mrta.dispatch import POLICIES, Dispatcher, KinematicFleet
from mrta.dispatch.run import run_dispatch
from mrta.dispatch.scenario import DynamicInstance, stream_scenario
from mrta.maps import FreeSpace, default_map

FLEETS = ("paper", "warehouse")
LOADS = (0.5, 0.8, 0.95)


def _space(fleet: str) -> FreeSpace | None:
    return default_map().inflate() if fleet == "warehouse" else None


def _robots(fleet: str) -> int:
    return 10 if fleet == "warehouse" else 3


def task_time(fleet: str, space: FreeSpace | None, speed: float = 0.22) -> float:
    """Seconds of one task at capacity: two mean random-pair distances at ``speed``."""
    from mrta.costs import euclidean_costs
    from mrta.geodesic import geodesic_costs

    sample = stream_scenario(1.0, 300.0, seed=12345, num_robots=_robots(fleet), grid=space)
    p = sample.problem
    c = euclidean_costs(p) if space is None else geodesic_costs(p, space)
    off = ~np.eye(p.num_tasks, dtype=bool)
    empty = float(np.mean(c.T[off][np.isfinite(c.T[off])]))
    loaded = float(np.mean(c.L))
    return (empty + loaded) / speed


def run_one(
    inst: DynamicInstance, policy: str, space: FreeSpace | None, args: argparse.Namespace
) -> dict[str, Any]:
    """One dispatch run; its metrics."""
    d = Dispatcher(
        inst.problem.robots,
        policy=policy,
        replan_budget=args.replan_budget,
        replan_iterations=args.replan_iterations,
        costs=space,
        seed=args.solver_seed,
        batch_window=args.batch_window,
    )
    paths: Callable[[Any, Any], Any] | None = None
    if space is not None:
        from mrta.geodesic import shortest_path

        def paths(a: Any, b: Any) -> Any:
            return shortest_path(space, a, b)

    t0 = time.perf_counter()
    run = run_dispatch(inst, d, KinematicFleet(d, paths=paths))
    m = run.metrics()
    m["wall_s"] = time.perf_counter() - t0
    return m


def main() -> None:
    """Run the grid and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fleets", default=",".join(FLEETS))
    ap.add_argument("--loads", default=",".join(map(str, LOADS)))
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--duration", type=float, default=1200.0, help="seconds of arrivals")
    ap.add_argument("--failures", type=int, default=0, help="robots failing once per run")
    ap.add_argument("--replan-budget", type=float, default=0.2)
    ap.add_argument("--replan-iterations", type=int, default=None)
    ap.add_argument("--batch-window", type=float, default=30.0)
    ap.add_argument("--solver-seed", type=int, default=0)
    ap.add_argument("--plot", default="dispatch_delivery.png")
    ap.add_argument("--csv", default=None, help="write one row per run")
    args = ap.parse_args()
    fleets = args.fleets.split(",")
    loads = [float(x) for x in args.loads.split(",")]
    policies = args.policies.split(",")
    rows: list[dict[str, Any]] = []
    for fleet in fleets:
        space = _space(fleet)
        n = _robots(fleet)
        tt = task_time(fleet, space)
        print(f"{fleet}: {n} robots, task time at capacity {tt:.1f} s -> {n / tt:.4f} tasks/s")
        for load in loads:
            rate = load * n / tt
            for seed in range(args.seeds):
                inst = stream_scenario(
                    rate, args.duration, seed, num_robots=n, grid=space, failures=args.failures
                )
                for policy in policies:
                    m = run_one(inst, policy, space, args)
                    rows.append({"fleet": fleet, "load": load, "seed": seed, "policy": policy, **m})
                    lat = m["replan_latency_s"]["p95"]
                    print(
                        f"  load {load:.2f} seed {seed} {policy:<12} tasks {m['num_tasks']:4d} "
                        f"mean {m['mean_delivery_s']:7.1f} s  p95 {m['p95_delivery_s']:7.1f} s  "
                        f"latency p95 {lat if lat is not None else 0:.3f} s  "
                        f"wall {m['wall_s']:.1f} s",
                        flush=True,
                    )
    print()
    print(_table(rows, fleets, loads, policies))
    if args.csv:
        _write_csv(rows, args.csv)
        print(f"runs written to {args.csv}")
    _plot(rows, fleets, loads, policies, args.plot)
    print(f"plot written to {args.plot}")


def _table(
    rows: list[dict[str, Any]], fleets: list[str], loads: list[float], policies: list[str]
) -> str:
    head = (
        "| fleet | load | policy | mean delivery (s) | p95 delivery (s) | vs nearest-idle "
        "| distance (m) | re-plan p95 (s) | lost |"
    )
    out = [head, "|" + "---|" * 9]
    for fleet in fleets:
        for load in loads:
            base = _mean(rows, fleet, load, "nearest-idle", "mean_delivery_s")
            for policy in policies:
                sel = [
                    r for r in rows if (r["fleet"], r["load"], r["policy"]) == (fleet, load, policy)
                ]
                if not sel:
                    continue
                mean = _mean(rows, fleet, load, policy, "mean_delivery_s")
                p95 = _mean(rows, fleet, load, policy, "p95_delivery_s")
                dist = _mean(rows, fleet, load, policy, "total_distance_m")
                lats = [r["replan_latency_s"]["p95"] for r in sel if r["replan_latency_s"]["p95"]]
                lat = f"{max(lats):.3f}" if lats else "-"
                ratio = f"{mean / base:.2f}" if base else "-"
                lost = sum(r["lost_tasks"] for r in sel)
                out.append(
                    f"| {fleet} | {load:.2f} | {policy} | {mean:.1f} | {p95:.1f} | {ratio} "
                    f"| {dist:.0f} | {lat} | {lost} |"
                )
    return "\n".join(out)


def _mean(rows: list[dict[str, Any]], fleet: str, load: float, policy: str, key: str) -> float:
    vals = [r[key] for r in rows if (r["fleet"], r["load"], r["policy"]) == (fleet, load, policy)]
    return statistics.fmean(vals) if vals else float("nan")


def _write_csv(rows: list[dict[str, Any]], path: str) -> None:
    keys = ["fleet", "load", "seed", "policy", "num_tasks", "num_delivered", "lost_tasks",
            "mean_delivery_s", "p95_delivery_s", "mean_wait_s", "makespan_s",
            "total_distance_m", "num_replans", "num_reassignments", "wall_s"]  # fmt: skip
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([*keys, "replan_latency_p95_s"])
        for r in rows:
            w.writerow([r[k] for k in keys] + [r["replan_latency_s"]["p95"]])


def _plot(
    rows: list[dict[str, Any]],
    fleets: list[str],
    loads: list[float],
    policies: list[str],
    path: str,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(fleets), figsize=(5 * len(fleets), 4), squeeze=False)
    for ax, fleet in zip(axes[0], fleets, strict=True):
        for policy in policies:
            ys = [_mean(rows, fleet, load, policy, "mean_delivery_s") for load in loads]
            ax.plot([100 * x for x in loads], ys, marker="o", label=policy)
        ax.set_title(f"{fleet} ({_robots(fleet)} robots)")
        ax.set_xlabel("offered load (% of fleet capacity)")
        ax.set_ylabel("mean delivery time (s)")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
