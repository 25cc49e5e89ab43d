"""Decentralised allocation: the price of having no central planner.

Four parts (``--parts``, default all):

1. ``gap``: paper instances (3 robots, 5 / 10 / 20 tasks, ``--seeds`` each),
   full network: gap of ``cbba``, ``auction``, ``cbba-aco`` and the
   centralised ``aco`` to the optimum that ``milp`` proves; optimum hits,
   convergence, conflicts, rounds, messages.
2. ``range``: 20 tasks, the range shrinking and the loss growing: total
   distance and messages of ``cbba`` and ``cbba-aco`` against ``aco``
   (``--plot``: distance and messages against range), rounds against
   N_tasks x D.
3. ``line``: 20 tasks on the line graph r1 - r0 - r2 (range 6, D = 2) with
   30 % loss: converged, conflicts, rounds against ``20 D + D + 2``.
4. ``online``: 3 robots at ~80 % load, r1 down for 200 s, ``range=6,loss=0.1``:
   mean delivery of the decentralised policies against ``replan`` and
   ``nearest-idle`` on the same streams; duplicate trips, lost tasks.

Usage::

    python benchmarks/decentral.py                       # everything, ~10-20 min
    python benchmarks/decentral.py --parts gap,line --seeds 10
    python benchmarks/decentral.py --parts range --plot docs/decentral_range.png
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from mrta.generate import paper_scenario
from mrta.result import solve

SOLVERS = ("cbba", "auction", "cbba-aco", "aco")
SIZES = (5, 10, 20)
RANGES = (None, 6.5, 6.0, 5.0, 4.5, 3.5)
LOSSES = (0.0, 0.1, 0.3)


def _block(result: Any) -> dict[str, Any]:
    return result.decentral or {}


def part_gap(seeds: int) -> None:
    """Gap to the proven optimum on the paper instances, full network."""
    print(f"1. gap to the optimum, paper instances, full network, {seeds} seeds per size")
    print(
        "| tasks | solver | mean gap | max gap | optimum | converged | conflicts | rounds "
        "| messages |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    hits_all: dict[str, int] = dict.fromkeys(SOLVERS, 0)
    gaps_all: dict[str, list[float]] = {s: [] for s in SOLVERS}
    for m in SIZES:
        rows: dict[str, list[tuple[float, bool, int, int, int]]] = {s: [] for s in SOLVERS}
        for seed in range(seeds):
            p = paper_scenario(m, seed=seed)
            opt = solve(p, "milp", seed=0)
            assert opt.status == "optimal"
            for s in SOLVERS:
                r = solve(p, s, seed=seed)
                b = _block(r)
                gap = r.cost / opt.cost - 1
                rows[s].append(
                    (
                        gap,
                        bool(b.get("converged", True)),
                        int(b.get("conflicts", 0)),
                        int(b.get("rounds", 0)),
                        int(b.get("messages", 0)),
                    )
                )
        for s in SOLVERS:
            g = [x[0] for x in rows[s]]
            hits = sum(x < 1e-6 for x in g)
            hits_all[s] += hits
            gaps_all[s] += g
            print(
                f"| {m} | {s} | {100 * statistics.fmean(g):.2f} % | {100 * max(g):.2f} % | "
                f"{hits}/{len(g)} | {sum(x[1] for x in rows[s])}/{len(g)} | "
                f"{sum(x[2] for x in rows[s])} | {statistics.fmean(x[3] for x in rows[s]):.1f} | "
                f"{statistics.fmean(x[4] for x in rows[s]):.0f} |"
            )
        sys.stdout.flush()
    for s in SOLVERS:
        print(
            f"   {s}: mean gap over all sizes {100 * statistics.fmean(gaps_all[s]):.2f} %, "
            f"optimum on {hits_all[s]} of {len(gaps_all[s])}"
        )


def _spec(rng: float | None, loss: float, seed: int) -> str:
    parts = [] if rng is None else [f"range={rng:g}"]
    if loss:
        parts += [f"loss={loss:g}", f"seed={seed}"]
    return ",".join(parts) or "full"


def part_range(seeds: int, plot: str | None) -> None:
    """Distance and messages as the range shrinks and the loss grows (20 tasks)."""
    print(f"\n2. 20 tasks, {seeds} seeds: against range and loss (range None: full)")
    print(
        "| range | loss | solver | distance (m) | vs aco | messages | rounds | D "
        "| rounds / (N D) | conflicts |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    base = {
        seed: solve(paper_scenario(20, seed=seed), "aco", seed=seed).cost for seed in range(seeds)
    }
    table: list[dict[str, Any]] = []
    for loss in LOSSES:
        for rng in RANGES:
            for s in ("cbba", "cbba-aco"):
                dist, msgs, rounds, diam, conf, ratio = [], [], [], [], [], []
                for seed in range(seeds):
                    r = solve(
                        paper_scenario(20, seed=seed), s, seed=seed, comm=_spec(rng, loss, seed)
                    )
                    b = _block(r)
                    dist.append(r.cost / base[seed])
                    msgs.append(b["messages"])
                    rounds.append(b["rounds"])
                    diam.append(b["diameter"])
                    conf.append(b["conflicts"])
                    ratio.append(b["rounds"] / (20 * max(1, b["diameter"])))
                row = {
                    "range": rng,
                    "loss": loss,
                    "solver": s,
                    "ratio": statistics.fmean(dist),
                    "messages": statistics.fmean(msgs),
                }
                table.append(row)
                print(
                    f"| {'full' if rng is None else f'{rng:g}'} | {loss:g} | {s} | "
                    f"{statistics.fmean(dist) * statistics.fmean(base.values()):.1f} | "
                    f"{statistics.fmean(dist):.3f} | {statistics.fmean(msgs):.0f} | "
                    f"{statistics.fmean(rounds):.1f} | {max(diam)} | "
                    f"{statistics.fmean(ratio):.2f} | {sum(conf)} |"
                )
                sys.stdout.flush()
    if plot:
        _plot(table, plot)
        print(f"   plot written to {plot}")


def _plot(table: list[dict[str, Any]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    xs_all = list(RANGES)
    pos = {r: k for k, r in enumerate(xs_all)}
    labels = ["full" if r is None else f"{r:g}" for r in xs_all]
    for s, style in (("cbba", "-"), ("cbba-aco", "--")):
        for loss, colour in zip(LOSSES, ("C0", "C1", "C2"), strict=True):
            rows = [t for t in table if t["solver"] == s and t["loss"] == loss]
            x = [pos[t["range"]] for t in rows]
            ax1.plot(
                x,
                [t["ratio"] for t in rows],
                style,
                color=colour,
                marker="o",
                label=f"{s}, loss {loss:g}",
            )
            ax2.plot(
                x,
                [t["messages"] for t in rows],
                style,
                color=colour,
                marker="o",
                label=f"{s}, loss {loss:g}",
            )
    for ax in (ax1, ax2):
        ax.set_xticks(range(len(labels)), labels)
        ax.set_xlabel("radio range (m)")
        ax.grid(alpha=0.3)
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.set_ylabel("total distance / centralised aco")
    ax2.set_ylabel("messages per solve")
    ax1.legend(fontsize=7)
    fig.suptitle("Paper instances, 20 tasks, 3 robots: the price of decentralisation")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def part_line(seeds: int) -> None:
    """The line graph with 30 % loss: convergence and the round bound."""
    bound = 20 * 2 + 2 + 2
    print(
        f"\n3. 20 tasks, range=6 (line graph, D = 2), loss=0.3, {seeds} seeds; bound {bound} rounds"
    )
    print("| solver | converged | conflicts | valid | rounds mean | rounds max | within bound |")
    print("|---|---|---|---|---|---|---|")
    for s in ("cbba", "auction", "cbba-aco"):
        rows = []
        for seed in range(seeds):
            p = paper_scenario(20, seed=seed)
            r = solve(p, s, seed=seed, comm=f"range=6,loss=0.3,seed={seed}")
            b = _block(r)
            assert b["diameter"] == 2
            done = sorted(t for route in r.plan.routes.values() for t in route)
            valid = done == sorted(t.id for t in p.tasks)
            rows.append((b["converged"], b["conflicts"], b["rounds"], valid))
        print(
            f"| {s} | {sum(x[0] for x in rows)}/{seeds} | {sum(x[1] for x in rows)} | "
            f"{sum(x[3] for x in rows)}/{seeds} | "
            f"{statistics.fmean(x[2] for x in rows):.1f} | {max(x[2] for x in rows)} | "
            f"{sum(x[2] <= bound for x in rows)}/{seeds} |"
        )
        sys.stdout.flush()


def part_online(seeds: int, policies: list[str]) -> None:
    """3 robots, ~80 % load, one failure, range=6,loss=0.1."""
    sys.path.insert(0, str(Path(__file__).parent))
    from dispatch_floors import capacity, violations

    from mrta.dispatch import Dispatcher, KinematicFleet
    from mrta.dispatch.run import run_dispatch
    from mrta.dispatch.scenario import DynamicInstance, FleetEvent, stream_scenario

    rate = 0.8 * capacity(3)
    print(
        f"\n4. online: 3 robots, load 80 % ({rate:.4f} tasks/s), 40 tasks, r1 down 200 s, "
        f"decentralised on range=6,loss=0.1, {seeds} seeds"
    )
    print(
        "| policy | mean delivery (s) | vs replan | vs nearest-idle | streams <= 1.2 replan "
        "| streams < nearest-idle | lost | runs with a violation | duplicate trips | wasted (m) "
        "| rounds / event | messages / event | wall (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    res: dict[str, list[dict[str, Any]]] = {p: [] for p in policies}
    for seed in range(seeds):
        base = stream_scenario(rate, 40 / rate, seed)
        at = round(float(np.random.default_rng(seed).uniform(100, 500)), 3)
        inst = DynamicInstance(
            base.problem, (FleetEvent(at, "r1", "fail"), FleetEvent(at + 200, "r1", "recover"))
        )
        for p in policies:
            kw = {"comm": "range=6,loss=0.1"} if p in ("cbba", "auction", "cbba-aco") else {}
            t0 = time.perf_counter()
            d = Dispatcher(inst.problem.robots, policy=p, seed=seed, **kw)  # type: ignore[arg-type]
            run = run_dispatch(inst, d, KinematicFleet(d))
            m = run.metrics()
            dc = m.get("decentral", {})
            res[p].append(
                {
                    "mean": m["mean_delivery_s"],
                    "lost": m["lost_tasks"],
                    "bad": bool(violations(inst, run.to_dict())),
                    "dup": dc.get("duplicate_trips", 0),
                    "wasted": dc.get("wasted_m", 0.0),
                    "rpe": dc.get("rounds_per_event", math.nan),
                    "mpe": dc.get("messages_per_event", math.nan),
                    "wall": time.perf_counter() - t0,
                }
            )
        sys.stdout.flush()
    ref = statistics.fmean(x["mean"] for x in res["replan"]) if "replan" in res else math.nan
    ni = (
        statistics.fmean(x["mean"] for x in res["nearest-idle"])
        if "nearest-idle" in res
        else math.nan
    )
    for p in policies:
        rows = res[p]
        mean = statistics.fmean(x["mean"] for x in rows)

        def avg(key: str, rows: list[dict[str, Any]] = rows) -> float:
            return statistics.fmean(x[key] for x in rows)

        def total(key: str, rows: list[dict[str, Any]] = rows) -> float:
            return float(sum(x[key] for x in rows))

        per = [x["mean"] for x in rows]
        within = sum(
            x <= 1.2 * y["mean"] for x, y in zip(per, res.get("replan", rows), strict=True)
        )
        below = sum(x < y["mean"] for x, y in zip(per, res.get("nearest-idle", rows), strict=True))
        print(
            f"| {p} | {mean:.1f} | {mean / ref:.2f} | {mean / ni:.2f} | {within}/{len(rows)} | "
            f"{below}/{len(rows)} | {total('lost'):.0f} | "
            f"{total('bad'):.0f}/{len(rows)} | {total('dup'):.0f} | {total('wasted'):.1f} | "
            f"{avg('rpe'):.1f} | {avg('mpe'):.1f} | {avg('wall'):.1f} |"
        )


def main() -> None:
    """Run the chosen parts and print their tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--parts", default="gap,range,line,online")
    ap.add_argument("--seeds", type=int, default=10, help="seeds per size (gap)")
    ap.add_argument("--range-seeds", type=int, default=3, help="seeds per point (range)")
    ap.add_argument("--line-seeds", type=int, default=60, help="seeds of the line part")
    ap.add_argument("--online-seeds", type=int, default=5)
    ap.add_argument("--policies", default="replan,nearest-idle,cbba,auction,cbba-aco")
    ap.add_argument("--plot", default=None, metavar="PNG", help="range part: write the plot")
    args = ap.parse_args()
    parts = args.parts.split(",")
    t0 = time.perf_counter()
    if "gap" in parts:
        part_gap(args.seeds)
    if "range" in parts:
        part_range(args.range_seeds, args.plot)
    if "line" in parts:
        part_line(args.line_seeds)
    if "online" in parts:
        part_online(args.online_seeds, args.policies.split(","))
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
