"""``mrta bench lilim``: mrta's solvers and peers on the Li & Lim benchmark, scored on SINTEF.

For every instance file of a folder (``*.txt``), every mrta solver plans it
with the hierarchical objective ``robots,distance`` under the time limit,
and with ``--peers`` PyVRP and OR-Tools get the same limit in the same run
(:mod:`mrta.bench.peers_pdptw`). Every plan is written in SINTEF's ``.sol``
format and scored by the independent checker (:func:`mrta.lilim.check_solution`):
vehicles, distance in double precision, feasibility. The best-known
solutions come from ``bks.csv`` beside the instances (``instance,vehicles,distance``).

Writes ``results.csv`` (one row per instance and solver), ``summary.md``
(per solver and class: instances at the best-known vehicle count, mean gap
where it is met) and ``gap_by_class.png`` (gap to the best-known distance per
instance class, only where the vehicle count is the best-known).
"""

from __future__ import annotations

import csv
import io
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from mrta.errors import InputError, MrtaError
from mrta.io import read_text, write_file, write_with
from mrta.lilim import (
    LiLimData,
    check_solution,
    format_sol,
    node_ids,
    read_lilim_data,
    sol_routes,
    to_problem,
)

#: The objective every solver is asked for: fewest vehicles, then least distance.
OBJECTIVE = "robots,distance"

#: Instance classes in the order they are shown.
CLASSES = ("lc1", "lc2", "lr1", "lr2", "lrc1", "lrc2")


@dataclass(frozen=True)
class Row:
    """One solve on one instance."""

    instance: str
    cls: str
    solver: str
    feasible: bool
    vehicles: int | None
    distance: float | None
    bks_vehicles: int | None
    bks_distance: float | None
    gap_pct: float | None
    runtime_s: float
    note: str = ""

    @property
    def at_bks_vehicles(self) -> bool:
        """Feasible, with the best-known number of vehicles (or fewer)."""
        return (
            self.feasible
            and self.vehicles is not None
            and self.bks_vehicles is not None
            and self.vehicles <= self.bks_vehicles
        )


def instance_class(name: str) -> str:
    """``lc101`` -> ``lc1``; ``LRC2_4_3`` -> ``lrc2``; other names: the name's letters."""
    low = name.lower()
    m = re.match(r"^([a-z]+)(\d)(?:\d\d(?:_.*)?$|_)", low)
    return f"{m.group(1)}{m.group(2)}" if m else re.sub(r"[^a-z]", "", low) or low


def read_bks(path: str | Path) -> dict[str, tuple[int, float]]:
    """``instance -> (vehicles, distance)`` from a ``bks.csv``."""
    text = read_text(path, "best-known solutions")
    out: dict[str, tuple[int, float]] = {}
    reader = csv.DictReader(io.StringIO(text))
    if not reader.fieldnames or not {"instance", "vehicles", "distance"} <= set(reader.fieldnames):
        raise InputError(f"{str(path)!r} must have columns instance,vehicles,distance")
    for k, rec in enumerate(reader, 2):
        try:
            out[rec["instance"].strip().lower()] = (int(rec["vehicles"]), float(rec["distance"]))
        except (TypeError, ValueError):
            raise InputError(
                f"{str(path)!r}, line {k}: vehicles and distance must be numbers"
            ) from None
    return out


def find_instances(folder: str | Path, pattern: str | None = None) -> list[Path]:
    """The ``*.txt`` files of ``folder`` (names matching the glob ``pattern``), sorted."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"Li & Lim folder {str(folder)!r} does not exist or is not a folder")
    files = sorted(p for p in folder.glob("*.txt") if pattern is None or p.match(pattern))
    if not files:
        what = f" matching {pattern!r}" if pattern else ""
        raise InputError(f"no Li & Lim instance files (*.txt){what} in {str(folder)!r}")
    return files


SolveFn = Callable[[LiLimData, float, int], list[list[int]]]


def mrta_solver(name: str) -> SolveFn:
    """An mrta solver as a benchmark entry: plan with ``robots,distance``, return node-id routes.

    The engine's kernels are compiled (on a cold cache) and loaded here, before any clock starts.
    """
    from mrta.result import solve
    from mrta.solvers import warm

    warm.warm_up_all(["engine"], load=True)

    def run(data: LiLimData, time_limit: float, seed: int) -> list[list[int]]:
        problem = to_problem(data)
        result = solve(problem, name, seed=seed, time_limit=time_limit, objective=OBJECTIVE)
        stops = {r.id: result.plan.stops(r.id) for r in problem.robots}
        return sol_routes(problem, stops, node_ids(data))

    return run


def _score(
    data: LiLimData,
    solver: str,
    routes: list[list[int]] | None,
    runtime: float,
    bks: tuple[int, float] | None,
    note: str,
) -> Row:
    bv, bd = bks if bks is not None else (None, None)
    if routes is None:
        return Row(data.name, instance_class(data.name), solver, False, None, None, bv, bd, None,
                   runtime, note)  # fmt: skip
    check = check_solution(data, routes)
    gap = None
    if check.is_feasible and bd is not None and bv is not None and check.num_vehicles == bv:
        gap = 100.0 * (check.distance - bd) / bd
    if not check.is_feasible:
        note = (note + "; " if note else "") + check.errors[0]
    return Row(data.name, instance_class(data.name), solver, check.is_feasible, check.num_vehicles,
               check.distance, bv, bd, gap, runtime, note)  # fmt: skip


def run_bench(
    files: Sequence[Path],
    solvers: dict[str, SolveFn],
    time_limit: float,
    bks: dict[str, tuple[int, float]],
    *,
    seed: int = 0,
    out: Path | None = None,
    progress: bool = True,
) -> list[Row]:
    """Solve every file with every solver; write each ``.sol`` into ``out/solutions`` if given."""
    from tqdm import tqdm

    rows: list[Row] = []
    jobs = [(f, s) for f in files for s in solvers]
    bar = tqdm(total=len(jobs), desc="lilim", unit="solve", disable=not progress, leave=False)
    try:
        for f in files:
            data = read_lilim_data(f)
            for name, fn in solvers.items():
                bar.set_postfix_str(f"{data.name} {name}")
                t0 = time.perf_counter()
                routes: list[list[int]] | None
                note = ""
                try:
                    routes = fn(data, time_limit, seed)
                except (MrtaError, ValueError) as exc:
                    routes, note = None, " ".join(str(exc).split())
                runtime = time.perf_counter() - t0
                row = _score(data, name, routes, runtime, bks.get(data.name.lower()), note)
                rows.append(row)
                if out is not None and routes is not None:
                    sol_dir = out / "solutions"
                    sol_dir.mkdir(parents=True, exist_ok=True)
                    text = format_sol(routes, data.name, f"mrta bench lilim: {name}")
                    write_file(sol_dir / f"{data.name}.{name}.sol", text, "solution")
                bar.update(1)
    finally:
        bar.close()
    return rows


def rows_to_csv(rows: Sequence[Row]) -> str:
    """``results.csv`` text."""
    buf = io.StringIO()
    names = [f.name for f in fields(Row)]
    w = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    w.writeheader()
    for r in rows:
        rec = asdict(r)
        for key in ("distance", "gap_pct", "runtime_s"):
            if rec[key] is not None:
                rec[key] = f"{rec[key]:.4f}" if key != "runtime_s" else f"{rec[key]:.2f}"
        w.writerow(rec)
    return buf.getvalue()


def _mean(values: Sequence[float]) -> float | None:
    return sum(values) / len(values) if values else None


def summary_table(rows: Sequence[Row], solvers: Sequence[str]) -> str:
    """Markdown: per solver and class, feasible, at BKS vehicles, mean gap there, vehicles over."""
    classes = [c for c in CLASSES if any(r.cls == c for r in rows)]
    classes += sorted({r.cls for r in rows} - set(classes))
    lines = [
        "| solver | class | instances | feasible | vehicles = BKS | mean gap at BKS vehicles "
        "| max vehicles over BKS | mean runtime (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in solvers:
        for c in [*classes, "all"]:
            sel = [r for r in rows if r.solver == s and (c == "all" or r.cls == c)]
            if not sel:
                continue
            feas = [r for r in sel if r.feasible]
            at = [r for r in feas if r.at_bks_vehicles]
            gaps = [r.gap_pct for r in at if r.gap_pct is not None]
            over = [
                r.vehicles - r.bks_vehicles
                for r in feas
                if r.vehicles is not None and r.bks_vehicles is not None
            ]
            mean_gap = _mean(gaps)
            lines.append(
                f"| {s} | {'**all**' if c == 'all' else c} | {len(sel)} | {len(feas)} | "
                f"{len(at)} | {'-' if mean_gap is None else f'{mean_gap:.2f} %'} | "
                f"{max(over) if over else '-'} | {_mean([r.runtime_s for r in sel]) or 0:.1f} |"
            )
    return "\n".join(lines)


def instance_table(rows: Sequence[Row], solvers: Sequence[str]) -> str:
    """Markdown: per instance, BKS and each solver's vehicles / distance (gap)."""
    head = "| instance | BKS | " + " | ".join(solvers) + " |"
    lines = [head, "|" + "---|" * (2 + len(solvers))]
    by = {(r.instance, r.solver): r for r in rows}
    for inst in dict.fromkeys(r.instance for r in rows):
        any_row = next(r for r in rows if r.instance == inst)
        bks = (
            f"{any_row.bks_vehicles} / {any_row.bks_distance:.2f}"
            if any_row.bks_vehicles is not None and any_row.bks_distance is not None
            else "-"
        )
        cells = []
        for s in solvers:
            r = by.get((inst, s))
            if r is None or r.vehicles is None or r.distance is None:
                cells.append("failed" if r is not None else "-")
            elif not r.feasible:
                cells.append(f"infeasible ({r.vehicles} / {r.distance:.2f})")
            else:
                gap = "" if r.gap_pct is None else f" ({r.gap_pct:+.2f} %)"
                cells.append(f"{r.vehicles} / {r.distance:.2f}{gap}")
        lines.append(f"| {inst} | {bks} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_gaps(rows: Sequence[Row], solvers: Sequence[str], path: str | Path) -> None:
    """Per class: the distance gap where the vehicles are the best known, and vehicles above it."""
    from matplotlib.figure import Figure

    classes = [c for c in CLASSES if any(r.cls == c for r in rows)]
    classes += sorted({r.cls for r in rows} - set(classes))
    fig = Figure(figsize=(max(6.0, 1.4 * len(classes) + 2.0), 6.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    width = 0.8 / max(1, len(solvers))
    for k, s in enumerate(solvers):
        gx, gy, vx, vy = [], [], [], []
        for ci, c in enumerate(classes):
            x = ci + (k - (len(solvers) - 1) / 2) * width
            for r in rows:
                if r.solver != s or r.cls != c:
                    continue
                if r.gap_pct is not None:
                    gx.append(x)
                    gy.append(r.gap_pct)
                if r.feasible and r.vehicles is not None and r.bks_vehicles is not None:
                    vx.append(x)
                    vy.append(r.vehicles - r.bks_vehicles)
        n_at = sum(1 for r in rows if r.solver == s and r.at_bks_vehicles)
        n_all = sum(1 for r in rows if r.solver == s)
        colour = f"C{k}"
        top.scatter(gx, gy, s=18, color=colour, label=f"{s} (BKS vehicles on {n_at}/{n_all})")
        bottom.scatter(vx, vy, s=18, color=colour)
    top.axhline(0.0, color="grey", lw=0.8)
    top.set_ylabel("distance gap to best known (%)")
    top.set_title("Li & Lim: gap where the vehicle count is the best known")
    top.grid(axis="y", alpha=0.3)
    top.legend(fontsize=8)
    bottom.set_ylabel("vehicles above best known")
    bottom.set_xticks(range(len(classes)), classes)
    bottom.grid(axis="y", alpha=0.3)
    write_with(path, "gap plot", lambda tmp: fig.savefig(tmp, dpi=120))


def write_outputs(out: Path, rows: Sequence[Row], solvers: Sequence[str], header: str) -> None:
    """``results.csv``, ``summary.md`` and ``gap_by_class.png`` in ``out``."""
    write_file(out / "results.csv", rows_to_csv(rows), "results")
    text = (
        f"# Li & Lim benchmark\n\n{header}\n\n## Per class\n\n{summary_table(rows, solvers)}\n\n"
        f"## Per instance (vehicles / distance, gap where the vehicles are the best known)\n\n"
        f"{instance_table(rows, solvers)}\n"
    )
    write_file(out / "summary.md", text, "summary")
    plot_gaps(rows, solvers, out / "gap_by_class.png")


def check_time_limit(value: float) -> float:
    """A positive, finite time limit."""
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"--time-limit must be a positive number of seconds, got {value}")
    return value


__all__ = [
    "CLASSES",
    "OBJECTIVE",
    "Row",
    "find_instances",
    "instance_class",
    "instance_table",
    "mrta_solver",
    "plot_gaps",
    "read_bks",
    "rows_to_csv",
    "run_bench",
    "summary_table",
    "write_outputs",
]
