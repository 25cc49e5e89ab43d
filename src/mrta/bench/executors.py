"""Where the solves of a sweep run: in this process, a local process pool or a Dask cluster.

All three run the same two job functions, :func:`prepare` (the cost matrices
of an instance, computed once and shared by its solves) and :func:`run_solve`
(one solve and its measurements), and hand every finished solve to
``on_row`` in the calling process as soon as it is known, so that the
caller can record it at once. A solve that raises becomes an error row
inside the job; a worker process that dies becomes an error row of the solve
it was running (the local pool runs the solves it had in flight again, each
alone, to find which one; Dask retries a task on other workers and gives up
after ``distributed.scheduler.allowed-failures`` deaths), and the sweep goes
on. Results do not depend on the executor: every job gets the same inputs and
seeds wherever it runs, and JIT compilation is warmed up in every process
before its first timed solve.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import multiprocessing
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from mrta.bench.records import CSV_COLUMNS, BenchRow
from mrta.costs import CostMatrices
from mrta.errors import InputError
from mrta.generate import paper_scenario
from mrta.plan import Plan
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import SOLVERS

#: ``evaluate_run(problem, plan) -> {column: value}``: extra per-solve columns.
#: Must be picklable (a module-level function) for worker processes.
EvaluateRun = Callable[[Problem, Plan], Mapping[str, float]]
#: ``make_costs(problem) -> CostMatrices``: the matrices every solver plans on
#: (Euclidean when not given). Must be picklable for worker processes.
MakeCosts = Callable[[Problem], CostMatrices]
#: Called in the sweep's own process with every finished solve.
OnRow = Callable[[BenchRow], None]


@dataclass(frozen=True)
class Context:
    """What every job of one sweep shares (sent once to each worker).

    ``solvers`` carries the solver classes, so a solver registered in the
    calling process is known in the workers too (its module must be
    importable there).
    """

    make_costs: MakeCosts | None
    hooks: tuple[EvaluateRun, ...]
    time_limit: float | None
    params: Mapping[str, Mapping[str, Any]]
    solvers: Mapping[str, type[Any]]


@dataclass(frozen=True)
class Case:
    """One instance with one seed of the sweep: what its solves share."""

    problem: Problem
    size: int
    run: int
    seed: int
    instance_seed: int | None
    solver_seed: int
    instance_hash: str


@dataclass(frozen=True)
class Job:
    """One solve: a solver and an objective on a case. ``index``: its place in the sweep."""

    index: int
    solver: str
    objective: str
    params: str


#: A case and its solves still to run.
Group = tuple[Case, list[Job]]


def error_row(case: Case, job: Job, message: str, metric: str) -> BenchRow:
    """The row of a solve that produced no plan."""
    nan = math.nan
    return BenchRow(
        case.size, case.run, job.solver, case.problem.name, case.instance_seed, case.solver_seed,
        nan, nan, nan, nan, "error", error=message, metric=metric, objective=job.objective,
        seed=case.seed, instance_hash=case.instance_hash, params=job.params,
    )  # fmt: skip


def prepare(ctx: Context, problem: Problem) -> CostMatrices | None:
    """The cost matrices every solver plans ``problem`` on (``None``: Euclidean, by solve)."""
    return None if ctx.make_costs is None else ctx.make_costs(problem)


#: (solver, objective) pairs warmed up in this process (JIT compilation is not timed).
_WARM: set[tuple[str, str]] = set()


def _warm_up(ctx: Context, name: str, objective: str) -> None:
    if (name, objective) in _WARM:
        return
    _WARM.add((name, objective))
    if name == "aco":  # its kernel sets compiled (a cold cache) and loaded before the clocks
        from mrta.solvers import warm

        warm.warm_up_all(load=True)
    with contextlib.suppress(Exception):  # the timed solve records the solver's error
        problem, params = paper_scenario(3, 0), ctx.params.get(name)
        # under the sweep's time limit: parameters may make a solve stop by time alone
        solve(problem, name, params=params, objective=objective, time_limit=ctx.time_limit)


def run_solve(ctx: Context, case: Case, job: Job, costs: CostMatrices | None) -> BenchRow:
    """Solve ``case`` with ``job``'s solver and measure the plan; errors become an error row."""
    metric = "euclidean" if costs is None else costs.metric
    for name, cls in ctx.solvers.items():
        SOLVERS.setdefault(name, cls)
    try:
        _warm_up(ctx, job.solver, job.objective)
        result = solve(
            case.problem,
            job.solver,
            seed=case.solver_seed,
            time_limit=ctx.time_limit,
            params=ctx.params.get(job.solver, {}),
            costs=costs,
            objective=job.objective,
        )
        extra = _hook_columns(ctx, case.problem, result.plan)
    except Exception as exc:  # recorded, and the sweep goes on
        return error_row(case, job, _describe(exc), metric)
    ev = result.evaluation
    return BenchRow(
        size=case.size,
        run=case.run,
        solver=job.solver,
        instance=case.problem.name,
        instance_seed=case.instance_seed,
        solver_seed=case.solver_seed,
        total_distance_m=ev.total_distance,
        travel_time_s=ev.total_time,
        makespan_s=ev.makespan,
        runtime_s=result.runtime_s,
        status=result.status,
        num_iterations=result.num_iterations,
        lower_bound=result.lower_bound,
        metric=ev.metric,
        objective=job.objective,
        seed=case.seed,
        instance_hash=case.instance_hash,
        params=job.params,
        mean_delivery_time_s=ev.mean_delivery_time,
        objective_value=ev.objective_value,
        extra=extra,
    )


def _describe(exc: BaseException) -> str:
    """An exception in one line; the type named unless it is one of mrta's own."""
    from mrta.errors import MrtaError

    text = str(exc) or type(exc).__name__
    return text if isinstance(exc, MrtaError) else f"{type(exc).__name__}: {text}"


_BASE_NAMES = frozenset(CSV_COLUMNS)


def _hook_columns(ctx: Context, problem: Problem, plan: Plan) -> dict[str, float]:
    extra: dict[str, float] = {}
    for hook in ctx.hooks:
        for key, value in hook(problem, plan).items():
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
    return extra


def _prepared(
    ctx: Context, case: Case, jobs: Sequence[Job], metric: str, on_row: OnRow
) -> tuple[bool, CostMatrices | None]:
    """:func:`prepare` in this process; on an error, error rows for ``jobs``."""
    try:
        return True, prepare(ctx, case.problem)
    except Exception as exc:  # recorded, and the sweep goes on
        for job in jobs:
            on_row(error_row(case, job, _describe(exc), metric))
        return False, None


def run_inline(groups: Sequence[Group], ctx: Context, metric: str, on_row: OnRow) -> None:
    """Run every solve here, one after the other."""
    for case, jobs in groups:
        ok, costs = _prepared(ctx, case, jobs, metric, on_row)
        if ok:
            for job in jobs:
                on_row(run_solve(ctx, case, job, costs))


# --- local process pool ------------------------------------------------------------------

_POOL_CONTEXT: Context | None = None
_POOL_STARTED: Any = None  # a multiprocessing queue: what each worker starts


def _init_pool_worker(ctx: Context, started: Any) -> None:
    global _POOL_CONTEXT, _POOL_STARTED
    _POOL_CONTEXT, _POOL_STARTED = ctx, started


def _pool_context() -> Context:
    if _POOL_CONTEXT is None:  # pragma: no cover - the pool's initializer sets it
        raise RuntimeError("benchmark worker used without its initializer")
    return _POOL_CONTEXT


def _pool_prepare(key: int, problem: Problem) -> CostMatrices | None:
    _POOL_STARTED.put(key)
    return prepare(_pool_context(), problem)


def _pool_solve(key: int, case: Case, job: Job, costs: CostMatrices | None) -> BenchRow:
    _POOL_STARTED.put(key)
    return run_solve(_pool_context(), case, job, costs)


@dataclass(frozen=True)
class _Item:
    """A pool task: preparing a case (``job is None``) or one solve of it."""

    key: int
    case: Case
    jobs: tuple[Job, ...]
    job: Job | None = None
    costs: CostMatrices | None = None


class _Pool:
    """A spawn-started process pool that survives the death of a worker."""

    def __init__(self, ctx: Context, workers: int, metric: str, on_row: OnRow) -> None:
        self.ctx, self.workers, self.metric, self.on_row = ctx, workers, metric, on_row
        self.mp = multiprocessing.get_context("spawn")  # fresh interpreters, whatever threads run
        self.started = self.mp.SimpleQueue()
        self.pool = self._new_pool()
        self.pending: dict[Future[Any], _Item] = {}
        self.next_key = 0

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=self.mp,
            initializer=_init_pool_worker,
            initargs=(self.ctx, self.started),
        )

    def item(
        self, case: Case, jobs: Sequence[Job], job: Job | None = None, costs: Any = None
    ) -> _Item:
        self.next_key += 1
        return _Item(self.next_key, case, tuple(jobs), job, costs)

    def submit(self, item: _Item) -> Future[Any]:
        fut: Future[Any]
        if item.job is None:
            fut = self.pool.submit(_pool_prepare, item.key, item.case.problem)
        else:
            fut = self.pool.submit(_pool_solve, item.key, item.case, item.job, item.costs)
        self.pending[fut] = item
        return fut

    def handle(self, item: _Item, fut: Future[Any]) -> None:
        """Turn a finished task into rows or, for a prepared case, into its solves."""
        exc = fut.exception()
        if item.job is not None:
            row = (
                fut.result()
                if exc is None
                else error_row(item.case, item.job, _describe(exc), self.metric)
            )
            self.on_row(row)
        elif exc is not None:
            for job in item.jobs:
                self.on_row(error_row(item.case, job, _describe(exc), self.metric))
        else:
            for job in item.jobs:
                self.submit(self.item(item.case, [], job, fut.result()))

    def died(self, item: _Item) -> None:
        message = "the worker process died while running this solve"
        for job in item.jobs if item.job is None else (item.job,):
            self.on_row(error_row(item.case, job, message, self.metric))

    def recover(self) -> None:
        """After a worker died: run the tasks it may have been running alone, then the rest."""
        unfinished = list(self.pending.values())
        self.pending.clear()
        self.pool.shutdown(wait=True, cancel_futures=True)
        started = set()
        while not self.started.empty():
            started.add(self.started.get())
        self.pool = self._new_pool()
        for item in [i for i in unfinished if i.key in started]:
            fut = self.submit(item)
            wait([fut])
            del self.pending[fut]
            if isinstance(fut.exception(), BrokenProcessPool):
                self.died(item)
                self.pool.shutdown(wait=True)
                while not self.started.empty():
                    self.started.get()
                self.pool = self._new_pool()
            else:
                self.handle(item, fut)
        for item in unfinished:
            if item.key not in started:
                self.submit(item)

    def run(self, groups: Sequence[Group]) -> None:
        try:
            for case, jobs in groups:
                if self.ctx.make_costs is None:
                    for job in jobs:
                        self.submit(self.item(case, [], job))
                else:
                    self.submit(self.item(case, jobs))
            while self.pending:
                done, _ = wait(self.pending, return_when=FIRST_COMPLETED)
                if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                    self.recover()
                    continue
                for fut in done:
                    self.handle(self.pending.pop(fut), fut)
        finally:
            self.pool.shutdown(wait=True, cancel_futures=True)


def run_pool(
    groups: Sequence[Group], ctx: Context, workers: int, metric: str, on_row: OnRow
) -> None:
    """Run the solves on ``workers`` local processes (largest instances first)."""
    # Largest instances first, so the pool does not end on one long solve.
    ordered = sorted(groups, key=lambda g: -g[0].size)
    _Pool(ctx, workers, metric, on_row).run(ordered)


# --- Dask --------------------------------------------------------------------------------


def run_dask(
    groups: Sequence[Group], ctx: Context, address: str, workers: int, metric: str, on_row: OnRow
) -> None:
    """Run the solves on the Dask cluster at ``address`` (``"local"``: a LocalCluster).

    Raises
    ------
    InputError
        If dask/distributed is not installed or no scheduler answers at ``address``.
    """
    try:
        # untyped; imported only here, so that a sweep without --dask does not need it
        dd: Any = importlib.import_module("distributed")
    except ImportError:
        raise InputError("--dask needs dask and distributed: pip install 'mrta[dask]'") from None
    with contextlib.ExitStack() as stack:
        if address == "local":
            # One task at a time per worker (no task queued behind a running one), so that
            # a solve that kills its worker takes no other solve down with it.
            saturation = {"distributed.scheduler.worker-saturation": 1.0}
            with importlib.import_module("dask").config.set(saturation):
                cluster = stack.enter_context(
                    dd.LocalCluster(
                        n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=None,
                    )
                )  # fmt: skip
            client = stack.enter_context(dd.Client(cluster))
        else:
            try:
                client = stack.enter_context(dd.Client(address, timeout="10s"))
            except OSError as exc:
                raise InputError(f"no Dask scheduler answers at {address!r}: {exc}") from None
        _dask_loop(dd, client, groups, ctx, metric, on_row)


def _prepare_or_error(ctx: Context, problem: Problem) -> CostMatrices | str | None:
    """:func:`prepare`, with an error as its one-line message (Dask tasks cannot raise it on)."""
    try:
        return prepare(ctx, problem)
    except Exception as exc:  # recorded as the error of every solve of the instance
        return _describe(exc)


def _solve_prepared(
    ctx: Context, case: Case, job: Job, prepared: CostMatrices | str | None, metric: str
) -> BenchRow:
    if isinstance(prepared, str):
        return error_row(case, job, prepared, metric)
    return run_solve(ctx, case, job, prepared)


def _dask_loop(
    dd: Any, client: Any, groups: Sequence[Group], ctx: Context, metric: str, on_row: OnRow
) -> None:
    """Submit every solve (after its instance's preparation), record each as it completes."""
    # Every task carries the context itself (small: functions, parameters, at most a
    # map): shared data held by workers would be lost with them when they die.
    prepared: dict[int, Any] = {}
    futures: dict[Any, tuple[Case, Job]] = {}

    def submit(case: Case, job: Job) -> Any:
        costs = None
        if ctx.make_costs is not None:
            costs = prepared.get(id(case))
            if costs is None or costs.status in ("error", "lost", "cancelled"):
                costs = client.submit(_prepare_or_error, ctx, case.problem, pure=False)
                prepared[id(case)] = costs
        fut = client.submit(
            _solve_prepared, ctx, case, job, costs, metric, pure=False
        )  # fmt: skip
        futures[fut] = (case, job)
        return fut

    # Largest instances first; the scheduler runs tasks in about submission order.
    for case, jobs in sorted(groups, key=lambda g: -g[0].size):
        for job in jobs:
            submit(case, job)
    done = dd.as_completed(list(futures), with_results=True, raise_errors=False)
    try:
        for fut, result in done:
            case, job = futures.pop(fut)
            if isinstance(result, BenchRow):
                on_row(result)
                continue
            # KilledWorker: the solve took down every worker it ran on. (A result lost with
            # its worker is computed again by Dask itself, as long as the future is held.)
            exc = result[1] if isinstance(result, tuple) else result  # (type, error, traceback)
            on_row(error_row(case, job, _describe(exc), metric))
    finally:
        client.cancel(list(futures))
