"""Start-up time of ``import mrta`` and ``mrta --help`` against ``import numpy``.

Every command runs in a fresh Python process; the rounds interleave the
commands so that a change in the machine's load hits all of them alike. The
table gives the median wall time of each command and its ratio to the median
of ``python -c "import numpy"`` in the same run, against the targets of
issue 13 (``--help`` within 1.5x, ``import mrta`` within 2x).

``--solve`` adds a full ``mrta solve`` of the paper scenario with 10 tasks
(process start, numba cache load, solve, table): start-up work moved into
the commands must not make this slower. ``--src`` points at another checkout's
``src`` folder, to compare two versions on one machine.

Run: ``python benchmarks/startup.py [--runs 5] [--solve] [--src PATH]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

#: (label, argv after the interpreter, target ratio to ``import numpy`` or None)
COMMANDS: list[tuple[str, list[str], float | None]] = [
    ('python -c "import numpy"', ["-c", "import numpy"], None),
    ('python -c "import mrta"', ["-c", "import mrta"], 2.0),
    ("mrta --help", ["-m", "mrta", "--help"], 1.5),
    ("mrta solve --help", ["-m", "mrta", "solve", "--help"], 1.5),
]


def wall_time(argv: list[str], env: dict[str, str]) -> float:
    """Seconds one fresh process takes to run ``python argv``."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *argv], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    """Time the commands and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="rounds (default 5; medians)")
    parser.add_argument("--solve", action="store_true", help="also time a full mrta solve")
    parser.add_argument("--src", type=Path, default=SRC, help="the src folder to import mrta from")
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": str(args.src.resolve())}
    commands = list(COMMANDS)
    with tempfile.TemporaryDirectory() as tmp:
        if args.solve:
            instance = str(Path(tmp) / "paper10.json")
            subprocess.run(
                [sys.executable, "-m", "mrta", "generate", "--tasks", "10", "--out", instance],
                env=env,
                check=True,
                capture_output=True,
            )
            # one solve first, so that numba's disk cache is filled as on any machine
            # that has solved before
            solve = ["-m", "mrta", "solve", instance, "--solver", "aco", "--seed", "0"]
            wall_time(solve, env)
            commands.append(("mrta solve paper10.json (aco)", solve, None))
        for _, argv, _ in commands:  # warm the OS file cache
            wall_time(argv, env)
        times: dict[str, list[float]] = {label: [] for label, _, _ in commands}
        for _ in range(args.runs):
            for label, argv, _ in commands:
                times[label].append(wall_time(argv, env))
    base = statistics.median(times[COMMANDS[0][0]])
    print(f"mrta from {args.src}; Python {sys.version.split()[0]}; {os.cpu_count()} CPUs")
    print(f"median of {args.runs} fresh processes per command, interleaved")
    print()
    width = max(len(label) for label, _, _ in commands)
    print(f"{'command':<{width}}  median (s)  min (s)  x numpy  target  met")
    for label, _, target in commands:
        med = statistics.median(times[label])
        ratio = med / base
        goal = "-" if target is None else f"<= {target:g}x"
        met = "-" if target is None else ("yes" if ratio <= target else "NO")
        print(
            f"{label:<{width}}  {med:>10.3f}  {min(times[label]):>7.3f}  "
            f"{ratio:>7.2f}  {goal:>6}  {met:>3}"
        )


if __name__ == "__main__":
    main()
