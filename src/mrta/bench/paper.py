"""The paper's experiment (section 4: Table 1 and Fig. 3) as one function.

Protocol: for every size (number of tasks) and run, one instance of the
paper's scenario is generated from a seed derived from the base seed, the size
and the run; every solver plans that same instance with a solver seed derived
the same way. Each (size, run, solver) gives one :class:`BenchRow`: total
distance, summed travel time and makespan at robot speed, solver runtime,
status and, when ``milp`` is among the solvers and proved its plan optimal,
the gap of every solver to that optimum.

The harness knows solvers only through the registry
(:data:`mrta.solvers.SOLVERS` and :func:`mrta.solve`), so any registered
solver can be benchmarked. Extra per-run measurements plug in through
``evaluate_run(problem, plan) -> {column: value}``; their columns appear in
the CSV and the summary table.

On a map (``map_spec="default"`` or a ROS map YAML), the instances are drawn in the
map's reachable free space and every solver plans on geodesic cost matrices
(shortest paths around the inflated obstacles), computed once per instance and
shared by all solvers. With ``simulate=True`` (the default on a map) every plan
is also driven in the fleet simulator (:mod:`mrta.sim`, around the walls when
there is a map) and the runs gain the simulated completion time
(:mod:`mrta.bench.simulation`).
"""

from __future__ import annotations

import csv
import functools
import math
import multiprocessing
import shlex
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from mrta.bench.defaults import (
    DEFAULT_OUT_DIR,
    OPTIMUM_SOLVER,
    PAPER_RUNS,
    PAPER_SIZES,
    default_solvers,
)
from mrta.bench.simulation import SimTotals, make_sim_hook, sim_totals, table_columns
from mrta.bench.stats import SummaryRow, extra_columns, format_table, summarize
from mrta.costs import CostMatrices
from mrta.errors import InputError, MrtaError
from mrta.generate import paper_scenario
from mrta.plan import Plan
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import SOLVERS, Budget, make_params

if TYPE_CHECKING:
    from mrta.maps import FreeSpace

#: ``evaluate_run(problem, plan) -> {column: value}``: extra per-run columns.
#: Must be a module-level function when ``workers > 1`` (it is pickled).
EvaluateRun = Callable[[Problem, Plan], Mapping[str, float]]
#: ``make_instance(num_tasks, seed) -> Problem``; :func:`~mrta.generate.paper_scenario` by default.
MakeInstance = Callable[[int, int], Problem]
#: ``make_costs(problem) -> CostMatrices``: the matrices every solver plans on
#: (Euclidean when not given). Must be picklable when ``workers > 1``.
MakeCosts = Callable[[Problem], CostMatrices]


def _derive_seed(seed: int, size: int, run: int, stream: int) -> int:
    state = np.random.SeedSequence([seed, size, run, stream]).generate_state(1, np.uint32)
    return int(state[0])


def instance_seed(seed: int, size: int, run: int) -> int:
    """Seed of the instance of ``run`` at ``size`` tasks, from the base ``seed``.

    Examples
    --------
    >>> instance_seed(0, 5, 0) == instance_seed(0, 5, 0) != instance_seed(0, 5, 1)
    True
    """
    return _derive_seed(seed, size, run, 0)


def solver_seed(seed: int, size: int, run: int) -> int:
    """Seed given to every solver on the instance of ``run`` at ``size`` tasks."""
    return _derive_seed(seed, size, run, 1)


@dataclass(frozen=True)
class BenchRow:
    """One solve of the benchmark: one solver on one instance.

    Attributes
    ----------
    size, run, solver
        Number of tasks, run index (from 0) and solver name.
    instance, instance_seed, solver_seed
        Instance name and the seeds that reproduce the instance and the solve.
    total_distance_m
        Total distance of the plan in metres (``nan`` if the solver failed).
    travel_time_s, makespan_s
        Summed and largest per-robot travel time at robot speed, in seconds.
    runtime_s
        Solver wall time in seconds.
    status
        Solver status (``optimal``, ``feasible``, ``time_limit``, ...) or ``error``.
    num_iterations
        Iterations the solver reported.
    lower_bound
        Proven lower bound on the optimum, if the solver gave one.
    gap_to_opt_pct
        ``100 * (distance - optimum) / optimum`` against the proven optimum of
        :data:`OPTIMUM_SOLVER` on the same instance; ``None`` when unknown.
    error
        The solver's error message when ``status == "error"``.
    metric
        What the distances measure: ``euclidean`` (straight lines) or
        ``geodesic`` (shortest paths around a map's obstacles).
    extra
        Columns added by an ``evaluate_run`` hook (e.g. ``sim_time_s``).
    """

    size: int
    run: int
    solver: str
    instance: str
    instance_seed: int
    solver_seed: int
    total_distance_m: float
    travel_time_s: float
    makespan_s: float
    runtime_s: float
    status: str
    num_iterations: int = 0
    lower_bound: float | None = None
    gap_to_opt_pct: float | None = None
    error: str = ""
    metric: str = "euclidean"
    extra: dict[str, float] = field(default_factory=dict)


#: Fixed CSV columns, in order; extra columns follow.
CSV_COLUMNS = [f.name for f in fields(BenchRow) if f.name != "extra"]
_INT_COLUMNS = {"size", "run", "instance_seed", "solver_seed", "num_iterations"}
_FLOAT_COLUMNS = {"total_distance_m", "travel_time_s", "makespan_s", "runtime_s"}
_OPTIONAL_COLUMNS = {"lower_bound", "gap_to_opt_pct"}
#: Columns a CSV may lack (written by an older version), with the value they then take.
_DEFAULTED_COLUMNS = {"metric": "euclidean"}


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return str(value)


def write_results_csv(rows: Sequence[BenchRow], path: str | Path) -> None:
    """Write every run to ``path`` (floats at full precision; empty = unknown)."""
    extras = extra_columns(rows)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow([*CSV_COLUMNS, *extras])
        for row in rows:
            writer.writerow(
                [_cell(getattr(row, c)) for c in CSV_COLUMNS]
                + [_cell(row.extra.get(name)) for name in extras]
            )


def read_results_csv(path: str | Path) -> list[BenchRow]:
    """Read a ``results.csv`` written by :func:`write_results_csv`.

    Raises
    ------
    InputError
        If a column is missing or a value does not parse.
    """
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        missing = [c for c in CSV_COLUMNS if c not in header and c not in _DEFAULTED_COLUMNS]
        if missing:
            raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
        extras = [c for c in header if c not in CSV_COLUMNS]
        rows = []
        for line, rec in enumerate(reader, start=2):
            try:
                kw: dict[str, Any] = {}
                for c in CSV_COLUMNS:
                    text = rec[c] if c in header else _DEFAULTED_COLUMNS[c]
                    if c in _INT_COLUMNS:
                        kw[c] = int(text)
                    elif c in _FLOAT_COLUMNS:
                        kw[c] = float(text) if text else math.nan
                    elif c in _OPTIONAL_COLUMNS:
                        kw[c] = float(text) if text else None
                    else:
                        kw[c] = text
                kw["extra"] = {c: float(rec[c]) for c in extras if rec[c]}
            except (TypeError, ValueError) as exc:
                raise InputError(f"{path}, line {line}: {exc}") from None
            rows.append(BenchRow(**kw))
    return rows


@dataclass(frozen=True)
class BenchConfig:
    """Validated settings of one benchmark (see :func:`run_paper_bench`).

    ``map_spec`` names the map (a ROS map YAML path or ``"default"``) and
    ``robot_radius`` / ``safety_margin`` its inflation (``None``: 0.105 m and
    0 m); ``simulate`` drives every plan in the simulator, ``dwell`` seconds at
    every pickup and drop-off.
    """

    sizes: tuple[int, ...] = PAPER_SIZES
    runs: int = PAPER_RUNS
    solvers: tuple[str, ...] = ()
    seed: int = 0
    workers: int = 1
    time_limit: float | None = None
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    map_spec: str | None = None
    robot_radius: float | None = None
    safety_margin: float | None = None
    simulate: bool = False
    dwell: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "sizes", tuple(self.sizes))
        object.__setattr__(self, "solvers", tuple(self.solvers or default_solvers()))
        object.__setattr__(self, "params", {s: dict(p) for s, p in self.params.items()})
        if not self.sizes:
            raise InputError("need at least one size")
        for size in self.sizes:
            if isinstance(size, bool) or not isinstance(size, int) or size < 1:
                raise InputError(f"sizes must be integers >= 1, got {size!r}")
        if len(set(self.sizes)) != len(self.sizes):
            raise InputError(f"sizes repeat: {','.join(map(str, self.sizes))}")
        _check_int("runs", self.runs, 1)
        _check_int("workers", self.workers, 1)
        _check_int("seed", self.seed, 0)
        if not self.solvers:
            raise InputError("no solver given and none of the default solvers is registered")
        for name in self.solvers:
            if name not in SOLVERS:
                raise InputError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}")
        if len(set(self.solvers)) != len(self.solvers):
            raise InputError(f"solvers repeat: {','.join(self.solvers)}")
        if self.time_limit is not None:
            Budget(self.time_limit)  # raises InputError unless positive and finite
        for name, prm in self.params.items():
            if name not in self.solvers:
                raise InputError(
                    f"parameters given for solver {name!r}, which is not benchmarked "
                    f"(solvers: {', '.join(self.solvers)})"
                )
            try:
                make_params(SOLVERS[name].Params, prm)
            except InputError as exc:
                raise InputError(f"solver {name!r}: {exc}") from None
        if self.map_spec is not None:
            if not isinstance(self.map_spec, str) or not self.map_spec:
                raise InputError(f"map must be a map file path or 'default', got {self.map_spec!r}")
        elif self.robot_radius is not None or self.safety_margin is not None:
            raise InputError("--robot-radius and --safety-margin need --map")
        for name in ("robot_radius", "safety_margin", "dwell"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _check_length(name.replace("_", " "), value))
        if not isinstance(self.simulate, bool):
            raise InputError(f"simulate must be True or False, got {self.simulate!r}")
        if self.dwell and not self.simulate:
            raise InputError("--dwell applies only with simulation (--simulate)")

    @property
    def metric(self) -> str:
        """What the distances measure: ``geodesic`` on a map, else ``euclidean``."""
        return "euclidean" if self.map_spec is None else "geodesic"

    def command(self, out_dir: str | Path | None = DEFAULT_OUT_DIR) -> str:
        """The ``mrta bench paper`` command line that runs this setting, all options explicit."""
        words = [
            "mrta",
            "bench",
            "paper",
            "--sizes",
            ",".join(map(str, self.sizes)),
            "--runs",
            str(self.runs),
            "--solvers",
            ",".join(self.solvers),
            "--seed",
            str(self.seed),
            "--workers",
            str(self.workers),
        ]
        if self.time_limit is not None:
            words += ["--time-limit", f"{self.time_limit:g}"]
        for solver, prm in self.params.items():
            for key, value in prm.items():
                words += ["--param", f"{solver}.{key}={value}"]
        if self.map_spec is not None:
            words += ["--map", self.map_spec]
            if self.robot_radius is not None:
                words += ["--robot-radius", f"{self.robot_radius:g}"]
            if self.safety_margin is not None:
                words += ["--safety-margin", f"{self.safety_margin:g}"]
        words.append("--simulate" if self.simulate else "--no-simulate")
        if self.simulate:
            words += ["--dwell", f"{self.dwell:g}"]
        if out_dir is not None:
            words += ["--out", str(out_dir)]
        return shlex.join(words)


def _check_length(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise InputError(f"{name} must be >= 0 and finite, got {value!r}")
    return v


def _check_int(name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(f"{name} must be an integer >= {low}, got {value!r}")


@dataclass(frozen=True)
class _Context:
    """What every job of one benchmark shares (sent once to each worker process)."""

    make_instance: MakeInstance
    make_costs: MakeCosts | None
    hooks: tuple[EvaluateRun, ...]
    time_limit: float | None
    params: Mapping[str, Mapping[str, Any]]


@dataclass(frozen=True)
class _Instance:
    """One (size, run): the instance all solvers plan."""

    size: int
    run: int
    instance_seed: int
    solver_seed: int


@dataclass(frozen=True)
class _Job:
    """One solver on one prepared instance (its cost matrices computed once, shared)."""

    instance: _Instance
    solver: str
    problem: Problem
    costs: CostMatrices | None


_BASE_NAMES = frozenset(CSV_COLUMNS)


def _prepare(inst: _Instance, ctx: _Context) -> tuple[Problem, CostMatrices | None]:
    """Generate the instance and the matrices every solver plans it on."""
    problem = ctx.make_instance(inst.size, inst.instance_seed)
    costs = None if ctx.make_costs is None else ctx.make_costs(problem)
    return problem, costs


def _run_job(job: _Job, ctx: _Context) -> BenchRow:
    """Solve the job's instance with its solver and measure the plan (hooks included)."""
    inst, problem = job.instance, job.problem
    metric = "euclidean" if job.costs is None else job.costs.metric
    try:
        result = solve(
            problem,
            job.solver,
            seed=inst.solver_seed,
            time_limit=ctx.time_limit,
            params=ctx.params.get(job.solver, {}),
            costs=job.costs,
        )
    except InputError:
        raise
    except MrtaError as exc:  # an expected solver outcome, e.g. no plan within the time limit
        nan = math.nan
        return BenchRow(
            inst.size, inst.run, job.solver, problem.name, inst.instance_seed, inst.solver_seed,
            nan, nan, nan, nan, "error", error=str(exc), metric=metric,
        )  # fmt: skip
    extra: dict[str, float] = {}
    for hook in ctx.hooks:
        for key, value in hook(problem, result.plan).items():
            if key in _BASE_NAMES:
                raise InputError(f"evaluate_run column {key!r} clashes with a built-in column")
            if key in extra:
                raise InputError(f"evaluate_run column {key!r} is given twice")
            try:
                extra[key] = float(value)
            except (TypeError, ValueError):
                raise InputError(
                    f"evaluate_run column {key!r}: {value!r} is not a number"
                ) from None
    ev = result.evaluation
    return BenchRow(
        size=inst.size,
        run=inst.run,
        solver=job.solver,
        instance=problem.name,
        instance_seed=inst.instance_seed,
        solver_seed=inst.solver_seed,
        total_distance_m=ev.total_distance,
        travel_time_s=ev.total_time,
        makespan_s=ev.makespan,
        runtime_s=result.runtime_s,
        status=result.status,
        num_iterations=result.num_iterations,
        lower_bound=result.lower_bound,
        metric=ev.metric,
        extra=extra,
    )


def _warm_up(solvers: Sequence[str], params: Mapping[str, Mapping[str, Any]]) -> None:
    """Solve a tiny instance with every solver so JIT compilation is not timed."""
    problem = paper_scenario(3, 0)
    for name in solvers:
        try:
            solve(problem, name, seed=0, params=params.get(name))
        except InputError:
            raise
        except MrtaError:
            pass  # the real runs record the solver's error


#: The benchmark's shared context inside a worker process (set by :func:`_init_worker`).
_WORKER_CONTEXT: _Context | None = None


def _init_worker(ctx: _Context, solvers: Sequence[str]) -> None:
    global _WORKER_CONTEXT
    _WORKER_CONTEXT = ctx
    _warm_up(solvers, ctx.params)


def _worker_context() -> _Context:
    if _WORKER_CONTEXT is None:  # pragma: no cover - the pool's initializer sets it
        raise RuntimeError("benchmark worker used without its initializer")
    return _WORKER_CONTEXT


def _prepare_in_worker(inst: _Instance) -> tuple[Problem, CostMatrices | None]:
    return _prepare(inst, _worker_context())


def _run_job_in_worker(job: _Job) -> BenchRow:
    return _run_job(job, _worker_context())


def with_gaps(rows: Iterable[BenchRow], optimum_solver: str = OPTIMUM_SOLVER) -> list[BenchRow]:
    """Fill ``gap_to_opt_pct`` from the proven optima of ``optimum_solver``.

    A run's optimum is known when ``optimum_solver`` ran on the same instance and
    reported status ``optimal``; other runs keep ``None``.
    """
    rows = list(rows)
    optimum = {
        (r.size, r.run): r.total_distance_m
        for r in rows
        if r.solver == optimum_solver and r.status == "optimal"
    }
    out = []
    for r in rows:
        opt = optimum.get((r.size, r.run))
        gap = None
        if opt is not None and math.isfinite(r.total_distance_m):
            if opt > 0:
                gap = 100.0 * (r.total_distance_m - opt) / opt
                if -1e-9 < gap < 0:  # float noise on an equal cost
                    gap = 0.0
            elif r.total_distance_m <= 1e-12:
                gap = 0.0
        out.append(replace(r, gap_to_opt_pct=gap))
    return out


@dataclass
class BenchResult:
    """Everything one benchmark produced.

    Attributes
    ----------
    config
        The validated settings.
    rows
        One :class:`BenchRow` per (size, run, solver), sorted in that order.
    summary
        Aggregates per size and solver (see :func:`mrta.bench.stats.summarize`).
    command
        The command line that reproduces it.
    space
        How the map was inflated (``None`` without a map), for the text.
    files
        Files written (empty until :meth:`write`).
    """

    config: BenchConfig
    rows: list[BenchRow]
    summary: list[SummaryRow]
    command: str
    space: str | None = None
    files: list[Path] = field(default_factory=list)

    @property
    def sim(self) -> SimTotals | None:
        """Simulation counts over all runs (``None`` when nothing was simulated)."""
        return sim_totals(self.rows)

    def table(self) -> str:
        """The Table-1-like summary table (aligned Markdown)."""
        return format_table(self.summary, columns=table_columns(extra_columns(self.rows)))

    def metric_line(self) -> str:
        """One sentence: what the distances measure."""
        if self.config.map_spec is None:
            return "Distances are Euclidean (straight lines; no map)."
        return (
            f"Distances are geodesic: shortest paths around the obstacles of map "
            f"`{self.config.map_spec}` ({self.space}); every solver planned on the same geodesic "
            "cost matrices, computed once per instance."
        )

    def summary_markdown(self) -> str:
        """Contents of ``summary.md``: the command, the table and what its columns mean."""
        cfg = self.config
        tl = "none" if cfg.time_limit is None else f"{cfg.time_limit:g} s per solve"
        gap_note = (
            f"`{OPTIMUM_SOLVER}` is among the solvers: the gap is "
            f"`100 * (distance - optimum) / optimum` on the runs where it proved optimality."
            if OPTIMUM_SOLVER in cfg.solvers
            else f"`{OPTIMUM_SOLVER}` was not run, so no gap to the optimum is known."
        )
        where = (
            "the paper's scenario"
            if cfg.map_spec is None
            else f"the paper's scenario in the reachable free space of map `{cfg.map_spec}`"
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
        return "\n".join(
            [
                "# mrta bench paper",
                "",
                "Produced by (all options explicit):",
                "",
                "```",
                self.command,
                "```",
                "",
                f"Instances: {where}. Sizes {', '.join(map(str, cfg.sizes))} tasks; "
                f"{cfg.runs} runs per size; solvers {', '.join(cfg.solvers)}; base seed "
                f"{cfg.seed}; {cfg.workers} worker process(es); time limit {tl}.",
                "",
                self.metric_line(),
                "",
                self.table(),
                "",
                *sim_note,
                "Mean ± sample standard deviation (ddof = 1) over the runs. Distance: total "
                "distance of the plan. Travel time: summed per-robot travel time at robot speed "
                "(no dwell, no turning). Makespan: the largest per-robot travel time. Runtime: "
                "mean solver wall time (after a warm-up solve, so JIT compilation is not "
                f"counted). {gap_note} p vs best: two-sided Wilcoxon signed-rank test of the "
                "per-run distances against the solver with the lowest mean at that size "
                "(paired: the same instances).",
                "",
                f"Every run is in `results.csv` (instance and solver seeds included; column "
                f"`metric` = {cfg.metric}). Box plots: "
                + ", ".join(f"`{p.name}`" for p in self.files if p.suffix == ".png")
                + ".",
                "",
            ]
        )

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``results.csv``, the box plots and ``summary.md`` into ``out_dir``."""
        # matplotlib only when writing
        from mrta.bench.plots import plot_distance_boxplots, plot_sim_time_boxplots

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        csv_path = out / "results.csv"
        write_results_csv(self.rows, csv_path)
        plots = plot_distance_boxplots(self.rows, self.config.solvers, out)
        plots += plot_sim_time_boxplots(self.rows, self.config.solvers, out)
        md_path = out / "summary.md"
        self.files = [csv_path, md_path, *plots]
        md_path.write_text(self.summary_markdown(), encoding="utf-8")
        return self.files


def run_paper_bench(
    sizes: Sequence[int] = PAPER_SIZES,
    runs: int = PAPER_RUNS,
    solvers: Sequence[str] | None = None,
    seed: int = 0,
    workers: int = 1,
    out_dir: str | Path | None = None,
    *,
    time_limit: float | None = None,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    map_spec: str | None = None,
    robot_radius: float | None = None,
    safety_margin: float | None = None,
    simulate: bool | None = None,
    dwell: float = 0.0,
    evaluate_run: EvaluateRun | None = None,
    make_instance: MakeInstance = paper_scenario,
    make_costs: MakeCosts | None = None,
    progress: bool = False,
) -> BenchResult:
    """Run the paper's experiment and (optionally) write its outputs.

    Parameters
    ----------
    sizes
        Numbers of tasks, one instance per size and run.
    runs
        Runs (instances) per size.
    solvers
        Registered solver names; :func:`default_solvers` if not given.
    seed
        Base seed (>= 0); instance and solver seeds derive from it, the size and
        the run (:func:`instance_seed`, :func:`solver_seed`).
    workers
        Parallel worker processes (1 runs everything in this process).
        Instance preparation, solves and simulations all run in them.
    out_dir
        Folder for ``results.csv``, ``summary.md`` and the box plots; nothing is
        written when ``None``.
    time_limit
        Wall-clock seconds per solve, or ``None``.
    params
        Solver parameters, ``{solver: {name: value}}``.
    map_spec
        A ROS map YAML file or ``"default"`` (the embedded warehouse): tasks
        are drawn in its reachable free space and every solver plans on
        geodesic distances (computed once per instance). ``None``: no map,
        Euclidean distances.
    robot_radius, safety_margin
        Inflation of the map in metres (default 0.105 m and 0 m) for drawing
        the tasks and planning. The simulated robots get ``robot_radius`` as
        body radius and are routed around the map's walls by the simulator
        (body radius plus its own path margin, :class:`mrta.sim.SimConfig`).
    simulate
        Drive every plan in the fleet simulator (:mod:`mrta.bench.simulation`);
        ``None`` means on with a map, off without.
    dwell
        Seconds the simulated robots stand at every pickup and drop-off.
    evaluate_run
        Optional ``(problem, plan) -> {column: number}`` adding columns to every
        run (a module-level function when ``workers > 1``).
    make_instance
        ``(num_tasks, seed) -> Problem``; the paper's scenario by default (on
        the map's free space when ``map_spec`` is given).
    make_costs
        ``(problem) -> CostMatrices`` for all solvers on an instance; geodesic
        on ``map_spec``, Euclidean without one, by default.
    progress
        Show a progress bar on stderr (it counts solves, simulation included).

    Raises
    ------
    InputError
        For an unknown solver, bad parameter, bad setting, or a map the
        paper's robots do not fit on.

    Examples
    --------
    >>> res = run_paper_bench(sizes=[3], runs=2, solvers=["aco-paper"])
    >>> [(r.size, r.run, r.solver) for r in res.rows]
    [(3, 0, 'aco-paper'), (3, 1, 'aco-paper')]
    """
    config = BenchConfig(
        sizes=tuple(sizes),
        runs=runs,
        solvers=tuple(solvers or ()),
        seed=seed,
        workers=workers,
        time_limit=time_limit,
        params=params or {},
        map_spec=None if map_spec is None else str(map_spec),
        robot_radius=robot_radius,
        safety_margin=safety_margin,
        simulate=(map_spec is not None) if simulate is None else simulate,
        dwell=dwell,
    )
    space = _free_space(config)
    instance_maker = make_instance
    if space is not None and make_instance is paper_scenario:
        instance_maker = functools.partial(paper_scenario, grid=space)
    cost_maker = make_costs
    if cost_maker is None and space is not None:
        from mrta.geodesic import geodesic_costs

        cost_maker = functools.partial(geodesic_costs, grid=space)
    hooks: list[EvaluateRun] = []
    if config.simulate:
        from mrta.sim import SimConfig

        settings: dict[str, Any] = {"dwell_pickup": config.dwell, "dwell_dropoff": config.dwell}
        if config.robot_radius is not None:
            settings["radius"] = config.robot_radius
        # The simulator gets the map itself, not the planner's inflation: it routes the
        # robots on the body radius plus its own path margin. Routing on the safety margin
        # as well narrows the passages enough to deadlock robots in them (measured: with
        # --safety-margin 0.05 on the warehouse map, 2 of 120 runs collided or got stuck
        # that way, none with the map itself).
        hooks.append(make_sim_hook(None if space is None else space.grid, SimConfig(**settings)))
    if evaluate_run is not None:
        hooks.append(evaluate_run)
    ctx = _Context(instance_maker, cost_maker, tuple(hooks), config.time_limit, config.params)
    instances = [
        _Instance(
            size, run, instance_seed(config.seed, size, run), solver_seed(config.seed, size, run)
        )
        for size in config.sizes
        for run in range(config.runs)
    ]
    # The first instance here: a map the robots do not fit on fails before any work starts.
    instance_maker(instances[0].size, instances[0].instance_seed)
    rows = _execute(instances, ctx, config, progress)
    order = {name: k for k, name in enumerate(config.solvers)}
    rows.sort(key=lambda r: (config.sizes.index(r.size), r.run, order[r.solver]))
    rows = with_gaps(rows)
    command = config.command(out_dir)
    custom = [
        what
        for what, is_custom in (
            ("a custom instance generator", make_instance is not paper_scenario),
            ("custom cost matrices", make_costs is not None),
            ("an evaluate_run hook", evaluate_run is not None),
        )
        if is_custom
    ]
    if custom:
        command += f"  # via the Python API with {' and '.join(custom)}"
    result = BenchResult(
        config,
        rows,
        summarize(rows, config.solvers),
        command,
        space=None if space is None else space.describe(),
    )
    if out_dir is not None:
        result.write(out_dir)
    return result


def _free_space(config: BenchConfig) -> FreeSpace | None:
    """The map of ``config`` inflated for planning, or ``None`` without one."""
    if config.map_spec is None:
        return None
    from mrta.maps import as_free_space, load_map

    return as_free_space(load_map(config.map_spec), config.robot_radius, config.safety_margin)


def _execute(
    instances: Sequence[_Instance], ctx: _Context, config: BenchConfig, progress: bool
) -> list[BenchRow]:
    """Prepare every instance, then run every solver on it; one bar step per solve."""
    solvers = config.solvers
    what = "solve + simulate" if config.simulate else "solve"
    bar = tqdm(
        total=len(instances) * len(solvers),
        desc=f"bench paper ({what})",
        unit="run",
        file=sys.stderr,
        disable=not progress,
    )
    rows: list[BenchRow] = []
    try:
        if config.workers == 1:
            _warm_up(solvers, ctx.params)
            for inst in instances:
                problem, costs = _prepare(inst, ctx)
                for name in solvers:
                    bar.set_postfix_str(f"{inst.size} tasks, {name}", refresh=False)
                    rows.append(_run_job(_Job(inst, name, problem, costs), ctx))
                    bar.update()
            return rows
        # "spawn": fresh interpreters, safe whatever threads this process runs.
        pool = ProcessPoolExecutor(
            max_workers=config.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(ctx, solvers),
        )
        try:
            # Largest instances first, so the pool does not end on one long run. Each
            # prepared instance (its cost matrices computed once) fans out to its solvers.
            pending: dict[Future[Any], _Instance | None] = {
                pool.submit(_prepare_in_worker, inst): inst
                for inst in sorted(instances, key=lambda i: -i.size)
            }
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    prepared = pending.pop(fut)
                    if prepared is None:
                        rows.append(fut.result())
                        bar.update()
                        continue
                    problem, costs = fut.result()
                    for name in solvers:
                        job = _Job(prepared, name, problem, costs)
                        pending[pool.submit(_run_job_in_worker, job)] = None
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return rows
    finally:
        bar.close()
