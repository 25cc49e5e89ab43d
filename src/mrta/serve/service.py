"""What the endpoints call: the server's maps, a bounded pool of solver threads and jobs.

Kept apart from the web framework so that it reads (and is tested) as plain
Python. Solves run in threads: the compiled solver kernels do their work with
little Python in between, and a thread can be asked to stop through its
:class:`~mrta.solvers.Budget`, which keeps the best plan found so far.
"""

from __future__ import annotations

import io
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from mrta.errors import InputError, MrtaError
from mrta.limits import short_repr
from mrta.maps import FreeSpace, OccupancyGrid, as_free_space, load_map
from mrta.problem import problem_to_dict
from mrta.result import solve
from mrta.serve.errors import RequestError, conflict, invalid, not_found, queue_full
from mrta.serve.requests import SolveRequest, non_finite, parse_solve_request
from mrta.solvers import SOLVERS, Budget, get_solver

if TYPE_CHECKING:
    from mrta.serve.config import ServeConfig
    from mrta.store import Store, StoredJob

if TYPE_CHECKING:
    from mrta.costs import CostMatrices
    from mrta.problem import Problem

T = TypeVar("T")


#: RGBA of free, occupied and unknown cells in map pictures.
_MAP_COLOURS = [(0, 0, 0, 0), (51, 65, 85, 255), (148, 163, 184, 150)]


@dataclass(frozen=True)
class ServerMap:
    """A map the server offers, by name, with its free space computed once."""

    name: str
    grid: OccupancyGrid
    space: FreeSpace

    def info(self) -> dict[str, Any]:
        """JSON description: name, bounds, size, and where its picture is."""
        x0, x1, y0, y1 = self.grid.bounds
        return {
            "name": self.name,
            "bounds": [x0, x1, y0, y1],
            "resolution": self.grid.resolution,
            "width_m": x1 - x0,
            "height_m": y1 - y0,
            "image": f"/maps/{self.name}.png",
        }

    @cached_property
    def png(self) -> bytes:
        """The map as a PNG, north up: free cells transparent, walls dark, unknown grey."""
        from PIL import Image

        # row 0 of the grid is the bottom row, of the picture the top one
        kind = np.where(self.grid.unknown[::-1], 2, np.where(self.grid.occupied[::-1], 1, 0))
        pixels = np.array(_MAP_COLOURS, dtype=np.uint8)[kind]
        out = io.BytesIO()
        Image.fromarray(pixels, "RGBA").save(out, format="PNG", optimize=True)
        return out.getvalue()

    def costs(self, problem: Problem) -> CostMatrices:
        """Geodesic cost matrices of ``problem`` on this map."""
        from mrta.geodesic import geodesic_costs

        return geodesic_costs(problem, self.space)


def map_name(spec: str) -> str:
    """The name requests use for the map given as ``spec`` (``default`` or the file's stem)."""
    return "default" if spec == "default" else Path(spec).stem


def load_maps(specs: Iterable[str]) -> dict[str, ServerMap]:
    """Read the maps named on the command line, inflated by the default robot radius.

    Raises
    ------
    InputError
        If a map cannot be read or two maps would share a name.
    """
    maps: dict[str, ServerMap] = {}
    for spec in specs:
        name = map_name(spec)
        if name in maps:
            raise InputError(f"two maps are both named {name!r}; rename one of the files")
        grid = load_map(spec)
        maps[name] = ServerMap(name, grid, as_free_space(grid))
    return maps


def run_solve(
    request: SolveRequest,
    maps: dict[str, ServerMap],
    budget_for: Callable[[float], Budget] = Budget,
) -> dict[str, Any]:
    """Solve ``request`` as ``mrta solve --out`` would and return its plan JSON.

    ``budget_for(time_limit)`` makes the solver's budget once the cost
    matrices are ready (as in the CLI, they do not count against the limit).

    Raises
    ------
    RequestError
        422 for what the library refuses (a point in a wall, ...).
    """
    problem = request.problem
    try:
        costs = None if request.map is None else maps[request.map].costs(problem)
        get_solver(request.solver)  # load compiled code before the clock starts, as the CLI
        result = solve(
            problem,
            request.solver,
            seed=request.seed,
            params=request.params,
            costs=costs,
            budget=budget_for(request.time_limit),
            objective=request.objective,
        )
    except (MrtaError, ValueError) as exc:
        raise invalid(str(exc)) from None
    plan = result.to_dict(problem)
    bad = non_finite(plan)
    if bad is not None:  # e.g. a robot so slow that its times overflow
        raise invalid(
            f"the plan's {bad[0]} is {bad[1]}, which JSON cannot hold; "
            "check the robots' speeds and the tasks' service times"
        )
    return plan


def process_memory() -> dict[str, float | None]:
    """Resident memory of this process now and at its peak, in MiB (``None`` where unknown).

    Read from ``/proc/self/status`` (Linux); elsewhere only the peak is known
    (``resource.getrusage``).
    """
    now: float | None = None
    peak: float | None = None
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    now = int(line.split()[1]) / 1024
                elif line.startswith("VmHWM:"):
                    peak = int(line.split()[1]) / 1024
    except (OSError, ValueError, IndexError):
        pass
    if peak is None:
        try:
            import resource

            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux
        except (ImportError, OSError):
            pass
    return {
        "rss_mib": None if now is None else round(now, 1),
        "peak_rss_mib": None if peak is None else round(peak, 1),
    }


#: Work on this many tasks or more hands freed memory back to the system when it ends.
BIG_TASKS = 200


def release_memory() -> None:
    """Hand freed heap memory back to the system (glibc's ``malloc_trim``; elsewhere nothing).

    A solve or a path search at the caps allocates hundreds of megabytes in
    many pieces; once freed, glibc keeps most of them mapped for reuse, so
    the server's resident memory would stay at its peak. Called after such
    work, in the thread that did it.
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


def releasing(big: bool, fn: Callable[[], T]) -> T:
    """``fn()``, then :func:`release_memory` if the work was ``big`` (also when it failed)."""
    try:
        return fn()
    finally:
        if big:
            release_memory()


_TRIM: list[Any] = []


def _malloc_trim() -> Any:
    if not _TRIM:
        try:
            import ctypes
            import ctypes.util

            name = ctypes.util.find_library("c")
            _TRIM.append(getattr(ctypes.CDLL(name), "malloc_trim", None) if name else None)
        except (OSError, AttributeError):
            _TRIM.append(None)
    return _TRIM[0]


def warm_up() -> None:
    """Load every solver's compiled code, so that no request's time limit pays for it."""
    from mrta.solvers import warm

    for name in SOLVERS:
        get_solver(name)
    warm.warm_up_all(load=True)  # the kernel sets of aco (compiled first on a cold cache)


class SolvePool:
    """A fixed number of solver threads and a bounded queue in front of them.

    Parameters
    ----------
    workers
        Threads solving at once.
    max_queue
        Solves allowed to wait; :meth:`submit` raises a 503 beyond.
    """

    def __init__(self, workers: int, max_queue: int) -> None:
        self.workers = workers
        self.capacity = workers + max_queue
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="mrta-solve")
        self._lock = threading.Lock()
        self._in_flight = 0
        self._running = 0

    def submit(self, fn: Callable[[], T]) -> Future[T]:
        """Queue ``fn``; 503 if every worker is busy and the queue is full."""
        with self._lock:
            if self._in_flight >= self.capacity:
                raise queue_full(
                    f"all {self.workers} workers are busy and {self.capacity - self.workers} "
                    "solves are waiting; retry later"
                )
            self._in_flight += 1
        future = self._executor.submit(self._run, fn)
        future.add_done_callback(self._release)  # also runs when a queued solve is cancelled
        return future

    def _run(self, fn: Callable[[], T]) -> T:
        with self._lock:
            self._running += 1
        try:
            return fn()
        finally:
            with self._lock:
                self._running -= 1

    def _release(self, future: Future[Any]) -> None:
        with self._lock:
            self._in_flight -= 1

    def load(self) -> dict[str, int]:
        """Workers, solves running and solves waiting."""
        with self._lock:
            return {
                "workers": self.workers,
                "running": self._running,
                "queued": self._in_flight - self._running,
            }

    def shutdown(self) -> None:
        """Stop taking work; wait for the running solves."""
        self._executor.shutdown(wait=True, cancel_futures=True)


#: States of a job. ``cancelled`` jobs that had started keep their best plan;
#: ``interrupted`` ones were cut short by a stop of the server (re-run on request).
JOB_STATES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
#: States in which a job is over.
FINISHED_STATES = ("done", "failed", "cancelled", "interrupted")


def request_to_dict(request: SolveRequest) -> dict[str, Any]:
    """A solve request as the body that :func:`parse_solve_request` reads back to it."""
    return {
        "instance": problem_to_dict(request.problem),
        "solver": request.solver,
        "objective": request.objective.name,
        "time_limit": request.time_limit,
        "seed": request.seed,
        "map": request.map,
        "params": dict(request.params),
    }


@dataclass
class Job:
    """One asynchronous solve and what is known of it.

    Once the job is finished its ``request`` (the instance) is dropped: a
    finished job keeps only what :meth:`to_dict` shows, so that the jobs a
    server keeps hold their plans, not their instances as well.
    """

    id: str
    request: SolveRequest | None
    status: str = "queued"
    created: float = field(default_factory=time.time)
    started: float | None = None
    finished: float | None = None
    iteration: int = 0
    best: float | None = None
    result: dict[str, Any] | None = None
    error: dict[str, str] | None = None
    budget: Budget | None = None
    cancel_requested: bool = False
    interrupt_requested: bool = False
    future: Future[None] | None = None
    summary: dict[str, Any] = field(default_factory=dict)
    kept_tasks: int = 0  # tasks of the plan kept in ``result``, for the store's bound

    def __post_init__(self) -> None:
        req = self.request
        if req is not None and not self.summary:
            self.summary = {
                "instance": req.problem.name,
                "solver": req.solver,
                "objective": req.objective.name,
                "num_tasks": req.problem.num_tasks,
                "time_limit": req.time_limit,
                "warnings": list(req.warnings),
            }

    @property
    def is_finished(self) -> bool:
        """True once done, failed, cancelled or interrupted."""
        return self.status in FINISHED_STATES

    def to_dict(self) -> dict[str, Any]:
        """JSON view: status, progress, the plan (when there is one), the error (if any)."""
        elapsed = None
        if self.started is not None:
            elapsed = (self.finished or time.time()) - self.started
        info = self.summary
        limit = info["time_limit"]
        return {
            "id": self.id,
            "status": self.status,
            "instance": info["instance"],
            "solver": info["solver"],
            "objective": info["objective"],
            "num_tasks": info["num_tasks"],
            "created": self.created,
            "progress": {
                "iteration": self.iteration,
                "best_value": self.best,
                "elapsed_s": elapsed,
                "time_limit_s": limit,
                "fraction": None if elapsed is None else min(1.0, elapsed / limit),
            },
            "warnings": list(info["warnings"]),
            "result": self.result,
            "error": self.error,
        }


def _drop_request(job: Job) -> None:
    """Free a job's instance once it ended for good (an interrupted job may run again)."""
    if job.status in ("done", "failed", "cancelled"):
        job.request = None


class JobStore:
    """Jobs by id: started on a :class:`SolvePool`, cancelled on request, kept up to a cap.

    With a ``store``, every change of a job's status is committed before it
    can be seen (before ``submit``/``cancel`` return, before a finished job
    reads as finished). Finished jobs are kept while their plans hold at most
    ``max_kept_tasks`` tasks (oldest forgotten first, in the store too), and
    a job that ended for good (done, failed, cancelled) drops its instance.
    """

    def __init__(
        self,
        pool: SolvePool,
        maps: dict[str, ServerMap],
        max_jobs: int,
        store: Store | None = None,
        max_kept_tasks: int = 20_000,
    ) -> None:
        self._pool = pool
        self._maps = maps
        self._max_jobs = max_jobs
        self._max_kept_tasks = max_kept_tasks
        self._kept_tasks = 0  # tasks in the plans of the finished jobs kept
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()
        self._store = store
        #: Jobs taken up from the store, those of them that were interrupted,
        #: and (id, reason) of stored jobs this server could not take up.
        self.restored: dict[str, int] = {"jobs": 0, "interrupted": 0}
        self.not_restored: list[tuple[str, str]] = []

    def _save(self, job: Job, status: str | None = None) -> None:
        if self._store is not None:
            if job.request is None:  # only a job that ended for good drops it, after its save
                raise RuntimeError(f"job {job.id} ended already and cannot change")
            self._store.save_job(
                job.id,
                request_to_dict(job.request),
                status or job.status,
                created=job.created,
                started=job.started,
                finished=job.finished,
                result=job.result,
                error=job.error,
            )

    def restore(self, config: ServeConfig, map_names: tuple[str, ...]) -> None:
        """Take up the store's jobs: finished ones as they were, unfinished ones as ``interrupted``.

        A job whose request this server now refuses (a map it does not offer,
        a smaller limit) stays in the store, untouched, and is listed in
        :attr:`not_restored`.
        """
        if self._store is None:
            return
        for stored in self._store.jobs():
            try:
                request = parse_solve_request(stored.request, config, map_names)
            except RequestError as exc:
                self.not_restored.append((stored.id, exc.detail))
                continue
            job = self._from_stored(stored, request)
            if stored.status not in FINISHED_STATES:
                job.status = "interrupted"
                self._save(job)
                self.restored["interrupted"] += 1
            _drop_request(job)
            job.kept_tasks = job.summary["num_tasks"] if job.result is not None else 0
            self._kept_tasks += job.kept_tasks
            self._jobs[job.id] = job
            self.restored["jobs"] += 1
        with self._lock:
            self._forget_old_results()

    @staticmethod
    def _from_stored(stored: StoredJob, request: SolveRequest) -> Job:
        job = Job(stored.id, request, stored.status, stored.created, stored.started)
        job.finished = stored.finished
        job.result = stored.result
        job.error = stored.error
        if job.result is not None:
            job.best = job.result["objective"]["value"]
        return job

    def _forget_old_results(self) -> None:
        """Forget finished jobs, oldest first, while their plans hold too many tasks.

        A plan of 1000 tasks is about a megabyte of JSON-like objects; the
        count cap alone (``max_jobs``) would let 1000 of them stay resident.
        The job just finished is kept whatever its size.
        """
        gone = []
        while self._kept_tasks > self._max_kept_tasks:
            finished = [k for k, j in self._jobs.items() if j.is_finished]
            if len(finished) <= 1:
                break
            self._kept_tasks -= self._jobs.pop(finished[0]).kept_tasks
            gone.append(finished[0])
        if gone and self._store is not None:
            self._store.delete_jobs(gone)

    def submit(self, request: SolveRequest) -> Job:
        """Queue a job (503 if the pool's queue or this store is full)."""
        job = Job(uuid.uuid4().hex, request)
        with self._lock:
            self._make_room()
            self._jobs[job.id] = job
        try:
            self._save(job)
            job.future = self._pool.submit(lambda: self._run(job))
        except BaseException:
            with self._lock:
                del self._jobs[job.id]
            if self._store is not None:
                self._store.delete_jobs([job.id])
            raise
        return job

    def rerun(self, job_id: str) -> Job:
        """Queue an ``interrupted`` job again, under its id (409 for any other state)."""
        job = self.get(job_id)
        with self._lock:
            if job.status != "interrupted":
                raise conflict(f"job {job_id!r} is {job.status}; only an interrupted job re-runs")
            job.status, job.started, job.finished = "queued", None, None
            job.result, job.error, job.best, job.iteration = None, None, None, 0
            job.cancel_requested = job.interrupt_requested = False
        self._save(job)
        try:
            job.future = self._pool.submit(lambda: self._run(job))
        except RequestError:
            with self._lock:
                job.status = "interrupted"
            self._save(job)
            raise
        return job

    def _make_room(self) -> None:
        gone = []
        while len(self._jobs) >= self._max_jobs:
            oldest = next((k for k, j in self._jobs.items() if j.is_finished), None)
            if oldest is None:
                raise queue_full(f"{len(self._jobs)} jobs are unfinished; retry later")
            self._kept_tasks -= self._jobs.pop(oldest).kept_tasks
            gone.append(oldest)
        if gone and self._store is not None:
            self._store.delete_jobs(gone)

    def get(self, job_id: str) -> Job:
        """The job ``job_id`` (404 if unknown or forgotten)."""
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise not_found(f"unknown job {short_repr(job_id)}")
        return job

    def cancel(self, job_id: str, *, interrupt: bool = False) -> Job:
        """Stop a job: a queued one never runs, a running one keeps its best plan so far.

        ``interrupt``: the server stops, not the client; the job ends as
        ``interrupted`` rather than ``cancelled``.
        """
        job = self.get(job_id)
        with self._lock:
            if job.is_finished:
                return job
            job.cancel_requested = True
            job.interrupt_requested = interrupt
            if job.budget is not None:
                job.budget.request_stop()
            if job.status == "queued" and job.future is not None and job.future.cancel():
                job.finished = time.time()
                self._save(job, "interrupted" if interrupt else "cancelled")
                job.status = "interrupted" if interrupt else "cancelled"
                _drop_request(job)
        return job

    def cancel_all(self) -> None:
        """Interrupt every unfinished job (when the server stops)."""
        with self._lock:
            unfinished = [k for k, j in self._jobs.items() if not j.is_finished]
        for job_id in unfinished:
            self.cancel(job_id, interrupt=True)

    def _run(self, job: Job) -> None:
        with self._lock:
            if job.cancel_requested:
                job.finished = time.time()
                ended = "interrupted" if job.interrupt_requested else "cancelled"
                self._save(job, ended)
                job.status = ended
                _drop_request(job)
                return
            job.started = time.time()
            self._save(job, "running")
            job.status = "running"

        def progress(iteration: int, best: float) -> None:
            job.iteration, job.best = iteration, best

        def budget_for(limit: float) -> Budget:
            budget = Budget(limit, on_progress=progress)
            with self._lock:
                job.budget = budget
                if job.cancel_requested:
                    budget.request_stop()
            return budget

        request = job.request
        if request is None:  # cannot happen: a job is run once, before it is finished
            raise RuntimeError(f"job {job.id} has no request")
        try:
            plan = run_solve(request, self._maps, budget_for)
        except RequestError as exc:
            outcome: tuple[str, dict[str, Any] | None, dict[str, str] | None] = (
                "failed",
                None,
                exc.body(),
            )
        except Exception as exc:  # never lose a job to an unexpected error; report it
            outcome = ("failed", None, {"error": "internal_error", "detail": str(exc)})
        else:
            ended = "interrupted" if job.interrupt_requested else "cancelled"
            outcome = (ended if job.cancel_requested else "done", plan, None)
            job.best = plan["objective"]["value"]
        with self._lock:
            _, job.result, job.error = outcome
            job.finished = time.time()
            job.budget = None
            try:  # committed before the job reads as finished
                self._save(job, outcome[0])
            except Exception as exc:
                outcome = ("failed", None, {"error": "internal_error", "detail": str(exc)})
                job.result, job.error = None, outcome[2]
            job.status = outcome[0]
            _drop_request(job)  # an interrupted job keeps it, to run again
            kept = job.summary["num_tasks"] if job.result is not None else 0
            self._kept_tasks += kept - job.kept_tasks  # a re-run replaces its old plan
            job.kept_tasks = kept
            self._forget_old_results()
        del request
        if job.summary["num_tasks"] >= BIG_TASKS:
            release_memory()

    def counts(self) -> dict[str, int]:
        """Number of jobs in each state."""
        with self._lock:
            states = [j.status for j in self._jobs.values()]
        return {s: states.count(s) for s in JOB_STATES}
