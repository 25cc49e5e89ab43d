"""Peer solvers for the benchmarks: OR-Tools routing and PyVRP, run as their own users would.

Every benchmark that compares ``mrta`` with a peer takes the peer from this
module, so that all of them build it the same way, at its best documented
settings for the case, with the same wall-clock budget as ``mrta``
*including model building*, and record the machine's load around each
measurement.

The case (``mrta``'s problem): robot ``i`` starts at ``s_i``, drives to task
``j``'s pickup and straight on to its drop-off, and stops after its last
drop-off (an open route). Both peers get one node per task (pickup and
drop-off together: a robot carries one item), one start per robot and one
shared free end, the arc into a task costing the leg to its pickup plus its
loaded leg (``T[j, k] + L[k]``, ``S[i, k] + L[k]``), in integer millimetres.
Plans are scored on ``mrta``'s own matrices by :class:`mrta.objectives.CostEvaluator`.

**OR-Tools** (``pywrapcp`` routing, :func:`ortools_solve`). Its documentation
recommends building a first solution and improving it with guided local
search under a time limit. Which first-solution strategy is best depends on
the instance, so by default (``first="best"``) the first solutions of
``PARALLEL_CHEAPEST_INSERTION`` and ``PATH_CHEAPEST_ARC`` are both built and
guided local search runs from the better one for all the time left. Both
strategies share the one budget: running guided local search from each with
the full budget and keeping the better would give OR-Tools twice ``mrta``'s
time. ``first="split"`` runs guided local search from each with half of what
is left and keeps the better; ``first=<strategy name>`` runs one strategy
with all of it (``python benchmarks/peers.py compare`` prints the three side
by side). For the time objectives a time dimension carries each robot's own
times in centiseconds (an arc into task ``k`` takes ``(leg + L[k]) / v +
pickup service + drop-off service``, a robot's start cumul is its ``ready``
time): ``makespan`` is ``SetGlobalSpanCostCoefficient``, ``delivery`` a soft
upper bound 0 on every task's cumul, 1 s weighing as 10 m of distance; plain
distance has no dimension. Skills remove the banned robots from a task's
vehicle variable.

**PyVRP** (0.14, :func:`pyvrp_solve`, distance only: PyVRP has no min-max
objective). ``pyvrp.solve`` with its default parameters and
``MaxRuntime(budget left after building ProblemData)``: one vehicle type per
robot from its start depot to a shared end depot reached at no cost.

**Load.** :func:`measure` reads the 1-minute load average before and after a
measurement; a figure measured while it was above the number of cores is
*loaded* (:attr:`Load.loaded`): the benchmark tables mark it, and it does not
go into the README.

Usage as a module (from a script in ``benchmarks/``)::

    from peers import measure, ortools_solve, pyvrp_solve
    found = ortools_solve(evaluator, time_limit=10.0)   # a PeerResult
    found.value, found.wall_s, found.load

Command line::

    python benchmarks/peers.py compare --robots 20 --tasks 500 --time-limit 10 --seeds 3
    python benchmarks/peers.py pyvrp INSTANCE.json --time-limit 20 --seed 1   # JSON out

(``pyvrp`` counts its budget as ``mrta solve --time-limit`` does: the
process's start-up up to 10 % of the limit, then everything.)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from mrta.costs import CostMatrices
from mrta.objectives import CostEvaluator

#: Integer scales: millimetres and centiseconds.
DIST_SCALE = 1000.0
TIME_SCALE = 100.0
#: Cost units per centisecond of makespan or of a delivery time (1 s = 10 m).
TIME_WEIGHT = 100
#: The cost of an arc that does not exist (an infinite leg in the matrices).
BIG = 10**12
#: OR-Tools' first-solution strategies tried by ``first="best"`` and ``"split"``.
FIRST_SOLUTIONS = ("PARALLEL_CHEAPEST_INSERTION", "PATH_CHEAPEST_ARC")
#: The ways :func:`ortools_solve` spends its budget.
ORTOOLS_MODES = ("best", "split", *FIRST_SOLUTIONS)

T = TypeVar("T")


@dataclass(frozen=True)
class Load:
    """The 1-minute load average before and after a measurement.

    Examples
    --------
    >>> Load(0.4, 0.9, 2).loaded, Load(1.5, 2.5, 2).loaded
    (False, True)
    >>> str(Load(1.5, 2.5, 2))
    '1.50-2.50 loaded'
    """

    before: float
    after: float
    cores: int

    @property
    def loaded(self) -> bool:
        """True if the load average was above the number of cores at either end."""
        return max(self.before, self.after) > self.cores

    def __str__(self) -> str:
        text = f"{self.before:.2f}-{self.after:.2f}"
        return text + " loaded" if self.loaded else text


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def load_average() -> float:
    """The 1-minute load average (``os.getloadavg``)."""
    return os.getloadavg()[0]


def measure(run: Callable[[], T]) -> tuple[T, float, Load]:
    """``run()``'s result, its wall seconds and the load average around it."""
    before = load_average()
    t = time.perf_counter()
    out = run()
    wall = time.perf_counter() - t
    return out, wall, Load(before, load_average(), cores())


def worst(loads: list[Load]) -> Load:
    """One load for several measurements: the lowest before and the highest after."""
    return Load(min(x.before for x in loads), max(x.after for x in loads), loads[0].cores)


@dataclass
class PeerResult:
    """One run of a peer.

    Attributes
    ----------
    peer
        ``"ortools"`` or ``"pyvrp"``.
    routes
        Task indices per robot, or None if the peer found no plan in time.
    value
        The evaluator's objective value of ``routes`` (inf if none or infeasible).
    wall_s
        Wall seconds of the whole run, model building included.
    budget_s
        The budget it was given (model building included).
    detail
        How the plan was found (OR-Tools: the first-solution strategy the
        kept plan started from).
    load
        The load average before and after the run.
    """

    peer: str
    routes: list[list[int]] | None
    value: float
    wall_s: float
    budget_s: float
    detail: str
    load: Load


def have_ortools() -> bool:
    """True if OR-Tools can be imported."""
    try:
        import ortools.constraint_solver.pywrapcp  # noqa: F401
    except ImportError:
        return False
    return True


def have_pyvrp() -> bool:
    """True if PyVRP can be imported."""
    try:
        import pyvrp  # noqa: F401
    except ImportError:
        return False
    return True


def arc_costs(costs: CostMatrices) -> np.ndarray:
    """Arc distances between ``m`` tasks, ``n`` starts and a free end (``m + n + 1`` nodes).

    Node ``k < m`` is task ``k`` (the arc into it includes its loaded leg),
    ``m + i`` robot ``i``'s start and ``m + n`` the end every route shares;
    missing arcs are ``inf``.
    """
    n, m = costs.num_robots, costs.num_tasks
    S, T_, L = np.asarray(costs.S), np.asarray(costs.T), np.asarray(costs.L)
    N = m + n + 1
    dist = np.full((N, N), np.inf)
    dist[:m, :m] = T_ + L[None, :]
    dist[m : m + n, :m] = S + L[None, :]
    dist[:, m + n] = 0.0
    np.fill_diagonal(dist, 0.0)
    return dist


def _integer(a: np.ndarray, scale: float) -> np.ndarray:
    return np.where(np.isfinite(a), np.round(a * scale), BIG).astype(np.int64)


def ortools_solve(
    ev: CostEvaluator,
    time_limit: float,
    *,
    first: str = "best",
    started: float | None = None,
) -> PeerResult:
    """OR-Tools routing on ``ev``'s matrices and objective within ``time_limit`` s in all.

    Parameters
    ----------
    ev
        The instance's matrices, objective, speeds, service times and skills.
    time_limit
        Wall seconds for everything: building the model, the first
        solutions and guided local search.
    first
        ``"best"`` (default): guided local search from the better first
        solution of :data:`FIRST_SOLUTIONS`; ``"split"``: from each, half the
        time left each, the better kept; or one strategy's name.
    started
        ``time.perf_counter()`` at which the budget started (default: now),
        e.g. before the cost matrices were built.

    Raises
    ------
    ValueError
        If ``first`` is none of :data:`ORTOOLS_MODES`.
    """
    if first not in ORTOOLS_MODES:
        raise ValueError(f"first={first!r}: use one of {', '.join(ORTOOLS_MODES)}")
    # Imported before the clock starts, as mrta's solvers load their code before theirs.
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    before = load_average()
    t0 = time.perf_counter() if started is None else started

    n, m = ev.costs.num_robots, ev.costs.num_tasks
    dist = arc_costs(ev.costs)
    N = m + n + 1
    manager = pywrapcp.RoutingIndexManager(N, n, [m + i for i in range(n)], [m + n] * n)
    routing = pywrapcp.RoutingModel(manager)
    arc = routing.RegisterTransitMatrix(_integer(dist, DIST_SCALE).tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(arc)
    if ev.w_makespan > 0 or ev.w_delivery > 0:
        _add_time(routing, manager, ev, dist)
    if ev.restricted:
        for k in range(m):
            banned = [int(i) for i in np.flatnonzero(~ev.allowed[:, k])]
            if banned:
                routing.VehicleVar(manager.NodeToIndex(k)).RemoveValues(banned)

    strategies = routing_enums_pb2.FirstSolutionStrategy
    gls = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH

    def left() -> float:
        return time_limit - (time.perf_counter() - t0)

    def params(strategy: str | None, seconds: float) -> Any:
        prm = pywrapcp.DefaultRoutingSearchParameters()
        if strategy is not None:
            prm.first_solution_strategy = getattr(strategies, strategy)
            prm.solution_limit = 1
        else:
            prm.local_search_metaheuristic = gls
        prm.time_limit.FromMilliseconds(max(1, int(seconds * 1000)))
        return prm

    def better(a: Any, b: Any) -> bool:
        return a is not None and (b is None or a.ObjectiveValue() < b.ObjectiveValue())

    best, best_name = None, ""
    names = FIRST_SOLUTIONS if first in ("best", "split") else (first,)
    starts = []
    for name in names:
        if left() <= 0.01:
            break
        sol = routing.SolveWithParameters(params(name, left()))
        if sol is not None:
            starts.append((name, sol))
        if better(sol, best):
            best, best_name = sol, name
    if first == "split":
        # Each first solution gets half of what is left once both are built.
        best, best_name = None, ""
        share = left() / max(1, len(starts))
        for k, (name, sol) in enumerate(starts):
            seconds = left() if k == len(starts) - 1 else share
            kept = sol
            if seconds > 0.01:
                improved = routing.SolveFromAssignmentWithParameters(sol, params(None, seconds))
                if improved is not None and improved.ObjectiveValue() <= sol.ObjectiveValue():
                    kept = improved
            if better(kept, best):
                best, best_name = kept, name
    elif best is not None and left() > 0.01:
        improved = routing.SolveFromAssignmentWithParameters(best, params(None, left()))
        if improved is not None and improved.ObjectiveValue() <= best.ObjectiveValue():
            best = improved
    routes = None
    if best is not None:
        routes = []
        for v in range(n):
            idx = best.Value(routing.NextVar(routing.Start(v)))
            route = []
            while not routing.IsEnd(idx):
                route.append(manager.IndexToNode(idx))
                idx = best.Value(routing.NextVar(idx))
            routes.append(route)
    value = ev.value(routes) if routes is not None and ev.feasible(routes) else float("inf")
    detail = best_name if first != "split" else f"split, kept {best_name}"
    wall = time.perf_counter() - t0
    return PeerResult("ortools", routes, value, wall, time_limit, detail, _load(before))


def _add_time(routing: Any, manager: Any, ev: CostEvaluator, dist: np.ndarray) -> None:
    """The time dimension of the makespan and delivery terms (see the module docstring)."""
    n, m = ev.costs.num_robots, ev.costs.num_tasks
    N = dist.shape[0]
    service = (ev.pickup_service + ev.dropoff_service)[None, :]

    def time_matrix(i: int) -> list[list[int]]:
        tt = np.zeros((N, N))
        tt[:, :m] = dist[:, :m] / ev.speed[i] + service
        np.fill_diagonal(tt, 0.0)
        tt[~np.isfinite(dist)] = np.inf
        return _integer(tt, TIME_SCALE).tolist()

    if bool(np.all(ev.speed == ev.speed[0])):
        transits = [routing.RegisterTransitMatrix(time_matrix(0))] * n
    else:
        transits = [routing.RegisterTransitMatrix(time_matrix(i)) for i in range(n)]
    routing.AddDimensionWithVehicleTransits(transits, 0, 10**11, False, "time")
    dim = routing.GetDimensionOrDie("time")
    for i in range(n):
        r = round(float(ev.ready[i]) * TIME_SCALE)
        dim.CumulVar(routing.Start(i)).SetRange(r, r)
    if ev.w_makespan > 0:
        dim.SetGlobalSpanCostCoefficient(round(TIME_WEIGHT * ev.w_makespan))
    if ev.w_delivery > 0:
        weight = round(TIME_WEIGHT * ev.w_delivery)
        for k in range(m):
            dim.SetCumulVarSoftUpperBound(manager.NodeToIndex(k), 0, weight)


def _load(before: float) -> Load:
    return Load(before, load_average(), cores())


def pyvrp_solve(
    costs: CostMatrices, time_limit: float, *, seed: int = 0, started: float | None = None
) -> PeerResult:
    """PyVRP's default ``solve`` for total distance within ``time_limit`` s in all.

    Building its ``ProblemData`` counts against the budget; the search gets
    ``MaxRuntime`` of what is left. ``started`` as in :func:`ortools_solve`
    (``python benchmarks/peers.py pyvrp`` counts the process's start-up as
    ``mrta solve`` does).
    """
    import pyvrp
    from pyvrp.stop import MaxRuntime

    before = load_average()
    t0 = time.perf_counter() if started is None else started

    n, m = costs.num_robots, costs.num_tasks
    S, T_, L = np.asarray(costs.S), np.asarray(costs.T), np.asarray(costs.L)
    # PyVRP locations: robot starts 0..n-1, the free end n, tasks n+1..n+m.
    N = n + 1 + m
    D = np.full((N, N), BIG, dtype=np.int64)
    D[:, n] = 0
    D[:n, n + 1 :] = _integer(S + L[None, :], DIST_SCALE)
    for a in range(0, m, 1000):  # in row blocks, without an N x N float temporary
        b = min(m, a + 1000)
        D[n + 1 + a : n + 1 + b, n + 1 :] = _integer(T_[a:b] + L[None, :], DIST_SCALE)
    np.fill_diagonal(D, 0)
    locations = [pyvrp.Location(0.0, 0.0) for _ in range(N)]
    depots = [pyvrp.Depot(location=i) for i in range(n + 1)]
    clients = [pyvrp.Client(location=n + 1 + j) for j in range(m)]
    types = [pyvrp.VehicleType(1, start_depot=i, end_depot=n) for i in range(n)]
    durations = np.zeros((N, N), dtype=np.int64)
    data = pyvrp.ProblemData(locations, clients, depots, types, [D], [durations])
    del D
    remaining = time_limit - (time.perf_counter() - t0)
    routes: list[list[int]] | None = None
    if remaining > 0:
        res = pyvrp.solve(data, MaxRuntime(remaining), seed=seed)
        if res.is_feasible():
            routes = [[] for _ in range(n)]
            for route in res.best.routes():
                routes[route.vehicle_type()] = [a.idx for a in route if a.is_client()]
    ev = CostEvaluator(costs, "distance")
    value = ev.value(routes) if routes is not None and ev.feasible(routes) else float("inf")
    wall = time.perf_counter() - t0
    if remaining <= 0:
        detail = f"budget spent building the model ({wall:.1f} s)"
    else:
        detail = "default solve" if routes is not None else "default solve, no feasible plan"
    return PeerResult("pyvrp", routes, value, wall, time_limit, detail, _load(before))


# -- command line ----------------------------------------------------------------


def _compare(args: argparse.Namespace) -> None:
    """Print OR-Tools' value per way of spending the budget, and mrta's beside it."""
    from mrta.costs import euclidean_costs
    from mrta.generate import random_scenario
    from mrta.objectives import evaluator_for
    from mrta.result import solve
    from mrta.solvers import get_solver, warm

    get_solver("aco")
    warm.warm_up_all(load=True)  # compiled code loaded before any clock starts
    modes = args.modes.split(",")
    head = f"{'seed':>4} {'solver':<44} {'value':>10} {'vs mrta':>8} {'wall s':>7}  load"
    print(
        f"{args.robots} robots x {args.tasks} tasks in 100 x 100 m, {args.objective}, "
        f"{args.time_limit:g} s each, {cores()} cores"
    )
    print(head)
    print("-" * (len(head) + 12))
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        problem = random_scenario(args.robots, args.tasks, 100.0, 100.0, seed)
        result, wall, load = measure(
            lambda p=problem, s=seed: solve(
                p, "aco", seed=s, time_limit=args.time_limit, objective=args.objective
            )
        )
        ours = result.value
        print(f"{seed:>4} {'mrta aco':<44} {ours:>10.3f} {'':>8} {wall:>7.2f}  {load}")
        for mode in modes:
            started = time.perf_counter()
            ev = evaluator_for(problem, euclidean_costs(problem), args.objective)
            r = ortools_solve(ev, args.time_limit, first=mode, started=started)
            label = f"OR-Tools {mode}" + (f" ({r.detail})" if mode == "best" else "")
            print(
                f"{seed:>4} {label:<44} {r.value:>10.3f} {100 * (r.value / ours - 1):>7.2f}% "
                f"{r.wall_s:>7.2f}  {r.load}",
                flush=True,
            )


def _pyvrp_json(args: argparse.Namespace) -> None:
    """Solve an instance file with PyVRP, its clock counted as ``mrta solve`` counts its own.

    ``mrta solve --time-limit B`` counts the process's start-up (Python,
    imports, reading the instance) up to ``STARTUP_SHARE * B`` and
    everything after it (matrices, model, search); so does this.
    """
    from mrta.cli import STARTUP_SHARE
    from mrta.console import process_start
    from mrta.costs import euclidean_costs
    from mrta.problem import read_instance

    birth = process_start()
    problem = read_instance(args.instance)
    now = time.perf_counter()
    started = now - min(max(0.0, now - birth), STARTUP_SHARE * args.time_limit)
    costs = euclidean_costs(problem, dtype=np.float64)
    r = pyvrp_solve(costs, args.time_limit, seed=args.seed, started=started)
    out = {"routes": r.routes, "value": r.value, "wall_s": r.wall_s, "detail": r.detail}
    out["load"] = [r.load.before, r.load.after]
    print(json.dumps(out))


def main(argv: list[str] | None = None) -> None:
    """``compare`` or ``pyvrp``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare", help="OR-Tools' ways of spending one budget, against aco")
    c.add_argument("--robots", type=int, default=20)
    c.add_argument("--tasks", type=int, default=500)
    c.add_argument("--time-limit", type=float, default=10.0)
    c.add_argument("--seeds", type=int, default=3)
    c.add_argument("--first-seed", type=int, default=0)
    c.add_argument("--objective", default="distance")
    c.add_argument("--modes", default=",".join(ORTOOLS_MODES), help="comma-separated")
    c.set_defaults(func=_compare)
    p = sub.add_parser("pyvrp", help="PyVRP on an instance file, budget from process start")
    p.add_argument("instance")
    p.add_argument("--time-limit", type=float, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_pyvrp_json)
    args = ap.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
