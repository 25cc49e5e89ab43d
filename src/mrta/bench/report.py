"""What a sweep reports: gaps to the proven bounds, the summary table, ``summary.md`` and plots."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from mrta.bench.config import BenchConfig, PaperSource
from mrta.bench.defaults import OPTIMUM_SOLVER
from mrta.bench.records import BenchRow, write_results_csv
from mrta.bench.simulation import SimTotals, sim_totals, table_columns
from mrta.bench.stats import SummaryRow, extra_columns, format_table, summarize


def _instance(r: BenchRow) -> tuple[object, ...]:
    """What identifies the instance of a row (size and run for rows without a hash)."""
    return (r.instance_hash, r.objective) if r.instance_hash else (r.size, r.run, r.objective)


def _gap(value: float, ref: float | None) -> float | None:
    if ref is None or not math.isfinite(value):
        return None
    if ref > 0:
        gap = 100.0 * (value - ref) / ref
        return 0.0 if -1e-9 < gap < 0 else gap  # float noise on an equal cost
    return 0.0 if value <= 1e-12 else None


def with_gaps(rows: Iterable[BenchRow], optimum_solver: str = OPTIMUM_SOLVER) -> list[BenchRow]:
    """Fill the gap columns from ``optimum_solver``'s solves of the same instance and objective.

    ``gap_to_opt_pct`` is against the proven optimum (a solve of status
    ``optimal``), ``gap_to_bound_pct`` against the best (largest) proven lower
    bound, which is the optimum where it was proved; rows without either keep ``None``.
    """
    rows = list(rows)
    optimum: dict[tuple[object, ...], float] = {}
    bound: dict[tuple[object, ...], float] = {}
    for r in rows:
        if r.solver != optimum_solver:
            continue
        key = _instance(r)
        if r.status == "optimal" and math.isfinite(r.objective_value):
            optimum[key] = min(optimum.get(key, math.inf), r.objective_value)
        if r.lower_bound is not None and math.isfinite(r.lower_bound):
            bound[key] = max(bound.get(key, -math.inf), r.lower_bound)
    out = []
    for r in rows:
        key = _instance(r)
        ref = max(bound.get(key, -math.inf), optimum.get(key, -math.inf))
        out.append(
            replace(
                r,
                gap_to_opt_pct=_gap(r.objective_value, optimum.get(key)),
                gap_to_bound_pct=_gap(r.objective_value, ref if math.isfinite(ref) else None),
            )
        )
    return out


@dataclass
class BenchResult:
    """Everything one sweep produced.

    Attributes
    ----------
    config
        The validated settings.
    rows
        One :class:`BenchRow` per solve, in the sweep's order (rows of an
        earlier sweep in the same results file, resumed, are kept after them).
    summary
        Aggregates per objective, size and solver (:func:`mrta.bench.stats.summarize`).
    command
        The command line that reproduces it, or a note that the Python API ran it.
    space
        How the map was inflated (``None`` without a map), for the text.
    files
        Files written (empty until :meth:`write`).
    num_resumed
        Solves found in the results file and not run again (``--resume``).
    """

    config: BenchConfig
    rows: list[BenchRow]
    summary: list[SummaryRow]
    command: str
    space: str | None = None
    files: list[Path] = field(default_factory=list)
    num_resumed: int = 0

    @property
    def sim(self) -> SimTotals | None:
        """Simulation counts over all runs (``None`` when nothing was simulated)."""
        return sim_totals(self.rows)

    @property
    def objectives(self) -> list[str]:
        """The objectives of the rows, in order."""
        return list(dict.fromkeys(r.objective for r in self.rows))

    def table(self, objective: str | None = None) -> str:
        """The Table-1-like summary table of one objective (the first if not given)."""
        if objective is None:
            objective = self.objectives[0] if self.rows else "distance"
        return format_table(
            [s for s in self.summary if s.objective == objective],
            columns=table_columns(extra_columns(self.rows)),
        )

    def tables(self) -> str:
        """Every objective's table, under a heading each when there are several."""
        objectives = self.objectives
        if len(objectives) <= 1:
            return self.table()
        return "\n\n".join(f"## Objective: {o}\n\n{self.table(o)}" for o in objectives)

    def metric_line(self) -> str:
        """One sentence: what the distances measure."""
        if self.config.map_spec is None:
            return "Distances are Euclidean (straight lines; no map)."
        return (
            f"Distances are geodesic: shortest paths around the obstacles of map "
            f"`{self.config.map_spec}` ({self.space}); every solver planned on the same geodesic "
            "cost matrices, computed once per instance."
        )

    def _where(self) -> str:
        cfg = self.config
        parts = []
        for src in cfg.sources:
            if isinstance(src, PaperSource):
                on = "" if cfg.map_spec is None else " in the reachable free space of the map"
                parts.append(
                    f"the paper's scenario{on}, sizes {', '.join(map(str, src.sizes))} tasks, "
                    f"{src.runs} runs per size"
                )
            else:
                parts.append(f"`{src}`")
        seeds = ", ".join(map(str, cfg.seeds))
        return f"Instances: {'; '.join(parts)}. Seeds {seeds}"

    def summary_markdown(self) -> str:
        """Contents of ``summary.md``: the command, the tables and what their columns mean."""
        cfg = self.config
        tl = "none" if cfg.time_limit is None else f"{cfg.time_limit:g} s per solve"
        gap_note = (
            f"`{OPTIMUM_SOLVER}` is among the solvers: Gap to bound is "
            f"`100 * (value - bound) / bound` against the best lower bound `{OPTIMUM_SOLVER}` "
            "proved on the same instance and objective (its optimum where it proved "
            "optimality; `gap_to_opt_pct` in `results.csv` counts only those)."
            if OPTIMUM_SOLVER in cfg.solvers
            else f"`{OPTIMUM_SOLVER}` was not run, so no gap to a proven bound is known."
        )
        sim = self.sim
        sim_note: list[str] = []
        if sim is not None:
            on = "around the map's walls" if cfg.map_spec is not None else "on straight lines"
            sim_note = [
                f"Every plan was driven in the fleet simulator (ir-sim, TurtleBot3 Burger "
                f"limits, Nav2-like follower, {on}, {cfg.dwell:g} s dwell at every pickup "
                "and drop-off). Sim time: sum of the robots' completion times (the paper's "
                "Time). Sim makespan: the last robot's completion time.",
                "",
                sim.describe(),
                "",
            ]
        resumed = (
            [f"{self.num_resumed} solves were in `results.csv` already (--resume).", ""]
            if self.num_resumed
            else []
        )
        left_out = [
            f"{s} cannot minimise {o}, so it was not run for it." for s, o in cfg.unsupported()
        ]
        if left_out:
            left_out = [" ".join(left_out), ""]
        errors = sum(r.status == "error" for r in self.rows)
        error_note = (
            [f"{errors} solves ended with an error (status `error`, column `error`).", ""]
            if errors
            else []
        )
        words = self.command.split()
        title = " ".join(words[:3]) if words[:1] == ["mrta"] else "mrta bench"
        return "\n".join(
            [
                f"# {title}",
                "",
                "Produced by (all options explicit):",
                "",
                "```",
                self.command,
                "```",
                "",
                f"{self._where()}; solvers {', '.join(cfg.solvers)}; objectives "
                f"{', '.join(cfg.objectives)}; {cfg.executor()}; time limit {tl}.",
                "",
                self.metric_line(),
                "",
                self.tables(),
                "",
                *sim_note,
                *resumed,
                *left_out,
                *error_note,
                "Mean ± sample standard deviation (ddof = 1) over the runs. Distance: total "
                "distance of the plan. Travel time: summed per-robot travel time at robot speed "
                "(no dwell, no turning). Makespan: the time the last robot completes its last "
                "drop-off (service times included). Mean delivery: mean over tasks of the time "
                "the drop-off is complete. Objective value: what the solver minimised. Runtime: "
                "mean solver wall time (after a warm-up solve, so JIT compilation is not "
                f"counted). {gap_note} p vs best: two-sided Wilcoxon signed-rank test of the "
                "per-run objective values against the solver with the lowest mean at that size "
                "(paired: the same instances and seeds).",
                "",
                f"Every solve is in `results.csv` (instance and solver seeds included; column "
                f"`metric` = {cfg.metric}). Box plots: "
                + ", ".join(f"`{p.name}`" for p in self.files if p.suffix == ".png")
                + ".",
                "",
            ]
        )

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``results.csv``, the box plots and ``summary.md`` into ``out_dir``."""
        # matplotlib only when writing
        from mrta.bench.plots import (
            plot_distance_boxplots,
            plot_objective_boxplots,
            plot_sim_time_boxplots,
        )

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        csv_path = out / "results.csv"
        write_results_csv(self.rows, csv_path)
        solvers = self.config.solvers
        plots: list[Path] = []
        for objective in self.objectives:
            rows = [r for r in self.rows if r.objective == objective]
            if objective == "distance":
                plots += plot_distance_boxplots(rows, solvers, out)
                plots += plot_sim_time_boxplots(rows, solvers, out)
            else:
                plots += plot_objective_boxplots(rows, objective, solvers, out)
        md_path = out / "summary.md"
        self.files = [csv_path, md_path, *plots]
        md_path.write_text(self.summary_markdown(), encoding="utf-8")
        return self.files


def make_result(
    config: BenchConfig,
    rows: Sequence[BenchRow],
    command: str,
    space: str | None = None,
    num_resumed: int = 0,
) -> BenchResult:
    """Gaps filled and the summary computed: the result of a sweep's rows."""
    rows = with_gaps(rows)
    solvers = list(dict.fromkeys([*config.solvers, *(r.solver for r in rows)]))
    return BenchResult(config, rows, summarize(rows, solvers), command, space, [], num_resumed)
