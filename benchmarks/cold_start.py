"""Cold and warm ``mrta solve``: wall time and result on an empty and on a filled numba cache.

Each case runs ``mrta solve`` in a fresh process with a fresh, empty
``NUMBA_CACHE_DIR`` (a cold start: a new install, a fresh checkout), then
waits for the kernels that the cold run left compiling in the background
(``mrta warm-up`` on the same cache) and runs the same command again (warm).
The table gives the wall time of the whole command against its
``--time-limit``, the result (robots and distance, or distance) and the
solver's iterations, with the load average beside each run (figures under a
load average above the number of cores are loaded).

Cases: Li & Lim lc101 (the test copy, 53 pairs) with ``--objective
robots,distance --time-limit 30``, and a capacity-1 instance (100 random
tasks, 5 robots) with ``--time-limit 2`` and ``10``. ``--warm-up`` adds the
time of ``mrta warm-up`` on an empty cache (every kernel set).

Run: ``python benchmarks/cold_start.py [--cases lc101 cap1-2 cap1-10] [--warm-up]
[--src PATH]``
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
LC101 = ROOT / "tests" / "data" / "lilim" / "lc101.txt"

#: name -> (instance key, extra solve arguments)
CASES: dict[str, tuple[str, list[str]]] = {
    "lc101": ("lc101", ["--objective", "robots,distance", "--time-limit", "30"]),
    "cap1-2": ("cap1", ["--time-limit", "2"]),
    "cap1-10": ("cap1", ["--time-limit", "10"]),
}

SUMMARY = re.compile(r"^\w[\w-]*: (?P<result>.*?) \((?P<status>[\w ]+)\), (?P<its>\d+) iterations")


def load() -> str:
    """The 1-minute load average."""
    return f"{os.getloadavg()[0]:.2f}"


def run(argv: list[str], env: dict[str, str]) -> tuple[float, str]:
    """Wall seconds and combined output of ``python argv``."""
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, *argv], env=env, capture_output=True, text=True, check=False
    )
    return time.perf_counter() - t0, out.stdout + out.stderr


def summary(text: str) -> tuple[str, str, str]:
    """``(result, status, iterations)`` from the last summary line of ``mrta solve``."""
    for line in reversed(text.splitlines()):
        m = SUMMARY.match(line)
        if m:
            result = m["result"].replace("robots,distance ", "").replace("total distance ", "")
            return result.split(" (distance")[0], m["status"], m["its"]
    tail = text.strip().splitlines()[-1:] or ["(no output)"]
    return tail[0][:60], "error", "-"


def main() -> None:
    """Run the cases and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--warm-up", action="store_true", help="also time mrta warm-up (cold)")
    parser.add_argument("--src", type=Path, default=SRC, help="the src folder to import mrta from")
    args = parser.parse_args()
    base = {**os.environ, "PYTHONPATH": str(args.src.resolve())}
    rows: list[tuple[str, str, str, str, str, str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        cap1 = str(Path(tmp) / "cap1.json")
        gen = ["-m", "mrta", "generate", "--scenario", "random", "--tasks", "100"]
        subprocess.run(
            [sys.executable, *gen, "--robots", "5", "--seed", "1", "--out", cap1],
            env=base,
            check=True,
            capture_output=True,
        )
        instances = {"lc101": str(LC101), "cap1": cap1}
        if args.warm_up:
            env = {**base, "NUMBA_CACHE_DIR": tempfile.mkdtemp(dir=tmp)}
            before = load()
            wall, _ = run(["-m", "mrta", "warm-up"], env)
            rows.append(("mrta warm-up", "cold", "-", f"{wall:.1f}", "-", "-", before))
        for name in args.cases:
            key, extra = CASES[name]
            env = {**base, "NUMBA_CACHE_DIR": tempfile.mkdtemp(dir=tmp)}
            solve = ["-m", "mrta", "solve", instances[key], "--seed", "0", *extra]
            limit = extra[extra.index("--time-limit") + 1]
            for cache in ("cold", "warm"):
                if cache == "warm":  # the cold run's background compile, finished
                    run(["-m", "mrta", "warm-up"], env)
                before = load()
                wall, text = run(solve, env)
                result, status, its = summary(text)
                rows.append((name, cache, limit, f"{wall:.1f}", result, f"{status}, {its}", before))
    print(f"mrta from {args.src}; Python {sys.version.split()[0]}; {os.cpu_count()} CPUs")
    print()
    head = ("case", "cache", "limit s", "wall s", "result", "status, iterations", "load")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for r in [head, tuple("-" * w for w in widths), *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))


if __name__ == "__main__":
    main()
