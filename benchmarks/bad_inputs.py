"""Probe the ``mrta`` command with bad inputs, as a careless or hostile user would.

Each probe runs ``python -m mrta ...`` in a fresh process and the table
shows its exit code, the number of lines on stderr, whether a traceback
appeared and the wall time. The floors (issue 15): every bad input gives
one line on stderr, exit 2, no traceback, within 10 s; ``--out DIR`` with
``--time-limit 20`` exits 2 in under 3 s; absurd ``--dwell`` / ``--dt``
exit 2 in under 3 s; a write that fails half-way (here: a file-size limit,
``ulimit -f``, which fails the write like a full disk) keeps the old plan.

Usage::

    python benchmarks/bad_inputs.py            # prints a Markdown table
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
BAD = DATA / "bad"
GOOD = DATA / "good" / "paper5.json"


def _run(
    args: list[str], env: dict[str, str] | None = None, fsize: int | None = None
) -> tuple[int, str, float]:
    full_env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), **(env or {})}

    def limit() -> None:  # pragma: no cover - runs in the child
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "mrta", *args],
        capture_output=True,
        text=True,
        env=full_env,
        preexec_fn=limit,
        timeout=600,
    )
    return out.returncode, out.stderr, time.perf_counter() - t0


def main() -> None:
    """Run every probe and print one row each."""
    tmp = Path(tempfile.mkdtemp(prefix="mrta-probe-"))
    plan = tmp / "plan.json"
    code, err, _ = _run(["solve", str(GOOD), "--solver", "greedy", "--out", str(plan)])
    assert code == 0, err
    big = tmp / "big.json"
    _run(["generate", "--tasks", "10000", "--out", str(big)])
    mid = tmp / "mid.json"
    _run(["generate", "--tasks", "1000", "--out", str(mid)])
    foreign = tmp / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    solve, good, sim = ["solve", str(GOOD)], str(GOOD), ["simulate", str(GOOD), str(plan)]
    other = f"{BAD}/plans/plan_of_another_instance.json"
    probes: list[tuple[str, list[str], dict[str, str] | None]] = [
        ("instance: 400-digit coordinate", ["solve", f"{BAD}/coordinate_huge_int.json"], None),
        ("instance: 400-digit speed", ["solve", f"{BAD}/speed_huge_int.json"], None),
        ("instance: coordinate 1e200", ["solve", f"{BAD}/coordinate_1e200.json"], None),
        ("instance: speed 1e-320", ["solve", f"{BAD}/speed_denormal.json"], None),
        ("instance: nested 200 deep", ["solve", f"{BAD}/nested_deep.json"], None),
        ("instance: /dev/zero", ["solve", "/dev/zero"], {"MRTA_MAX_FILE_MB": "16"}),
        ("map: nested 2000 deep", [*solve, "--map", f"{BAD}/map_nested_deep.yaml"], None),
        ("map: origin -1e308", [*solve, "--map", f"{BAD}/map_origin_huge.yaml"], None),
        ("map: 400-digit resolution",
         [*solve, "--map", f"{BAD}/map_resolution_huge_int.yaml"], None),
        ("map: duplicate key", [*solve, "--map", f"{BAD}/map_duplicate_key.yaml"], None),
        ("map: 20000 x 20000 px", [*solve, "--map", f"{BAD}/map_image_too_many_pixels.yaml"], None),
        ("param: ants=1e9", [*solve, "--param", "ants=1000000000"], None),
        ("param: particles=1e9",
         [*solve, "--solver", "pso", "--param", "particles=1000000000"], None),
        ("param: milp threads=100000",
         [*solve, "--solver", "milp", "--param", "threads=100000"], None),
        ("milp on 10000 tasks", ["solve", str(big), "--solver", "milp"], None),
        ("--out DIR --time-limit 20 (10000 tasks)",
         ["solve", str(big), "--out", str(tmp), "--time-limit", "20"], None),
        ("--out /dev/full", [*solve, "--out", "/dev/full"], None),
        ("generate --out DIR", ["generate", "--out", str(tmp)], None),
        ("plan of another instance: evaluate", ["evaluate", good, other], None),
        ("plan of another instance: simulate", ["simulate", good, other], None),
        ("plan of another instance: export", ["export", "nav2", good, other, "--out", "x"], None),
        ("plan nested 500 deep", ["evaluate", good, f"{BAD}/plans/plan_nested_deep.json"], None),
        ("simulate --dwell 1e6", [*sim, "--dwell", "1e6"], None),
        ("simulate --dwell 1e300", [*sim, "--dwell", "1e300"], None),
        ("simulate --dt 1e-5", [*sim, "--dt", "1e-5"], None),
        ("simulate --dt 0.0001", [*sim, "--dt", "0.0001"], None),
        ("simulate --gif-frames 0", [*sim, "--gif-frames", "0"], None),
        ("simulate --png DIR", [*sim, "--png", str(tmp)], None),
        ("export nav2: r-1 and r_1", ["export", "nav2", f"{BAD}/export/robots_one_ros_name.json",
                                      str(plan), "--out", str(tmp / "n")], None),
        ("export nav2 into a foreign folder",
         ["export", "nav2", good, str(plan), "--out", str(foreign)], None),
        ("export rosbag into a foreign folder",
         ["export", "rosbag", good, str(plan), "--out", str(foreign)], None),
    ]  # fmt: skip
    print("| probe | exit | stderr lines | traceback | seconds | message |")
    print("|---|---|---|---|---|---|")
    for name, args, env in probes:
        code, err, secs = _run(args, env)
        lines = err.strip().splitlines()
        msg = lines[-1][:90] if lines else ""
        print(
            f"| {name} | {code} | {len(lines)} | {'YES' if 'Traceback' in err else 'no'} "
            f"| {secs:.2f} | {msg} |",
            flush=True,
        )
    # a write that fails half-way over a good plan: RLIMIT_FSIZE makes write() fail (EFBIG)
    out = tmp / "keep.json"
    out.write_bytes(plan.read_bytes())
    before = json.loads(out.read_text())
    code, err, secs = _run(
        ["solve", str(mid), "--solver", "greedy", "--out", str(out)], fsize=64 * 1024
    )
    intact = json.loads(out.read_text()) == before
    lines = err.strip().splitlines()
    print(
        f"| write fails half-way over a good plan | {code} | {len(lines)} | "
        f"{'YES' if 'Traceback' in err else 'no'} | {secs:.2f} | old plan intact: {intact}; "
        f"{lines[-1][:70] if lines else ''} |"
    )


if __name__ == "__main__":
    main()
