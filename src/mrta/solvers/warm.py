"""Compiled kernels on a cold cache: compile them beside the solve, keep ``--time-limit``.

The solvers' hot loops are numba kernels cached on disk (``cache=True``).
A machine whose cache is empty (a fresh install or checkout, a new numba,
an edited source file) must compile them first: tens of seconds on a
laptop (``benchmarks/cold_start.py`` measures it). Done inside the solve,
that compilation cannot be interrupted, so a ``--time-limit 30`` command
used to take a minute, and a ``--time-limit 2`` one forty seconds.

:func:`prepare` keeps the limit instead. If the kernels of a solve are in
the cache (:func:`is_ready`), it loads them in-process (about a second).
Otherwise it compiles them in child processes (``python -m
mrta.solvers.warm KIND``), two of them on a machine with two cores or more,
each starting at a different heavy kernel so that they share the work
through the cache, while the solve waits. If they finish in time the
kernels are loaded from the cache they filled and the search gets the time
that is left; if not, :func:`prepare` returns False, the solver returns a
plan built without compiled code (:func:`fallback_full`,
:func:`fallback_tasks`), and the children go on filling the cache for the
next command. Only one set of children per kind and cache runs at a time (a
lock file).

``mrta warm-up`` (:func:`warm_up_all`) fills the cache ahead of time, e.g.
after ``pip install``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mrta.errors import InputError, NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers.base import Budget, SolverOutput

#: The kernel sets: the engine over stops (full model, ``robots``), the
#: capacity-1 distance colony, and the colony of the time objectives.
KINDS = ("engine", "distance", "timed")

#: Seconds a solve keeps, after loading its kernels, for the rest of its work
#: (building its first plan); below this it does not wait for the children.
MIN_SEARCH_S = 0.5

#: Seconds loading cached kernels takes at most (measured: about 1 s per kind).
LOAD_S = 2.0

#: How often :func:`prepare` looks at its children (seconds).
POLL_S = 0.05

# The compiling children outlive the command on purpose (they fill the cache for the next
# one): Python's warning that a Popen object was collected while its process ran is noise.
warnings.filterwarnings("ignore", r"subprocess \d+ is still running", ResourceWarning)


def _kernels(mod_names: Sequence[str]) -> dict[str, Any]:
    """Every numba dispatcher of the modules ``mod_names`` (imported), by ``module.name``."""
    import importlib

    from numba.core.registry import CPUDispatcher

    out: dict[str, Any] = {}
    for name in mod_names:
        mod = importlib.import_module(name)
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == name:
                out[f"{name}.{attr}"] = obj
    return out


#: Modules whose kernels each kind may compile.
MODULES: dict[str, tuple[str, ...]] = {
    "engine": ("mrta.solvers.engine",),
    "distance": (
        "mrta.solvers.aco",
        "mrta.solvers.aco_ants",
        "mrta.solvers.local_search",
    ),
    "timed": (
        "mrta.solvers.aco_timed",
        "mrta.solvers.route_search",
        "mrta.solvers.local_search",
        "mrta.solvers.aco_ants",
    ),
}


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise InputError(f"unknown kernel set {kind!r}; choose one of {', '.join(KINDS)}")


#: The warm-up functions of each kind, ``"module:function"`` (the full one, then the
#: local-search share a second child runs first), resolved when called: the solvers
#: import this module, so it names theirs instead of importing them.
WARM_UPS: dict[str, tuple[str, str | None]] = {
    "engine": ("mrta.solvers.engine:warm_up", "mrta.solvers.engine:warm_up_local_search"),
    "distance": ("mrta.solvers.aco:warm_up", "mrta.solvers.aco:warm_up_local_search"),
    "timed": ("mrta.solvers.aco:warm_up_timed", None),
}


#: Stages of a kind that a solve can use before the whole kind is cached, ``"module:function"``
#: each: the engine's construction (regret insertion; the compiling primary child does it
#: first) and its local search (the second child's share). On a cold cache they are cached
#: about half way through the kind's compilation, and a solve whose time runs out before
#: the rest builds its plan with them (:func:`fallback_full_output`).
STAGES: dict[str, dict[str, str]] = {
    "engine": {
        "construction": "mrta.solvers.engine:warm_up_construction",
        "local-search": "mrta.solvers.engine:warm_up_local_search",
    },
}


#: Kernels the first compiling child of a kind compiles after its construction stage while
#: the second compiles the local search; then it waits for the local search to be cached
#: (at most :data:`SHARE_WAIT_S`) before the rest, which calls both.
PRIMARY_SHARES: dict[str, str] = {"engine": "mrta.solvers.engine:warm_up_ruin"}

#: Seconds the first compiling child waits for the second's share at most.
SHARE_WAIT_S = 120.0


def _call(target: str) -> None:
    import importlib

    module, _, name = target.partition(":")
    getattr(importlib.import_module(module), name)()


def _run_warm_up(kind: str, first: str | None = None, wait_share: bool = False) -> None:
    """Run the kind's warm-up in this process (``first``: only that heavy kernel's share).

    The full warm-up compiles the kind's construction stage first (if it has
    one) and records it, so that a solve can use it while the rest compiles;
    with ``wait_share`` (a second child compiles the local search) it then
    compiles its own share and waits for the local search to be cached, so
    that the two children never compile the same kernel.
    """
    full, share = WARM_UPS[kind]
    if first == "local-search" and share is not None:
        _call(share)
        if "local-search" in STAGES.get(kind, {}):
            _write_manifest(kind, "local-search")
        return
    if "construction" in STAGES.get(kind, {}):
        _call(STAGES[kind]["construction"])
        _write_manifest(kind, "construction")
    if wait_share and kind in PRIMARY_SHARES:
        _call(PRIMARY_SHARES[kind])
        deadline = time.monotonic() + SHARE_WAIT_S
        while not is_ready(kind, "local-search") and time.monotonic() < deadline:
            time.sleep(POLL_S)
    _call(full)


def _state_dir() -> Path:
    """Folder of the lock and manifest files, one per numba cache location and mrta source."""
    import numba

    here = str(Path(__file__).resolve().parent)
    cache_dir = getattr(numba.config, "CACHE_DIR", "")
    key = f"{numba.__version__}|{sys.executable}|{cache_dir}|{here}"
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / f"mrta-warm-{digest}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _manifest(kind: str, stage: str | None = None) -> Path:
    return _state_dir() / (f"{kind}.json" if stage is None else f"{kind}.{stage}.json")


def _write_manifest(kind: str, stage: str | None = None) -> None:
    """Record the kernels the kind's (or stage's) warm-up compiled (those with a signature now)."""
    names = sorted(k for k, d in _kernels(MODULES[kind]).items() if d.signatures)
    try:
        path = _manifest(kind, stage)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(names))
        os.replace(tmp, path)
    except OSError:  # no manifest: the next solve checks the cache through children again
        pass


def _in_cache(dispatcher: Any) -> bool:
    """True if numba's disk cache holds machine code of ``dispatcher`` for this machine."""
    try:
        cache_file = dispatcher._cache._cache_file
        magic = dispatcher.targetctx.codegen().magic_tuple()
        return any(key[1] == magic for key in cache_file._load_index())
    except Exception:  # numba internals changed: count it as not cached
        return False


def is_ready(kind: str, stage: str | None = None) -> bool:
    """True if every kernel of ``kind`` (or of its ``stage``) loads from numba's disk cache.

    Raises
    ------
    InputError
        For an unknown kind or stage.
    """
    _check_kind(kind)
    if stage is not None and stage not in STAGES.get(kind, {}):
        raise InputError(f"kernel set {kind!r} has no stage {stage!r}")
    try:
        names = json.loads(_manifest(kind, stage).read_text())
    except (OSError, ValueError):
        return False
    kernels = _kernels(MODULES[kind])
    return bool(names) and all(n in kernels and _in_cache(kernels[n]) for n in names)


_loaded: set[str] = set()


def warm_up(kind: str) -> float:
    """Compile (or load) the kernels of ``kind`` in this process; seconds taken.

    Raises
    ------
    InputError
        For an unknown kind.
    """
    _check_kind(kind)
    if kind in _loaded:
        return 0.0
    t0 = time.perf_counter()
    _run_warm_up(kind)
    _write_manifest(kind)
    _loaded.add(kind)
    return time.perf_counter() - t0


def warm_up_all(
    kinds: Sequence[str] = KINDS,
    on_kind: Callable[[str, float], None] | None = None,
    *,
    load: bool = False,
) -> dict[str, float]:
    """Fill numba's cache with every kernel set of ``kinds``; seconds per kind.

    Each kind is compiled in a fresh child process (so that its manifest
    lists exactly its kernels), the cores shared as in :func:`prepare`;
    with ``load`` this process then loads them too (a service before its
    first request). ``on_kind(kind, seconds)`` is called as each one is done.
    """
    for kind in kinds:
        _check_kind(kind)
    out: dict[str, float] = {}
    for kind in kinds:
        t0 = time.perf_counter()
        if not is_ready(kind):
            lock = _state_dir() / f"{kind}.lock"
            with _children(kind) as procs:
                if procs:
                    procs[0].wait()
                for p in procs[1:]:
                    if p.poll() is None:
                        p.terminate()
            while _lock_held(lock):  # children of another command
                time.sleep(POLL_S)
        if load or not is_ready(kind):
            warm_up(kind)
        out[kind] = time.perf_counter() - t0
        if on_kind is not None:
            on_kind(kind, out[kind])
    return out


@contextlib.contextmanager
def _children(kind: str) -> Iterator[list[subprocess.Popen[bytes]]]:
    """Start the compiling children of ``kind`` (none if another process runs them)."""
    lock = _state_dir() / f"{kind}.lock"
    procs: list[subprocess.Popen[bytes]] = []
    if _lock_held(lock):
        yield procs
        return
    firsts: list[str | None] = [None]
    if WARM_UPS[kind][1] is not None and (os.cpu_count() or 1) >= 2:
        firsts.append("local-search")
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH")) if p)
    for first in firsts:
        argv = [sys.executable, "-m", "mrta.solvers.warm", kind]
        if first is not None:
            argv += ["--first", first]
        else:
            argv += ["--lock", str(lock)] + (["--wait-share"] if len(firsts) > 1 else [])
        procs.append(
            subprocess.Popen(
                argv,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,  # outlives this command: it fills the cache for the next
            )
        )
    yield procs


def _lock_held(lock: Path) -> bool:
    """True if a live process holds the compile lock ``lock``."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock, at worst two compilers share the cache
        return False
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return True
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)
    return False


def prepare(kind: str, budget: Budget) -> bool:
    """Make the kernels of ``kind`` usable within ``budget``; False if time ran out first.

    Cached kernels are loaded in-process. Without a time limit they are
    compiled in-process. Otherwise children compile them (see the module
    docstring) while this waits until only the time to load them and
    :data:`MIN_SEARCH_S` are left; then it loads them and returns True, or
    returns False with the children still compiling for the next command.
    """
    _check_kind(kind)
    if kind in _loaded:
        return True
    try:
        if budget.time_limit is None or is_ready(kind):
            warm_up(kind)
            return True
        lock = _state_dir() / f"{kind}.lock"
        with _children(kind) as procs:
            primary = procs[0] if procs else None
            while True:
                if primary is not None and primary.poll() is not None:
                    break
                if primary is None and not _lock_held(lock):
                    break
                if budget.remaining() <= LOAD_S + MIN_SEARCH_S or budget.stop_requested:
                    return False
                time.sleep(POLL_S)
            for p in procs[1:]:
                if p.poll() is None:
                    p.terminate()  # the primary compiled everything: its helper is redundant
        failed = primary is not None and primary.returncode != 0
    except OSError:  # no temporary folder or no child process: compile here, as before
        failed = True
    if not failed and not is_ready(kind):
        return False
    warm_up(kind)  # loads what the children cached (compiles here if a child failed)
    return True


# -- plans without compiled code (the time ran out while compiling) -----------------


def fallback_full(data: Any) -> tuple[list[list[int]], list[int]]:
    """A feasible plan of the full model built in numpy: ``(stops per robot, unplaced tasks)``.

    Robot after robot, each carries one task at a time: from where it is, it
    takes the open task whose pickup it can start serving earliest such that
    it can still deliver it and reach its end in time (windows, shift end,
    capacity, skills, as the engine checks them); when none fits, the next
    robot starts. ``data`` is the engine's :class:`~mrta.solvers.engine.StopData`.
    """
    n, m = data.num_robots, data.num_tasks
    D, e, lt, s, q = data.dist, data.earliest, data.latest, data.service, data.demand
    open_ = np.ones(m, bool)
    routes: list[list[int]] = [[] for _ in range(n)]
    tasks = np.arange(m)
    drops = tasks + m
    leg = D[tasks, drops]
    for r in range(n):
        if not open_.any():
            break
        inv_v = 1.0 / float(data.speed[r])
        start, end = 2 * m + r, 2 * m + n + r
        fits = data.allowed[r] & (q[:m] <= data.capacity[r] + 1e-7)
        cur, t = start, max(float(e[start]), 0.0) + float(s[start])
        back = D[drops, end] * inv_v
        while True:
            cand = open_ & fits
            if not cand.any():
                break
            arr_p = t + D[cur, :m] * inv_v
            start_p = np.maximum(arr_p, e[:m])
            arr_d = start_p + s[:m] + leg * inv_v
            start_d = np.maximum(arr_d, e[m : 2 * m])
            home = start_d + s[m : 2 * m] + back
            ok = cand & (arr_p <= lt[:m]) & (arr_d <= lt[m : 2 * m]) & (home <= lt[end])
            if not ok.any():
                break
            key = np.where(ok, start_p, np.inf)
            j = int(np.argmin(key))
            routes[r] += [j, m + j]
            open_[j] = False
            cur, t = m + j, float(start_d[j] + s[m + j])
    return routes, [int(j) for j in np.flatnonzero(open_)]


def fallback_tasks(S: np.ndarray, T: np.ndarray, allowed: np.ndarray) -> list[list[int]]:
    """Task routes of the capacity-1 model by nearest neighbour, in numpy.

    At each step the (robot, task) pair with the cheapest leg from the
    robot's last drop-off (or start) to the task's pickup is taken; only
    pairs ``allowed`` (skills) count. Raises nothing: a task no robot may do
    is left out, which the caller reports.
    """
    n, m = S.shape
    routes: list[list[int]] = [[] for _ in range(n)]
    rows = np.array(S, dtype=np.float64)
    rows[~allowed] = np.inf
    taken = np.zeros(m, bool)
    for _ in range(m):
        rows[:, taken] = np.inf
        flat = int(np.argmin(rows))
        r, j = divmod(flat, m)
        if not np.isfinite(rows[r, j]):
            break
        routes[r].append(j)
        taken[j] = True
        rows[r] = np.where(allowed[r], T[j], np.inf)
    return routes


#: What :attr:`SolverOutput.note` says of a plan built without the kernels.
FALLBACK_NOTE = (
    "the time limit ran out while the kernels compiled (numba's cache was cold): "
    "this plan was built without them by a simple construction; later commands load "
    "them from the cache (or run `mrta warm-up` once)"
)

#: What :attr:`SolverOutput.note` says of a plan built by the engine's construction stage alone.
STAGED_NOTE = (
    "the time limit ran out while the search's kernels compiled (numba's cache was cold): "
    "this plan is the engine's regret insertion and local search, without the search; "
    "later commands load every kernel from the cache (or run `mrta warm-up` once)"
)


def staged_full(evaluator: CostEvaluator, budget: Budget) -> list[list[int]] | None:
    """The engine's construction stage on the full model, if it is cached; else None.

    Regret-1, -2 and -3 insertion priced by the objective (and by distance
    under a time objective; while ``budget`` lasts, at least one), each
    polished by the engine's local search if that stage is cached too; the
    plan of the best :meth:`~mrta.objectives.CostEvaluator.stop_key`, as stops
    per robot. None if the stage is not cached or leaves tasks over.
    """
    if not is_ready("engine", "construction"):
        return None
    from mrta.solvers import engine

    stages = STAGES["engine"]
    _call(stages["construction"])  # loads the stage's kernels from the cache
    polish = is_ready("engine", "local-search")
    if polish:
        _call(stages["local-search"])
    _, weights = engine.objective_weights(evaluator)
    best: tuple[tuple[float, ...], list[list[int]]] | None = None
    for eng, state in engine.insertion_plans(engine.stop_data(evaluator), weights, (1, 2, 3)):
        # pass by pass, so that the budget bounds it (at 2000 requests a pass takes seconds)
        while polish and not budget.exhausted() and eng.local_search(state, max_passes=1) > 1e-9:
            pass
        stops = eng.routes_of(state)
        key = evaluator.stop_key(stops)
        if best is None or key < best[0]:
            best = (key, stops)
        if budget.exhausted():
            break
    return None if best is None else best[1]


def fallback_full_output(
    solver_name: str, evaluator: CostEvaluator, budget: Budget
) -> SolverOutput:
    """A plan of the full model of ``evaluator`` when the engine's kernels did not compile in time.

    The engine's construction (:func:`staged_full`) if its stage is cached,
    else :func:`fallback_full` (numpy only), as a solver's output.

    Raises
    ------
    NoSolutionError
        If the construction leaves tasks over (too few robots for one task at a time).
    """
    from mrta.solvers.engine import stop_data, stops_output

    data = stop_data(evaluator)
    stops = staged_full(evaluator, budget)
    note = STAGED_NOTE
    if stops is None:
        note = FALLBACK_NOTE
        stops, left = fallback_full(data)
        if left:
            ids = ", ".join(str(j) for j in left[:5])
            more = f" and {len(left) - 5} more" if len(left) > 5 else ""
            raise NoSolutionError(
                f"{solver_name}: the time limit ran out while the kernels compiled (cold cache), "
                f"and the simple construction left task index(es) {ids}{more} unplaced; "
                "run `mrta warm-up` once or give a longer --time-limit"
            )
    out = stops_output(evaluator, stops, 0, [], "time_limit", note)
    out.history.append(out.cost)
    return out


def fallback_tasks_output(solver_name: str, evaluator: CostEvaluator) -> SolverOutput:
    """:func:`fallback_tasks` on the capacity-1 model of ``evaluator``, as a solver's output.

    Raises
    ------
    NoSolutionError
        If some task no robot may do is left over.
    """
    c = evaluator.costs
    routes = fallback_tasks(np.asarray(c.S), np.asarray(c.T), np.asarray(evaluator.allowed))
    done = sum(len(r) for r in routes)
    if done < c.num_tasks:
        raise NoSolutionError(f"{solver_name}: {c.num_tasks - done} task(s) fit no robot")
    cost = float(evaluator.value(routes))
    return SolverOutput(
        routes, cost, num_iterations=0, history=[cost], status="time_limit", note=FALLBACK_NOTE
    )


def main(argv: Sequence[str] | None = None) -> int:
    """The compiling child (``python -m mrta.solvers.warm KIND``, options below)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m mrta.solvers.warm")
    parser.add_argument("kind", choices=KINDS)
    parser.add_argument("--first", choices=("local-search",), default=None)
    parser.add_argument("--lock", type=Path, default=None)
    parser.add_argument("--wait-share", action="store_true")
    args = parser.parse_args(argv)
    fd = None
    if args.lock is not None:
        try:
            import fcntl

            fd = os.open(args.lock, os.O_RDWR | os.O_CREAT, 0o644)
            fcntl.flock(fd, fcntl.LOCK_EX)
        except (ImportError, OSError):
            fd = None
    try:
        _run_warm_up(args.kind, args.first, args.wait_share)
        if args.first is None:
            _write_manifest(args.kind)
    finally:
        if fd is not None:
            os.close(fd)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
