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
solver can be benchmarked. Extra per-run measurements (e.g. a simulated
completion time) plug in through ``evaluate_run(problem, plan) -> {column:
value}``; their columns appear in the CSV and the summary table.
"""

from __future__ import annotations

import csv
import math
import multiprocessing
import shlex
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from mrta.bench.stats import SummaryRow, extra_columns, format_table, summarize
from mrta.errors import InputError, MrtaError
from mrta.generate import paper_scenario
from mrta.plan import Plan
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import SOLVERS, Budget, make_params

#: Task counts of the paper's Table 1.
PAPER_SIZES = (5, 10, 20)
#: Runs per size in the paper.
PAPER_RUNS = 10
#: Solvers benchmarked by default, where registered.
PREFERRED_SOLVERS = ("aco", "aco-paper", "pso", "milp")
#: The solver whose proven optima define the gap column.
OPTIMUM_SOLVER = "milp"
#: Default output folder of ``mrta bench paper``.
DEFAULT_OUT_DIR = "bench-paper"

#: ``evaluate_run(problem, plan) -> {column: value}``: extra per-run columns.
#: Must be a module-level function when ``workers > 1`` (it is pickled).
EvaluateRun = Callable[[Problem, Plan], Mapping[str, float]]
#: ``make_instance(num_tasks, seed) -> Problem``; :func:`~mrta.generate.paper_scenario` by default.
MakeInstance = Callable[[int, int], Problem]


def default_solvers() -> list[str]:
    """Those of :data:`PREFERRED_SOLVERS` that are registered, in that order."""
    return [s for s in PREFERRED_SOLVERS if s in SOLVERS]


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
    extra: dict[str, float] = field(default_factory=dict)


#: Fixed CSV columns, in order; extra columns follow.
CSV_COLUMNS = [f.name for f in fields(BenchRow) if f.name != "extra"]
_INT_COLUMNS = {"size", "run", "instance_seed", "solver_seed", "num_iterations"}
_FLOAT_COLUMNS = {"total_distance_m", "travel_time_s", "makespan_s", "runtime_s"}
_OPTIONAL_COLUMNS = {"lower_bound", "gap_to_opt_pct"}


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
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
        extras = [c for c in header if c not in CSV_COLUMNS]
        rows = []
        for line, rec in enumerate(reader, start=2):
            try:
                kw: dict[str, Any] = {}
                for c in CSV_COLUMNS:
                    text = rec[c]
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
    """Validated settings of one benchmark (see :func:`run_paper_bench`)."""

    sizes: tuple[int, ...] = PAPER_SIZES
    runs: int = PAPER_RUNS
    solvers: tuple[str, ...] = ()
    seed: int = 0
    workers: int = 1
    time_limit: float | None = None
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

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
        if out_dir is not None:
            words += ["--out", str(out_dir)]
        return shlex.join(words)


def _check_int(name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(f"{name} must be an integer >= {low}, got {value!r}")


@dataclass(frozen=True)
class _Job:
    size: int
    run: int
    solver: str
    instance_seed: int
    solver_seed: int
    time_limit: float | None
    params: Mapping[str, Any]
    make_instance: MakeInstance
    evaluate_run: EvaluateRun | None


_BASE_NAMES = frozenset(CSV_COLUMNS)


def _run_job(job: _Job) -> BenchRow:
    """Generate the job's instance, solve it, and measure the plan."""
    problem = job.make_instance(job.size, job.instance_seed)
    try:
        result = solve(
            problem,
            job.solver,
            seed=job.solver_seed,
            time_limit=job.time_limit,
            params=job.params,
        )
    except InputError:
        raise
    except MrtaError as exc:  # an expected solver outcome, e.g. no plan within the time limit
        nan = math.nan
        return BenchRow(
            job.size, job.run, job.solver, problem.name, job.instance_seed, job.solver_seed,
            nan, nan, nan, nan, "error", error=str(exc),
        )  # fmt: skip
    extra: dict[str, float] = {}
    if job.evaluate_run is not None:
        for key, value in job.evaluate_run(problem, result.plan).items():
            if key in _BASE_NAMES:
                raise InputError(f"evaluate_run column {key!r} clashes with a built-in column")
            try:
                extra[key] = float(value)
            except (TypeError, ValueError):
                raise InputError(
                    f"evaluate_run column {key!r}: {value!r} is not a number"
                ) from None
    ev = result.evaluation
    return BenchRow(
        size=job.size,
        run=job.run,
        solver=job.solver,
        instance=problem.name,
        instance_seed=job.instance_seed,
        solver_seed=job.solver_seed,
        total_distance_m=ev.total_distance,
        travel_time_s=ev.total_time,
        makespan_s=ev.makespan,
        runtime_s=result.runtime_s,
        status=result.status,
        num_iterations=result.num_iterations,
        lower_bound=result.lower_bound,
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
    files
        Files written (empty until :meth:`write`).
    """

    config: BenchConfig
    rows: list[BenchRow]
    summary: list[SummaryRow]
    command: str
    files: list[Path] = field(default_factory=list)

    def table(self) -> str:
        """The Table-1-like summary table (aligned Markdown)."""
        return format_table(self.summary)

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
                f"Sizes {', '.join(map(str, cfg.sizes))} tasks; {cfg.runs} runs per size; "
                f"solvers {', '.join(cfg.solvers)}; base seed {cfg.seed}; "
                f"{cfg.workers} worker process(es); time limit {tl}.",
                "",
                self.table(),
                "",
                "Mean ± sample standard deviation (ddof = 1) over the runs. Distance: total "
                "distance of the plan. Travel time: summed per-robot travel time at robot speed "
                "(no dwell, no turning). Makespan: the largest per-robot travel time. Runtime: "
                "mean solver wall time (after a warm-up solve, so JIT compilation is not "
                f"counted). {gap_note} p vs best: two-sided Wilcoxon signed-rank test of the "
                "per-run distances against the solver with the lowest mean at that size "
                "(paired: the same instances).",
                "",
                "Every run is in `results.csv` (instance and solver seeds included). "
                "Box plots: "
                + ", ".join(f"`{p.name}`" for p in self.files if p.suffix == ".png")
                + ".",
                "",
            ]
        )

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``results.csv``, the box plots and ``summary.md`` into ``out_dir``."""
        from mrta.bench.plots import plot_distance_boxplots  # matplotlib only when writing

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        csv_path = out / "results.csv"
        write_results_csv(self.rows, csv_path)
        plots = plot_distance_boxplots(self.rows, self.config.solvers, out)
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
    evaluate_run: EvaluateRun | None = None,
    make_instance: MakeInstance = paper_scenario,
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
    out_dir
        Folder for ``results.csv``, ``summary.md`` and the box plots; nothing is
        written when ``None``.
    time_limit
        Wall-clock seconds per solve, or ``None``.
    params
        Solver parameters, ``{solver: {name: value}}``.
    evaluate_run
        Optional ``(problem, plan) -> {column: number}`` adding columns to every
        run (a module-level function when ``workers > 1``).
    make_instance
        ``(num_tasks, seed) -> Problem``; the paper's scenario by default.
    progress
        Show a progress bar on stderr.

    Raises
    ------
    InputError
        For an unknown solver, bad parameter or bad setting.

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
    )
    jobs = [
        _Job(
            size,
            run,
            name,
            instance_seed(config.seed, size, run),
            solver_seed(config.seed, size, run),
            config.time_limit,
            config.params.get(name, {}),
            make_instance,
            evaluate_run,
        )
        for size in config.sizes
        for run in range(config.runs)
        for name in config.solvers
    ]
    rows = _execute(jobs, config, progress)
    order = {name: k for k, name in enumerate(config.solvers)}
    rows.sort(key=lambda r: (config.sizes.index(r.size), r.run, order[r.solver]))
    rows = with_gaps(rows)
    command = config.command(out_dir)
    hooks = [
        what
        for what, custom in (
            ("a custom instance generator", make_instance is not paper_scenario),
            ("an evaluate_run hook", evaluate_run is not None),
        )
        if custom
    ]
    if hooks:
        command += f"  # via the Python API with {' and '.join(hooks)}"
    result = BenchResult(config, rows, summarize(rows, config.solvers), command)
    if out_dir is not None:
        result.write(out_dir)
    return result


def _execute(jobs: Sequence[_Job], config: BenchConfig, progress: bool) -> list[BenchRow]:
    bar = tqdm(
        total=len(jobs), desc="bench paper", unit="solve", file=sys.stderr, disable=not progress
    )
    rows: list[BenchRow] = []
    try:
        if config.workers == 1:
            _warm_up(config.solvers, config.params)
            for job in jobs:
                bar.set_postfix_str(f"{job.size} tasks, {job.solver}", refresh=False)
                rows.append(_run_job(job))
                bar.update()
            return rows
        # Largest instances first, so the pool does not end on one long solve.
        ordered = sorted(jobs, key=lambda j: -j.size)
        # "spawn": fresh interpreters, safe whatever threads this process runs.
        pool = ProcessPoolExecutor(
            max_workers=config.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_warm_up,
            initargs=(config.solvers, config.params),
        )
        try:
            futures: list[Future[BenchRow]] = [pool.submit(_run_job, job) for job in ordered]
            for fut in as_completed(futures):
                rows.append(fut.result())
                bar.update()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return rows
    finally:
        bar.close()
