"""The cost and the promise of ``mrta serve --db``: task throughput, and a kill loop.

1. **Throughput.** For each round, ``mrta serve`` is started on a free port of
   127.0.0.1 once with a store file and once with ``--db :memory:`` (no
   store), one after the other in the same run; each gets a fresh fleet and
   ``--requests`` ``POST /fleets/{id}/tasks`` requests (one task each) from
   ``--clients`` concurrent clients. Prints requests/s and p50 / p99 latency
   per mode, and the ratio store / memory.
2. **Kill loop.** One store file; ``--kills`` times: start the server (the
   first time: create a fleet and start its shift, robots driving), let
   ``--clients`` clients add tasks for a random 0.5 to 2 s, read the fleet,
   send SIGKILL, restart on the same file and check that every task whose
   request got a 2xx answer is there (lost), that no task appears twice, and
   that every task seen delivered before the kill is still delivered.

Usage::

    python benchmarks/serve_durable.py                     # 2 rounds x 300 requests, 5 kills
    python benchmarks/serve_durable.py --requests 600 --clients 16 --kills 10
    python benchmarks/serve_durable.py --policy replan     # the default policy of a fleet
"""

from __future__ import annotations

import argparse
import asyncio
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

SRC = str(Path(__file__).resolve().parents[1] / "src")
ROBOTS = [
    {"id": "r0", "start": [0.5, 0.5], "speed": 1.0},
    {"id": "r1", "start": [8.0, 1.0], "speed": 1.0},
    {"id": "r2", "start": [4.0, 12.0], "speed": 1.0},
]


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def task(tid: str, k: int) -> dict[str, Any]:
    """A task inside the paper's 10 m x 15 m area, spread by ``k``."""
    return {"id": tid, "pickup": [1 + k % 8, 1 + k % 13], "dropoff": [9 - k % 7, 14 - k % 11]}


def start_server(db: str) -> tuple[subprocess.Popen[bytes], str]:
    """``mrta serve --db DB`` on a free port, once it answers /health; (process, url)."""
    port = free_port()
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("MRTA_SERVE_TOKEN", None)
    cmd = [sys.executable, "-m", "mrta", "serve", "--port", str(port), "--db", db]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"mrta serve --db {db} exited with code {proc.returncode}")
        try:
            if httpx.get(url + "/health", timeout=1).status_code == 200:
                return proc, url
        except httpx.TransportError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("mrta serve did not answer /health within 120 s")


def kill9(proc: subprocess.Popen[bytes]) -> None:
    """SIGKILL and reap."""
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()


def new_fleet(url: str, policy: str, **extra: Any) -> str:
    """A fleet of three robots, no map, ``policy``; its id."""
    body = {"robots": ROBOTS, "map": None, "policy": policy, **extra}
    r = httpx.post(url + "/fleets", json=body, timeout=60)
    r.raise_for_status()
    return str(r.json()["id"])


async def post_tasks(
    url: str, fleet: str, clients: int, requests: int | None, seconds: float | None, tag: str
) -> tuple[float, list[float], list[str], int]:
    """``clients`` concurrent clients add tasks: wall time, latencies, acknowledged ids, errors."""
    latencies: list[float] = []
    acked: list[str] = []
    errors = 0
    sent = 0
    end = None if seconds is None else time.monotonic() + seconds

    async def client(http: httpx.AsyncClient, c: int) -> None:
        nonlocal sent, errors
        k = 0
        while (requests is None or sent < requests) and (end is None or time.monotonic() < end):
            sent += 1
            tid = f"{tag}-{c}-{k}"
            t0 = time.perf_counter()
            try:
                r = await http.post(f"/fleets/{fleet}/tasks", json=task(tid, 7 * k + c))
            except httpx.HTTPError:
                errors += 1
                return
            latencies.append(time.perf_counter() - t0)
            if r.status_code == 201:
                acked.append(tid)
            else:
                errors += 1
            k += 1

    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=60) as http:
        t0 = time.perf_counter()
        await asyncio.gather(*(client(http, c) for c in range(clients)))
        wall = time.perf_counter() - t0
    return wall, latencies, acked, errors


def pct(values: list[float], q: float) -> float:
    """The ``q``-th percentile of ``values``, in milliseconds."""
    if not values:
        return float("nan")
    ordered = sorted(values)
    return 1000 * ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


def throughput(args: argparse.Namespace, folder: Path) -> None:
    """Table 1: requests/s with the store and without, same run, alternating."""
    print(
        f"## POST /fleets/{{id}}/tasks: {args.requests} requests, {args.clients} clients, "
        f"policy {args.policy}\n"
    )
    print("| round | store | req/s | p50 (ms) | p99 (ms) | errors |")
    print("|---:|---|---:|---:|---:|---:|")
    rates: dict[str, list[float]] = {"file": [], "memory": []}
    for k in range(args.rounds):
        for mode in ("memory", "file") if k % 2 == 0 else ("file", "memory"):
            db = ":memory:" if mode == "memory" else str(folder / f"throughput-{k}.db")
            proc, url = start_server(db)
            try:
                fleet = new_fleet(url, args.policy)
                wall, lat, acked, errors = asyncio.run(
                    post_tasks(url, fleet, args.clients, args.requests, None, f"r{k}")
                )
            finally:
                kill9(proc)
            rate = len(acked) / wall
            rates[mode].append(rate)
            name = "`--db :memory:`" if mode == "memory" else "file"
            print(
                f"| {k + 1} | {name} | {rate:.1f} | {pct(lat, 50):.1f} | {pct(lat, 99):.1f} "
                f"| {errors} |"
            )
    ratio = statistics.median(rates["file"]) / statistics.median(rates["memory"])
    print(
        f"\nmedian req/s: store {statistics.median(rates['file']):.1f}, "
        f"memory {statistics.median(rates['memory']):.1f}; store / memory = {ratio:.2f}\n"
    )


def kill_loop(args: argparse.Namespace, folder: Path) -> None:
    """Table 2: SIGKILL while clients write and robots drive; what the restart brings back."""
    rng = random.Random(args.seed)
    db = str(folder / "kill-loop.db")
    print(f"## kill loop: {args.kills} SIGKILLs, {args.clients} clients, shift running\n")
    print(
        "| kill | after (s) | acked | in fleet | lost | twice | delivered before | "
        "still delivered |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    fleet = None
    acked_all: list[str] = []
    total_lost = total_twice = total_undelivered = 0
    for k in range(args.kills):
        proc, url = start_server(db)
        try:
            if fleet is None:
                fleet = new_fleet(url, args.policy, speed=50)
            httpx.post(f"{url}/fleets/{fleet}/start", timeout=60).raise_for_status()
            seconds = rng.uniform(0.5, 2.0)
            _, _, acked, _ = asyncio.run(
                post_tasks(url, fleet, args.clients, None, seconds, f"k{k}")
            )
            seen = httpx.get(f"{url}/fleets/{fleet}", timeout=60).json()
        finally:
            kill9(proc)
        delivered = {t["id"] for t in seen["tasks"] if t["status"] == "delivered"}
        acked_all += acked
        proc, url = start_server(db)
        try:
            state = httpx.get(f"{url}/fleets/{fleet}", timeout=60).json()
        finally:
            kill9(proc)  # the next round starts it again
        ids = [t["id"] for t in state["tasks"]]
        now_delivered = {t["id"] for t in state["tasks"] if t["status"] == "delivered"}
        lost = len(set(acked_all) - set(ids))
        twice = len(ids) - len(set(ids))
        kept = len(delivered & now_delivered)
        total_lost += lost
        total_twice += twice
        total_undelivered += len(delivered) - kept
        print(
            f"| {k + 1} | {seconds:.2f} | {len(acked)} | {len(ids)} | {lost} | {twice} "
            f"| {len(delivered)} | {kept} |"
        )
    print(
        f"\ntotal: {len(acked_all)} tasks acknowledged, {total_lost} lost, {total_twice} twice, "
        f"{total_undelivered} delivered tasks no longer delivered\n"
    )


def main() -> None:
    """Print both tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=300, help="requests per mode and round")
    ap.add_argument("--clients", type=int, default=16, help="concurrent clients (default 16)")
    ap.add_argument("--rounds", type=int, default=2, help="rounds of the throughput table")
    ap.add_argument("--kills", type=int, default=5, help="SIGKILLs of the kill loop")
    ap.add_argument("--policy", default="insertion", help="fleet policy (default insertion)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill times")
    ap.add_argument("--skip", choices=["throughput", "kills"], help="leave one part out")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min)\n")
    with tempfile.TemporaryDirectory() as tmp:
        if args.skip != "throughput":
            throughput(args, Path(tmp))
        if args.skip != "kills":
            kill_loop(args, Path(tmp))
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")


if __name__ == "__main__":
    main()
