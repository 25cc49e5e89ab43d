"""The service layer as plain Python: maps, solves, the bounded pool and the job store."""

from __future__ import annotations

import io
import threading
import time
from collections.abc import Callable, Iterator
from concurrent import futures
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mrta
from mrta.errors import InputError
from mrta.geodesic import geodesic_costs
from mrta.maps import OccupancyGrid, as_free_space, load_map
from mrta.serve import service
from mrta.serve.config import ServeConfig
from mrta.serve.errors import RequestError, invalid
from mrta.serve.requests import SolveRequest, parse_solve_request
from mrta.serve.service import (
    JOB_STATES,
    Job,
    JobStore,
    ServerMap,
    SolvePool,
    load_maps,
    map_name,
    run_solve,
    warm_up,
)
from mrta.solvers import SOLVERS, Budget

SMALL = {
    "robots": [{"id": "r0", "start": [0.0, 0.0]}, {"id": "r1", "start": [2.0, 0.0]}],
    "tasks": [
        {"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0]},
        {"id": "t1", "pickup": [0.0, 2.0], "dropoff": [1.5, 2.0]},
    ],
}
WAIT_S = 10  # bound on every wait, never reached unless something hangs


def request(**options: Any) -> SolveRequest:
    """A parsed solve request of the small instance."""
    body = {"instance": SMALL, "solver": "greedy", "time_limit": 5, **options}
    return parse_solve_request(body, ServeConfig(max_time_limit=10), ("default", "map_small"))


# --- maps ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "name"),
    [("default", "default"), ("maps/aisle.yaml", "aisle"), ("/a/b.c/hall.yml", "hall")],
)
def test_a_map_is_named_by_its_stem(spec: str, name: str) -> None:
    """Requests name a map ``default`` or by its file's stem."""
    assert map_name(spec) == name


def test_two_maps_of_one_name_are_refused() -> None:
    """A file named default.yaml would shadow the embedded map: an InputError naming it."""
    with pytest.raises(InputError, match="two maps are both named 'default'"):
        load_maps(["default", "elsewhere/default.yaml"])


def test_loaded_maps_keep_their_order_and_grids(data_dir: Path) -> None:
    """Each spec gives its grid under its name, in the order given; info describes it."""
    path = data_dir / "good" / "map_small.yaml"
    maps = load_maps([str(path), "default"])
    assert list(maps) == ["map_small", "default"]
    grid = load_map(path)
    assert np.array_equal(maps["map_small"].grid.data, grid.data)
    x0, x1, y0, y1 = grid.bounds
    assert maps["map_small"].info() == {
        "name": "map_small",
        "bounds": [x0, x1, y0, y1],
        "resolution": grid.resolution,
        "width_m": x1 - x0,
        "height_m": y1 - y0,
        "image": "/maps/map_small.png",
    }


def test_the_picture_is_the_grid_north_up() -> None:
    """One RGBA pixel per cell, the grid's top row first: free clear, walls dark, unknown grey."""
    from PIL import Image

    data = np.array([[0, 100, -1], [0, 0, 100]], dtype=np.int8)  # row 0 is the bottom
    grid = OccupancyGrid(data, 0.5)
    picture = ServerMap("tiny", grid, as_free_space(grid)).png
    image = Image.open(io.BytesIO(picture))
    assert image.mode == "RGBA" and image.size == (3, 2)
    clear, wall, grey = [0, 0, 0, 0], [51, 65, 85, 255], [148, 163, 184, 150]
    assert np.asarray(image).tolist() == [[clear, clear, wall], [clear, wall, grey]]


def test_map_costs_are_the_geodesic_ones(server_maps: dict[str, ServerMap]) -> None:
    """A map's cost matrices are geodesic_costs on its free space, never below Euclidean."""
    default = server_maps["default"]
    problem = mrta.paper_scenario(4, 1, default.space)
    costs, reference = default.costs(problem), geodesic_costs(problem, default.space)
    flat = mrta.euclidean_costs(problem)
    assert costs.metric == "geodesic"
    for name in ("S", "T", "L"):
        assert np.array_equal(getattr(costs, name), getattr(reference, name))
        assert np.all(getattr(costs, name) >= getattr(flat, name) - 1e-9)


# --- run_solve and warm_up -------------------------------------------------------------


def test_run_solve_is_the_library_plan() -> None:
    """The plan JSON is mrta.solve's, but for the runtime; the budget gets the time limit."""
    req = request(seed=4)
    limits: list[float] = []

    def budget_for(limit: float) -> Budget:
        limits.append(limit)
        return Budget(limit)

    plan = run_solve(req, {}, budget_for)
    result = mrta.solve(req.problem, "greedy", seed=4, budget=Budget(5))
    expected = result.to_dict(req.problem)
    assert limits == [5.0]
    assert {k: v for k, v in plan.items() if k != "runtime_s"} == {
        k: v for k, v in expected.items() if k != "runtime_s"
    }


def test_run_solve_on_a_map_and_its_refusals(server_maps: dict[str, ServerMap]) -> None:
    """On a map the plan is geodesic; a pickup inside a wall is a 422 naming the task."""
    problem = mrta.paper_scenario(3, 2, server_maps["default"].space)
    body = {"instance": mrta.problem_to_dict(problem), "solver": "greedy", "map": "default"}
    req = parse_solve_request(body, ServeConfig(), ("default",))
    plan = run_solve(req, server_maps)
    assert plan["metric"] == "geodesic"
    walled = {**SMALL, "tasks": [{"id": "t0", "pickup": [-0.45, 5.0], "dropoff": [1.0, 1.0]}]}
    req = parse_solve_request({"instance": walled, "map": "default"}, ServeConfig(), ("default",))
    with pytest.raises(RequestError) as info:
        run_solve(req, server_maps)
    assert info.value.status == 422 and "task 't0': pickup" in info.value.detail


def test_a_plan_json_cannot_hold_is_422(monkeypatch: pytest.MonkeyPatch) -> None:
    """A plan holding inf is refused, naming where, instead of being sent as invalid JSON."""

    class Infinite:
        def to_dict(self, problem: Any) -> dict[str, Any]:
            return {"routes": {"r0": ["t0"]}, "objective": {"value": float("inf")}}

    monkeypatch.setattr(service, "solve", lambda *args, **kwargs: Infinite())
    with pytest.raises(RequestError) as info:
        run_solve(request(), {})
    assert info.value.status == 422 and "the plan's objective.value is inf" in info.value.detail


def test_warm_up_loads_every_solver(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every registered solver is loaded once, so that no request's clock pays for it."""
    loaded: list[str] = []
    monkeypatch.setattr(service, "get_solver", loaded.append)
    warm_up()
    assert loaded == list(SOLVERS)


# --- SolvePool -------------------------------------------------------------------------


@pytest.fixture
def gate() -> Iterator[threading.Event]:
    """An event the blocked solves wait for; set at the end so that no thread hangs."""
    event = threading.Event()
    yield event
    event.set()


def blocker(gate: threading.Event, entered: threading.Event | None = None) -> Callable[[], str]:
    """A solve that runs until ``gate`` is set (and sets ``entered`` when it starts)."""

    def run() -> str:
        if entered is not None:
            entered.set()
        assert gate.wait(WAIT_S)
        return "unblocked"

    return run


def test_the_pool_is_bounded(gate: threading.Event) -> None:
    """Workers plus queue solves are taken; one more is a 503 with Retry-After; all finish."""
    pool = SolvePool(workers=1, max_queue=1)
    entered = threading.Event()
    first = pool.submit(blocker(gate, entered))
    assert entered.wait(WAIT_S)
    second = pool.submit(lambda: 2)
    assert pool.load() == {"workers": 1, "running": 1, "queued": 1}
    with pytest.raises(RequestError) as info:
        pool.submit(lambda: 3)
    assert info.value.status == 503 and info.value.headers == {"Retry-After": "1"}
    assert "all 1 workers are busy and 1 solves are waiting" in info.value.detail
    gate.set()
    assert (first.result(WAIT_S), second.result(WAIT_S)) == ("unblocked", 2)
    pool.shutdown()
    assert pool.load() == {"workers": 1, "running": 0, "queued": 0}


def test_a_cancelled_or_failed_solve_frees_its_place(gate: threading.Event) -> None:
    """A queued solve cancelled, or a solve that raises, gives its place back."""
    pool = SolvePool(workers=1, max_queue=1)
    entered = threading.Event()
    pool.submit(blocker(gate, entered))
    assert entered.wait(WAIT_S)
    queued = pool.submit(lambda: "never")
    assert queued.cancel() and pool.load()["queued"] == 0

    def broken() -> None:
        raise ZeroDivisionError("in the solver")

    failing = pool.submit(broken)  # the freed place
    gate.set()
    assert isinstance(failing.exception(WAIT_S), ZeroDivisionError)
    pool.shutdown()
    assert pool.load() == {"workers": 1, "running": 0, "queued": 0}


def test_without_a_queue_only_the_workers_take_solves(gate: threading.Event) -> None:
    """With max_queue 0, solves beyond the workers are refused at once."""
    pool = SolvePool(workers=2, max_queue=0)
    running = [threading.Event(), threading.Event()]
    for entered in running:
        pool.submit(blocker(gate, entered))
    assert all(e.wait(WAIT_S) for e in running)
    with pytest.raises(RequestError, match="all 2 workers are busy and 0 solves"):
        pool.submit(lambda: None)
    gate.set()
    pool.shutdown()


# --- Job -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("started", "finished", "elapsed", "fraction"),
    [(None, None, None, None), (100.0, 103.0, 3.0, 0.6), (100.0, 130.0, 30.0, 1.0)],
)
def test_job_progress(
    started: float | None, finished: float | None, elapsed: float | None, fraction: float | None
) -> None:
    """Elapsed time is finished - started; the fraction of the time limit stops at 1."""
    job = Job("j1", request(), started=started, finished=finished, iteration=4, best=9.5)
    view = job.to_dict()
    assert view["progress"] == {
        "iteration": 4,
        "best_value": 9.5,
        "elapsed_s": elapsed,
        "time_limit_s": 5.0,
        "fraction": fraction,
    }
    assert (view["id"], view["solver"], view["num_tasks"], view["objective"]) == (
        "j1",
        "greedy",
        2,
        "distance",
    )


@pytest.mark.parametrize("status", JOB_STATES)
def test_job_is_finished_once_it_ends(status: str) -> None:
    """Done, failed and cancelled jobs are finished; queued and running ones are not."""
    assert Job("j", request(), status=status).is_finished is (status not in ("queued", "running"))


# --- JobStore --------------------------------------------------------------------------

PLAN = {"routes": {"r0": ["t0", "t1"], "r1": []}, "objective": {"value": 11.0}}


class FakeSolve:
    """Stands in for run_solve: waits for ``gate``, reports progress, gives PLAN.

    With ``until_stopped`` it returns only once its budget is asked to stop.
    """

    def __init__(self, gate: threading.Event) -> None:
        self.gate = gate
        self.until_stopped = True
        self.entered = threading.Event()
        self.reported = threading.Event()
        self.calls = 0
        self.stopped_at_start: bool | None = None
        self.error: Exception | None = None

    def __call__(
        self, req: SolveRequest, maps: Any, budget_for: Callable[[float], Budget]
    ) -> dict[str, Any]:
        self.calls += 1
        self.entered.set()
        assert self.gate.wait(WAIT_S)
        if self.error is not None:
            raise self.error
        budget = budget_for(req.time_limit)
        self.stopped_at_start = budget.stop_requested
        budget.report(3, 12.5)
        self.reported.set()
        deadline = time.monotonic() + WAIT_S
        while self.until_stopped and not budget.stop_requested and time.monotonic() < deadline:
            time.sleep(0.001)
        return dict(PLAN)


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch, gate: threading.Event) -> FakeSolve:
    """run_solve replaced by a FakeSolve."""
    solve = FakeSolve(gate)
    monkeypatch.setattr(service, "run_solve", solve)
    return solve


@pytest.fixture
def pool(gate: threading.Event) -> Iterator[SolvePool]:
    """One worker and one queued solve."""
    p = SolvePool(workers=1, max_queue=1)
    yield p
    gate.set()
    p.shutdown()


@pytest.fixture
def store(pool: SolvePool) -> JobStore:
    """Jobs on ``pool``, up to ten."""
    return JobStore(pool, {}, max_jobs=10)


def counts(**num: int) -> dict[str, int]:
    """Job counts of every state: ``num`` of some, none of the others."""
    return dict.fromkeys(JOB_STATES, 0) | num


def finish(job: Job) -> Job:
    """``job`` once its solve has returned (or was cancelled before it ran)."""
    assert job.future is not None
    assert not futures.wait([job.future], WAIT_S).not_done
    return job


def test_a_job_reports_progress_and_stops_on_cancel(
    store: JobStore, fake: FakeSolve, gate: threading.Event
) -> None:
    """While running a job shows the solver's progress; cancelled, it keeps the plan it has."""
    job = store.submit(request())
    gate.set()
    assert fake.reported.wait(WAIT_S)
    view = store.get(job.id).to_dict()
    assert view["status"] == "running" and view["progress"]["iteration"] == 3
    assert view["progress"]["best_value"] == 12.5
    store.cancel(job.id)
    finish(job)
    assert (job.status, job.result, job.best) == ("cancelled", PLAN, 11.0)
    assert job.budget is None and job.started is not None and job.finished is not None


def test_a_job_cancelled_before_its_budget_stops_at_once(
    store: JobStore, fake: FakeSolve, gate: threading.Event
) -> None:
    """A cancel that comes before the cost matrices are ready stops the budget as it is made."""
    job = store.submit(request())
    assert fake.entered.wait(WAIT_S)
    store.cancel(job.id)
    gate.set()
    finish(job)
    assert fake.stopped_at_start is True and job.status == "cancelled"


def test_a_queued_job_cancelled_never_runs(
    store: JobStore, fake: FakeSolve, gate: threading.Event
) -> None:
    """Cancelled while waiting for a worker, a job ends without a start or a plan."""
    first = store.submit(request())
    assert fake.entered.wait(WAIT_S)
    second = store.submit(request())
    assert store.counts() == counts(running=1, queued=1)
    assert store.cancel(second.id).status == "cancelled"
    store.cancel(first.id)
    gate.set()
    assert finish(first).status == "cancelled"
    assert fake.calls == 1 and (second.started, second.result) == (None, None)
    assert second.finished is not None


def test_a_job_runs_to_done(store: JobStore, fake: FakeSolve) -> None:
    """A job that ends by itself is done with the plan's value as its best; cancel is a no-op."""
    fake.until_stopped = False
    fake.gate.set()
    job = finish(store.submit(request()))
    assert (job.status, job.result, job.best, job.iteration) == ("done", PLAN, 11.0, 3)
    ended = job.finished
    assert store.cancel(job.id) is job and (job.status, job.finished) == ("done", ended)
    assert store.counts() == counts(done=1)


@pytest.mark.parametrize(
    ("error", "body"),
    [
        (invalid("task 't0': pickup is inside an obstacle"), None),
        (
            RuntimeError("the kernel broke"),
            {"error": "internal_error", "detail": "the kernel broke"},
        ),
    ],
)
def test_a_failed_job_keeps_its_error(
    store: JobStore, fake: FakeSolve, error: Exception, body: dict[str, str] | None
) -> None:
    """A refusal keeps its JSON body; an unexpected error is reported, not lost."""
    fake.error = error
    fake.gate.set()
    job = finish(store.submit(request()))
    expected = error.body() if isinstance(error, RequestError) else body
    assert (job.status, job.result, job.error) == ("failed", None, expected)
    assert store.counts()["failed"] == 1


def test_unknown_jobs_are_404(store: JobStore) -> None:
    """An id never given out is a 404 naming it, for get and cancel alike."""
    for call in (store.get, store.cancel):
        with pytest.raises(RequestError) as info:
            call("nope")
        assert (info.value.status, info.value.detail) == (404, "unknown job 'nope'")


def test_finished_jobs_are_forgotten_oldest_first(pool: SolvePool, fake: FakeSolve) -> None:
    """Beyond max_jobs the oldest finished job goes to make room for a new one."""
    fake.until_stopped = False
    fake.gate.set()
    store = JobStore(pool, {}, max_jobs=2)
    first, second = (finish(store.submit(request())) for _ in range(2))
    third = finish(store.submit(request()))
    with pytest.raises(RequestError, match="unknown job"):
        store.get(first.id)
    assert store.get(second.id) is second and store.get(third.id) is third


def test_a_full_store_or_pool_keeps_no_trace(
    pool: SolvePool, fake: FakeSolve, gate: threading.Event
) -> None:
    """A job refused with 503 (store or pool full) is not kept; the others are untouched."""
    store = JobStore(pool, {}, max_jobs=2)
    first = store.submit(request())
    assert fake.entered.wait(WAIT_S)
    store.submit(request())
    with pytest.raises(RequestError, match="2 jobs are unfinished"):
        store.submit(request())
    bigger = JobStore(pool, {}, max_jobs=10)
    with pytest.raises(RequestError, match="workers are busy"):
        bigger.submit(request())
    assert sum(bigger.counts().values()) == 0
    assert store.counts() == counts(running=1, queued=1)
    store.cancel_all()
    gate.set()
    finish(first)
    assert store.counts() == counts(interrupted=2)  # stopped by the server, not the client
