"""Resident memory of ``mrta serve`` after requests at its caps, then many small ones.

Starts ``mrta serve`` in a subprocess on a free port of 127.0.0.1 and sends:

1. ``--big`` requests at the caps, two in flight: 1000-task paper instances
   on the default map (``GET /scenario?tasks=1000&map=default``), taking
   turns between ``POST /solve`` (on the map, ``--time-limit`` s) and ``POST
   /waypoints`` (the plan of the last solve, on the map); with ``--jobs``,
   as many ``POST /jobs`` at the caps as well, polled until done; with
   ``--fleets``, that many live fleets of 1000 tasks on the map;
2. ``--small`` small solves (10 tasks, greedy), eight in flight.

The table shows the server's resident memory (RSS, from ``/proc``; and what
``GET /health`` reports) at the start, after the first phase and at the
end, and the ratio end / after the first phase. The floor (issue 25): the
ratio is at most 1.5 with ``--big 20 --small 500``. Every answer must be a
200 (202, 201) whose plan does each task once; any other answer is counted
as an error and printed.

Usage::

    python benchmarks/serve_memory.py                        # 20 at the caps, 500 small
    python benchmarks/serve_memory.py --big 20 --small 500 --jobs 4 --fleets 2
"""

from __future__ import annotations

import argparse
import asyncio
import json
import time
from typing import Any

import httpx
from serve_load import free_port, rss_mib, start_server

from mrta.generate import paper_scenario
from mrta.problem import problem_to_dict


async def big_phase(
    url: str, instances: list[dict[str, Any]], num: int, time_limit: float, jobs: int
) -> list[str]:
    """``num`` requests at the caps, alternating /solve and /waypoints; ``jobs`` /jobs too."""
    errors: list[str] = []
    plans: dict[int, dict[str, Any]] = {}
    next_k = 0

    async def one(http: httpx.AsyncClient) -> None:
        nonlocal next_k
        while next_k < num:
            k = next_k
            next_k += 1
            inst = instances[(k // 2) % len(instances)]
            if k % 2 == 0 or (k // 2) not in plans:
                body = {"instance": inst, "map": "default", "time_limit": time_limit}
                r = await http.post("/solve", json=body)
                if r.status_code == 200:
                    plans[k // 2] = r.json()
                    done = [t for route in r.json()["routes"].values() for t in route]
                    if sorted(done) != sorted(t["id"] for t in inst["tasks"]):
                        errors.append(f"/solve {k}: the plan does not do every task once")
                else:
                    errors.append(f"/solve {k}: {r.status_code} {r.text[:160]}")
            else:
                body = {"instance": inst, "plan": plans[k // 2], "map": "default"}
                r = await http.post("/waypoints", json=body)
                if r.status_code != 200:
                    errors.append(f"/waypoints {k}: {r.status_code} {r.text[:160]}")

    async def job(http: httpx.AsyncClient, k: int) -> None:
        inst = instances[k % len(instances)]
        body = {"instance": inst, "map": "default", "time_limit": time_limit}
        r = await http.post("/jobs", json=body)
        if r.status_code != 202:
            errors.append(f"/jobs {k}: {r.status_code} {r.text[:160]}")
            return
        job_id = r.json()["id"]
        while True:
            await asyncio.sleep(0.5)
            state = (await http.get(f"/jobs/{job_id}")).json()
            if state["status"] in ("done", "failed", "cancelled"):
                if state["status"] != "done":
                    errors.append(f"/jobs {k}: {state['status']} {state['error']}")
                return

    async with httpx.AsyncClient(base_url=url, timeout=600) as http:
        await asyncio.gather(one(http), one(http), *(job(http, k) for k in range(jobs)))
    return errors


async def small_phase(url: str, num: int) -> list[str]:
    """``num`` greedy solves of 10-task instances, eight in flight."""
    bodies = [
        json.dumps({"instance": problem_to_dict(paper_scenario(10, s)), "solver": "greedy"})
        for s in range(50)
    ]
    errors: list[str] = []
    next_k = 0

    async def one(http: httpx.AsyncClient) -> None:
        nonlocal next_k
        while next_k < num:
            k = next_k
            next_k += 1
            r = await http.post(
                "/solve", content=bodies[k % 50], headers={"Content-Type": "application/json"}
            )
            if r.status_code != 200:
                errors.append(f"small /solve {k}: {r.status_code} {r.text[:160]}")

    async with httpx.AsyncClient(base_url=url, timeout=600) as http:
        await asyncio.gather(*(one(http) for _ in range(8)))
    return errors


def fleets_phase(url: str, instances: list[dict[str, Any]], num: int) -> list[str]:
    """``num`` live fleets of 1000 tasks on the default map, left paused."""
    errors = []
    for k in range(num):
        tasks = [
            {"pickup": t["pickup"], "dropoff": t["dropoff"]}
            for t in instances[k % len(instances)]["tasks"]
        ]
        r = httpx.post(
            f"{url}/fleets",
            json={"map": "default", "tasks": tasks, "replan_budget": 1.0},
            timeout=600,
        )
        if r.status_code != 201:
            errors.append(f"/fleets {k}: {r.status_code} {r.text[:160]}")
    return errors


def main() -> None:
    """Run the probe and print the RSS table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", type=int, default=20, help="requests at the caps (default 20)")
    ap.add_argument("--small", type=int, default=500, help="small solves after (default 500)")
    ap.add_argument("--jobs", type=int, default=0, help="POST /jobs at the caps too")
    ap.add_argument("--fleets", type=int, default=0, help="live fleets of 1000 tasks too")
    ap.add_argument("--time-limit", type=float, default=2.0, help="time_limit at the caps")
    ap.add_argument("--workers", type=int, default=2, help="server worker threads (default 2)")
    args = ap.parse_args()

    port = free_port()
    proc = start_server(port, args.workers, 64)
    url = f"http://127.0.0.1:{port}"
    rows: list[tuple[str, float, float | None, float]] = []

    def row(name: str, t0: float) -> None:
        health = httpx.get(f"{url}/health", timeout=30).json()
        reported = health.get("memory", {}).get("rss_mib")  # None from a server without it
        rows.append((name, rss_mib(proc.pid), reported, time.monotonic() - t0))

    errors: list[str] = []
    try:
        t0 = time.monotonic()
        instances = [
            httpx.get(f"{url}/scenario?tasks=1000&map=default&seed={s}", timeout=60).json()
            for s in range(3)
        ]
        row("start (3 scenarios read)", t0)
        errors += asyncio.run(big_phase(url, instances, args.big, args.time_limit, args.jobs))
        errors += fleets_phase(url, instances, args.fleets)
        what = f"{args.big} at the caps"
        what += f" + {args.jobs} jobs" if args.jobs else ""
        what += f" + {args.fleets} fleets" if args.fleets else ""
        row(f"after {what}", t0)
        errors += asyncio.run(small_phase(url, args.small))
        row(f"after {args.small} small solves", t0)
    finally:
        proc.terminate()
        proc.wait(timeout=60)
    print(f"mrta serve, {args.workers} workers; at the caps: 1000 tasks, default map,")
    print(f"time_limit {args.time_limit:g} s, /solve and /waypoints taking turns")
    print()
    print("| point | RSS (MiB, /proc) | RSS (MiB, /health) | elapsed (s) |")
    print("|---|---|---|---|")
    for name, rss, reported, secs in rows:
        shown = "-" if reported is None else f"{reported:.1f}"
        print(f"| {name} | {rss:.1f} | {shown} | {secs:.0f} |")
    ratio = rows[-1][1] / rows[1][1]
    print()
    print(f"end / after the caps: {ratio:.2f} (floor: <= 1.5); errors: {len(errors)}")
    for e in errors[:10]:
        print(f"  {e}")
    if errors or ratio > 1.5:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
