"""Run a sweep: build its solves, skip those already done, execute the rest, record each at once.

A sweep (:class:`~mrta.bench.config.BenchConfig`) is the cross product of its
instances (with their seeds), solvers and objectives. :func:`run_sweep`
builds every solve, drops those whose :func:`~mrta.bench.records.row_key` is
already in ``results.csv`` when resuming, runs the rest on the chosen
executor (:mod:`mrta.bench.executors`) and appends every finished solve to
``results.csv`` as it arrives (:class:`~mrta.bench.records.ResultsLog`). At
the end the gaps to the proven bounds are filled in, ``results.csv`` is
rewritten in the sweep's order and the report is written
(:mod:`mrta.bench.report`).
"""

from __future__ import annotations

import functools
import json
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from mrta.bench.config import BenchConfig, PaperSource, instance_files, instance_seed, solver_seed
from mrta.bench.executors import (
    Case,
    Context,
    EvaluateRun,
    Group,
    Job,
    MakeCosts,
    run_dask,
    run_inline,
    run_pool,
)
from mrta.bench.records import (
    BenchRow,
    ResultsLog,
    RowKey,
    instance_hash,
    params_text,
    row_key,
)
from mrta.bench.report import BenchResult, make_result
from mrta.bench.simulation import SIM_COLUMNS, make_sim_hook
from mrta.errors import InputError, MrtaWarning
from mrta.generate import paper_scenario
from mrta.problem import Problem, read_instance
from mrta.solvers import SOLVERS, make_params

if TYPE_CHECKING:
    from mrta.maps import FreeSpace

#: ``make_instance(num_tasks, seed) -> Problem``: the generator of ``paper:`` instances.
MakeInstance = Callable[[int, int], Problem]
#: Settings of a sweep, next to its ``results.csv``; ``--resume`` checks them.
SETTINGS_FILE = "sweep.json"


def build_cases(config: BenchConfig, make_instance: MakeInstance) -> list[Case]:
    """Every (instance, seed) of the sweep, in the sweep's order.

    Raises
    ------
    InputError
        For an instance file that does not read, or the same instance twice.
    """
    cases: list[Case] = []
    run = 0
    for src in config.sources:
        if isinstance(src, PaperSource):
            for seed in config.seeds:
                for size in src.sizes:
                    for k in range(src.runs):
                        problem = make_instance(size, instance_seed(seed, size, k))
                        cases.append(
                            Case(
                                problem, size, k, seed, instance_seed(seed, size, k),
                                solver_seed(seed, size, k), instance_hash(problem),
                            )
                        )  # fmt: skip
            continue
        for path in instance_files(src):
            problem = read_instance(path)
            h = instance_hash(problem)
            cases += [Case(problem, problem.num_tasks, run, s, None, s, h) for s in config.seeds]
            run += 1
    seen: dict[tuple[str, int], Case] = {}
    for case in cases:
        first = seen.setdefault((case.instance_hash, case.seed), case)
        if first is not case:
            raise InputError(
                f"instances {first.problem.name!r} (run {first.run}) and {case.problem.name!r} "
                f"(run {case.run}) are the same robots and tasks; give each instance once"
            )
    return cases


def _key(case: Case, job: Job) -> RowKey:
    """:func:`~mrta.bench.records.row_key` of the row this solve will give."""
    return (case.instance_hash, job.solver, job.objective, case.seed, job.params)


def _free_space(config: BenchConfig) -> FreeSpace | None:
    """The map of ``config`` inflated for planning, or ``None`` without one."""
    if config.map_spec is None:
        return None
    from mrta.maps import as_free_space, load_map

    return as_free_space(load_map(config.map_spec), config.robot_radius, config.safety_margin)


def _check_settings(out: Path, config: BenchConfig, resume: bool, overwrite: bool) -> None:
    """Refuse to mix solves of other settings into one results file; record these settings."""
    path = out / SETTINGS_FILE
    settings = config.settings()
    if resume and path.exists():
        try:
            before = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            before = None
        if isinstance(before, dict):
            changed = [k for k in settings if before.get(k) != settings[k]]
            if changed:
                k = changed[0]
                raise InputError(
                    f"{out}: --resume with another {k.replace('_', ' ')} ({settings[k]!r}, the "
                    f"results were made with {before.get(k)!r}); use another --out"
                )
    elif not resume and not overwrite and (out / "results.csv").exists():
        text = (out / "results.csv").read_text(encoding="utf-8")
        if text.count("\n") > 1:
            raise InputError(
                f"{out / 'results.csv'} holds the solves of an earlier sweep: pass --resume to "
                "keep them and run the rest, or --overwrite to start again"
            )
    path.write_text(json.dumps(settings, indent=2) + "\n", encoding="utf-8")


def run_sweep(
    config: BenchConfig,
    out_dir: str | Path | None = None,
    *,
    resume: bool = False,
    overwrite: bool = False,
    command: str | None = None,
    evaluate_run: EvaluateRun | None = None,
    make_instance: MakeInstance = paper_scenario,
    make_costs: MakeCosts | None = None,
    progress: bool = False,
) -> BenchResult:
    """Run every solve of ``config`` and (optionally) write its outputs.

    Parameters
    ----------
    config
        The sweep: instances, solvers, objectives, seeds, executor, map.
    out_dir
        Folder for ``results.csv`` (every solve appended as it finishes),
        ``summary.md`` and the box plots; nothing is written when ``None``.
    resume
        Keep the solves already in ``out_dir/results.csv`` and run only the
        others (a solve is known by instance hash, solver, objective, seed and
        parameters).
    overwrite
        Start a new ``results.csv`` even if one with solves is there.
    command
        The command line that produced the sweep, for ``summary.md``.
    evaluate_run
        Optional ``(problem, plan) -> {column: number}`` adding columns to every
        solve (module-level, so that worker processes can load it).
    make_instance
        ``(num_tasks, seed) -> Problem`` for ``paper:`` sources; the paper's
        scenario by default (on the map's free space when there is a map).
    make_costs
        ``(problem) -> CostMatrices`` for all solvers on an instance; geodesic
        on the map, Euclidean without one, by default.
    progress
        Show a progress bar on stderr counting finished solves.

    Raises
    ------
    InputError
        For a bad setting, an unreadable instance, a results file of other
        settings, or ``resume`` without ``out_dir``.

    Examples
    --------
    >>> res = run_sweep(BenchConfig(sources=["paper:3x2"], solvers=["greedy"], seeds=[0, 1]))
    >>> [(r.size, r.run, r.seed) for r in res.rows]
    [(3, 0, 0), (3, 1, 0), (3, 0, 1), (3, 1, 1)]
    """
    if resume and out_dir is None:
        raise InputError("--resume needs the output folder of the sweep (--out)")
    space = _free_space(config)
    maker = make_instance
    if space is not None and make_instance is paper_scenario:
        maker = functools.partial(paper_scenario, grid=space)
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
    cases = build_cases(config, maker)
    given = {
        name: {k: getattr(prm, k) for k in config.params.get(name, {})}
        for name in config.solvers
        for prm in [make_params(SOLVERS[name].Params, config.params.get(name))]
    }
    ctx = Context(
        cost_maker,
        tuple(hooks),
        config.time_limit,
        config.params,
        {name: SOLVERS[name] for name in config.solvers},
    )
    left_out = config.unsupported()
    for solver, objective in left_out:
        warnings.warn(
            f"solver {solver!r} cannot minimise objective {objective!r}: those solves are "
            "left out of the sweep",
            MrtaWarning,
            stacklevel=2,
        )
    jobs: list[tuple[Case, Job]] = []
    for case in cases:
        for solver in config.solvers:
            for objective in config.objectives:
                if (solver, objective) not in left_out:
                    job = Job(len(jobs), solver, objective, params_text(given[solver]))
                    jobs.append((case, job))
    key_of = {_key(c, j): j.index for c, j in jobs}
    log: ResultsLog | None = None
    done: set[RowKey] = set()
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        _check_settings(out, config, resume, overwrite)
        log = ResultsLog(
            out / "results.csv", resume=resume, extras=SIM_COLUMNS if config.simulate else ()
        )
        done = {row_key(r) for r in log.rows}
    todo: dict[int, Group] = {}
    for case, job in jobs:
        if _key(case, job) not in done:
            todo.setdefault(id(case), (case, []))[1].append(job)
    groups = list(todo.values())
    num_todo = sum(len(g[1]) for g in groups)
    what = "solve + simulate" if config.simulate else "solve"
    words = (command or "").split()
    name = " ".join(words[1:3]) if words[:2] == ["mrta", "bench"] else "bench"
    bar = tqdm(
        total=len(jobs),
        initial=len(jobs) - num_todo,
        desc=f"{name} ({what})",
        unit="solve",
        file=sys.stderr,
        disable=not progress,
    )
    new_rows: list[BenchRow] = []

    def on_row(row: BenchRow) -> None:
        if log is not None:
            log.append(row)
        new_rows.append(row)
        bar.update()

    try:
        if not groups:
            pass
        elif config.dask is not None:
            run_dask(groups, ctx, config.dask, config.workers, config.metric, on_row)
        elif config.workers == 1:
            run_inline(groups, ctx, config.metric, on_row)
        else:
            run_pool(groups, ctx, config.workers, config.metric, on_row)
    finally:
        bar.close()
        if log is not None:
            log.close()
    old = [] if log is None else log.rows[: len(log.rows) - len(new_rows)]
    num_resumed = sum(row_key(r) in key_of for r in old)
    ordered = sorted(
        (r for r in [*old, *new_rows] if row_key(r) in key_of), key=lambda r: key_of[row_key(r)]
    )
    others = [r for r in old if row_key(r) not in key_of]  # an earlier sweep's: kept, after
    if command is None:
        command = f"Python API: mrta.bench.run_sweep({config!r})"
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
            command += f"  # with {' and '.join(custom)}"
    result = make_result(
        config,
        ordered + others,
        command,
        space=None if space is None else space.describe(),
        num_resumed=num_resumed,
    )
    if out_dir is not None:
        result.write(out_dir)
    return result
