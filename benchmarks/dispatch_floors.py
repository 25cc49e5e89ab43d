"""The floors of online dispatch, measured: correctness, quality, latency, scale, determinism.

1. 3 robots (paper), ~80 % load, 40 tasks, robot r1 down for 200 s: every
   task delivered exactly once, no stop by r1 while it is down, release <=
   pickup <= drop-off, drop-off - pickup >= loaded leg at the robot's speed
   (every policy, every seed).
2. Same streams: ``replan`` mean delivery <= 0.85 x ``nearest-idle``'s and <=
   ``insertion``'s (per seed and over the seeds).
3. 20 robots, 200 open tasks, budget 0.2 s: re-plan latency p95 <= 0.25 s.
4. A 1000-task shift, 10 robots, 2 failures: zero lost tasks, under 2 minutes
   of wall time with kinematic execution (default settings).
5. Same seed with ``replan_iterations``: the same run apart from latencies.

Usage::

    python benchmarks/dispatch_floors.py              # all five, 10 seeds for 1-2
    python benchmarks/dispatch_floors.py --seeds 3 --skip-shift

Load: tasks arrive at ``load * num_robots / task time``, the task time being
two mean random-pair distances at 0.22 m/s (as in ``benchmarks/dispatch.py``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from typing import Any

import numpy as np

from mrta.costs import euclidean_costs
from mrta.dispatch import Dispatcher, KinematicFleet
from mrta.dispatch.run import RunResult, run_dispatch
from mrta.dispatch.scenario import DynamicInstance, FleetEvent, stream_scenario
from mrta.problem import Robot, Task


def capacity(num_robots: int, speed: float = 0.22) -> float:
    """Tasks per second the fleet serves at two mean random-pair legs per task (10 x 15 m)."""
    p = stream_scenario(1.0, 300.0, seed=12345, num_robots=num_robots).problem
    c = euclidean_costs(p)
    off = ~np.eye(p.num_tasks, dtype=bool)
    return num_robots * speed / (float(c.T[off].mean()) + float(c.L.mean()))


def violations(inst: DynamicInstance, run: dict[str, Any]) -> list[str]:
    """What breaks the correctness floor in ``run`` (empty: none)."""
    bad = []
    tasks = {t.id: t for t in inst.problem.tasks}
    speed = {r.id: r.speed for r in inst.problem.robots}
    drops = [s["task"] for s in run["stops"] if s["type"] == "dropoff"]
    if sorted(drops) != sorted(tasks):
        bad.append("not every task delivered exactly once")
    for t in run["tasks"]:
        if t["status"] != "delivered":
            bad.append(f"{t['id']} {t['status']}")
            continue
        if not t["release_s"] <= t["pickup_s"] + 1e-9 <= t["dropoff_s"] + 2e-9:
            bad.append(f"{t['id']}: times out of order")
        task = tasks[t["id"]]
        leg = math.dist(task.pickup, task.dropoff) / speed[t["robot"]]
        if t["dropoff_s"] - t["pickup_s"] < leg - 1e-6:
            bad.append(f"{t['id']}: loaded leg faster than the robot's speed")
    for r in run["robots"]:
        for down, up in r["failures"]:
            up = math.inf if up is None else up
            for s in run["stops"]:
                mine = s["robot"] == r["id"] and s["type"] in ("pickup", "dropoff")
                if mine and down - 1e-9 < s["time"] < up - 1e-9:
                    bad.append(f"{r['id']} stopped at {s['time']:.1f} s while down")
    return bad


def play(inst: DynamicInstance, policy: str, **kw: Any) -> RunResult:
    """One kinematic run."""
    d = Dispatcher(inst.problem.robots, policy=policy, **kw)
    return run_dispatch(inst, d, KinematicFleet(d))


def floors_1_2(seeds: int, load: float) -> None:
    """Correctness of every policy and replan's quality on 40-task streams with a failure."""
    rate = load * capacity(3)
    print(f"1-2. 3 robots, load {load:.0%} ({rate:.4f} tasks/s), 40 tasks, r1 down 200 s")
    ratios_ni, ratios_ins, bad_runs = [], [], 0
    for seed in range(seeds):
        base = stream_scenario(rate, 40 / rate, seed)
        at = round(float(np.random.default_rng(seed).uniform(100, 500)), 3)
        inst = DynamicInstance(
            base.problem, (FleetEvent(at, "r1", "fail"), FleetEvent(at + 200, "r1", "recover"))
        )
        mean = {}
        for policy in ("replan", "insertion", "nearest-idle", "batch"):
            run = play(inst, policy)
            bad = violations(inst, run.to_dict())
            bad_runs += bool(bad)
            mean[policy] = run.metrics()["mean_delivery_s"]
            if bad:
                print(f"   seed {seed} {policy}: {bad[:3]}")
        ratios_ni.append(mean["replan"] / mean["nearest-idle"])
        ratios_ins.append(mean["replan"] / mean["insertion"])
        print(
            f"   seed {seed}: {inst.problem.num_tasks} tasks, mean delivery replan "
            f"{mean['replan']:.1f} s, insertion {mean['insertion']:.1f} s, nearest-idle "
            f"{mean['nearest-idle']:.1f} s, batch {mean['batch']:.1f} s; replan/nearest-idle "
            f"{ratios_ni[-1]:.2f}, replan/insertion {ratios_ins[-1]:.2f}"
        )
    print(f"   floor 1: runs with a violation: {bad_runs} of {4 * seeds}")
    print(
        f"   floor 2: replan/nearest-idle mean {statistics.fmean(ratios_ni):.2f} "
        f"(<= 0.85 in {sum(r <= 0.85 for r in ratios_ni)} of {seeds} seeds); "
        f"replan/insertion mean {statistics.fmean(ratios_ins):.2f} "
        f"(<= 1 in {sum(r <= 1.0 for r in ratios_ins)} of {seeds} seeds)"
    )


def floor_3(events: int) -> None:
    """Re-plan latency with 20 robots and about 200 open tasks."""
    rng = np.random.default_rng(1)
    robots = [Robot(f"r{i}", tuple(rng.random(2) * [10, 15])) for i in range(20)]
    d = Dispatcher(robots, policy="replan", replan_budget=0.2)
    fleet = KinematicFleet(d)

    def task(k: int) -> Task:
        p = rng.random(4) * [10, 15, 10, 15]
        return Task(f"t{k}", (p[0], p[1]), (p[2], p[3]))

    d.release_many([task(k) for k in range(200)], 0.0)
    lat, open_counts = [], []
    for k in range(events):
        t = 2.0 * (k + 1)
        fleet.advance_to(t)
        lat.append(d.release(task(200 + k), t).latency_s)
        m = d.metrics()
        open_counts.append(m["num_open"] + m["num_assigned"])
    print(
        f"3. 20 robots, {min(open_counts)}-{max(open_counts)} open tasks, budget 0.2 s, "
        f"{events} releases: latency p50 {np.percentile(lat, 50):.3f} s, "
        f"p95 {np.percentile(lat, 95):.3f} s, max {max(lat):.3f} s"
    )


def floor_4(load: float) -> None:
    """A 1000-task shift with 10 robots and 2 failures, default settings."""
    rate = load * capacity(10)
    inst = stream_scenario(rate, 1000 / rate, seed=1, num_robots=10, failures=2)
    t0 = time.perf_counter()
    run = play(inst, "replan")
    wall = time.perf_counter() - t0
    m = run.metrics()
    print(
        f"4. shift: {m['num_tasks']} tasks, 10 robots, 2 failures, load {load:.0%}: "
        f"{m['num_delivered']} delivered, {m['lost_tasks']} lost, "
        f"{len(violations(inst, run.to_dict()))} violations, wall {wall:.1f} s, "
        f"re-plan p95 {m['replan_latency_s']['p95']:.3f} s"
    )


def floor_5(load: float) -> None:
    """Two runs with the same seed and iteration-bounded re-plans."""
    rate = load * capacity(3)
    inst = stream_scenario(rate, 60 / rate, seed=5, failures=1)
    runs = []
    for _ in range(2):
        data = play(inst, "replan", replan_iterations=20, seed=7).to_dict()
        data.pop("wall_s")
        data["metrics"].pop("replan_latency_s")
        runs.append(json.dumps(data, sort_keys=True))
    print(f"5. same seed, replan_iterations=20, {inst.problem.num_tasks} tasks: "
          f"runs identical apart from latencies: {runs[0] == runs[1]}")  # fmt: skip


def main() -> None:
    """Measure and print every floor."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--load", type=float, default=0.8)
    ap.add_argument("--events", type=int, default=60, help="releases timed for floor 3")
    ap.add_argument("--skip-shift", action="store_true", help="skip floor 4 (about a minute)")
    args = ap.parse_args()
    floors_1_2(args.seeds, args.load)
    floor_3(args.events)
    if not args.skip_shift:
        floor_4(args.load)
    floor_5(args.load)


if __name__ == "__main__":
    main()
