"""Load on ``POST /solve``: bounded concurrent clients against ``mrta serve`` on 127.0.0.1.

Starts ``mrta serve`` in a subprocess on a free port of 127.0.0.1, then for
each number of clients sends a fixed number of ``POST /solve`` requests on
paper instances (3 robots, ``--tasks`` tasks, the seed cycling over
``--instances`` instances), at most that many in flight at once, and stops.
A response counts as an error unless it is a 200 whose routes do every task
of the instance exactly once. Prints, per number of clients: requests/s,
p50 / p99 latency, errors and the server's resident memory before and after.

Usage::

    python benchmarks/serve_load.py                           # 1, 8, 32 clients, 2000 each
    python benchmarks/serve_load.py --solver aco --time-limit 0.05 --requests 400
    python benchmarks/serve_load.py --clients 32 --requests 2000 --workers 2
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

from mrta.generate import paper_scenario
from mrta.problem import problem_to_dict


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_mib(pid: int) -> float:
    """Resident memory of process ``pid`` in MiB (Linux /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def start_server(port: int, workers: int, max_queue: int) -> subprocess.Popen[bytes]:
    """``mrta serve`` on 127.0.0.1:port, once it answers /health."""
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("MRTA_SERVE_TOKEN", None)
    cmd = [sys.executable, "-m", "mrta", "serve", "--host", "127.0.0.1", "--port", str(port)]
    cmd += ["--workers", str(workers), "--max-queue", str(max_queue), "--db", ":memory:"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"mrta serve exited with code {proc.returncode}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/health", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("mrta serve did not answer /health within 60 s")


async def run_level(
    url: str, bodies: list[bytes], tasks: list[set[str]], clients: int, requests: int
) -> tuple[float, list[float], int, str]:
    """Send ``requests`` solves with ``clients`` in flight; wall time, latencies, errors."""
    latencies: list[float] = []
    errors = 0
    first_error = ""
    next_k = 0

    async def client(http: httpx.AsyncClient) -> None:
        nonlocal next_k, errors, first_error
        while next_k < requests:
            k = next_k
            next_k += 1
            t0 = time.perf_counter()
            try:
                r = await http.post(
                    "/solve",
                    content=bodies[k % len(bodies)],
                    headers={"Content-Type": "application/json"},
                )
                ok = r.status_code == 200
                if ok:
                    done = [t for route in r.json()["routes"].values() for t in route]
                    ok = len(done) == len(set(done)) and set(done) == tasks[k % len(tasks)]
                if not ok and not first_error:
                    first_error = f"{r.status_code}: {r.text[:200]}"
            except httpx.HTTPError as exc:
                ok = False
                first_error = first_error or f"{type(exc).__name__}: {exc}"
            latencies.append(time.perf_counter() - t0)
            errors += not ok

    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=120) as http:
        t0 = time.perf_counter()
        await asyncio.gather(*(client(http) for _ in range(clients)))
        wall = time.perf_counter() - t0
    return wall, latencies, errors, first_error


def main() -> None:
    """Print the load table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 8, 32])
    ap.add_argument("--requests", type=int, default=2000, help="requests per level")
    ap.add_argument("--tasks", type=int, default=10, help="tasks per instance (default 10)")
    ap.add_argument("--instances", type=int, default=50, help="distinct instances (seeds)")
    ap.add_argument("--solver", default="milp", help="solver of every request (default milp)")
    ap.add_argument("--time-limit", type=float, default=None, help="time_limit of each request")
    ap.add_argument("--workers", type=int, default=2, help="server worker threads (default 2)")
    ap.add_argument("--max-queue", type=int, default=64, help="server queue (default 64)")
    args = ap.parse_args()

    problems = [paper_scenario(args.tasks, seed) for seed in range(args.instances)]
    bodies = []
    for p in problems:
        body: dict[str, Any] = {"instance": problem_to_dict(p), "solver": args.solver}
        if args.time_limit is not None:
            body["time_limit"] = args.time_limit
        bodies.append(json.dumps(body).encode())
    tasks = [{t.id for t in p.tasks} for p in problems]

    port = free_port()
    proc = start_server(port, args.workers, args.max_queue)
    url = f"http://127.0.0.1:{port}"
    try:
        # warm up: compiled kernels load on first use
        asyncio.run(run_level(url, bodies, tasks, 1, 5))
        print(
            f"POST /solve: paper instances, {args.tasks} tasks, solver {args.solver}"
            + ("" if args.time_limit is None else f", time_limit {args.time_limit:g} s")
            + f"; server: {args.workers} workers, queue {args.max_queue}, pid {proc.pid}"
        )
        print(
            f"{'clients':>7} {'requests':>8} {'errors':>6} {'req/s':>7} {'p50 (ms)':>9} "
            f"{'p99 (ms)':>9} {'max (ms)':>9} {'RSS before (MiB)':>16} {'RSS after (MiB)':>15}"
        )
        failed = False
        for clients in args.clients:
            before = rss_mib(proc.pid)
            wall, lat, errors, first = asyncio.run(
                run_level(url, bodies, tasks, clients, args.requests)
            )
            after = rss_mib(proc.pid)
            ms = sorted(x * 1000 for x in lat)
            p99 = ms[min(len(ms) - 1, int(0.99 * len(ms)))]
            print(
                f"{clients:>7} {len(lat):>8} {errors:>6} {len(lat) / wall:>7.1f} "
                f"{statistics.median(ms):>9.1f} {p99:>9.1f} {ms[-1]:>9.1f} "
                f"{before:>16.1f} {after:>15.1f}"
            )
            if errors:
                failed = True
                print(f"        first error: {first}")
        health = httpx.get(f"{url}/health", timeout=5).json()
        print(f"server after the run: {health['status']}, jobs {health['jobs']}")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    if failed:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
