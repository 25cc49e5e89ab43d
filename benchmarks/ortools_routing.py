"""OR-Tools routing for the three objectives: the peer every benchmark compares with.

The model (OR-Tools 9.x, ``pywrapcp``): one node per task (its pickup and
drop-off together: a robot carries one item, so it drives straight from one
to the other), one start node per robot and one shared free end (open
routes). Arc costs are distances in millimetres, the loaded leg included in
the arc into a task. A time dimension carries each robot's own times in
centiseconds: an arc into task ``k`` takes ``(leg + L[k]) / v + pickup
service + drop-off service``; a robot's start cumul is fixed at its
``ready`` time, so the cumul at a task is its drop-off completion time.

- ``makespan``: ``SetGlobalSpanCostCoefficient`` on the time dimension
  (1 s of span weighs as 10 m of distance, so distance mostly breaks ties);
- ``delivery``: a soft upper bound 0 on every task's cumul (the same weight:
  each completion time counts in full);
- ``distance``: the arc costs alone.

Skills remove the robots that may not do a task from its vehicle variable
(``routing.VehicleVar(index).RemoveValues``: OR-Tools 9.15's
``SetAllowedVehiclesForIndex`` does not accept Python lists).

Search: the first solutions of ``PARALLEL_CHEAPEST_INSERTION`` and
``PATH_CHEAPEST_ARC`` are both built, and guided local search runs from the
better one for the rest of the time budget (the first solutions count
against it). The plan is scored by :class:`mrta.objectives.CostEvaluator`.

Usage as a module::

    from ortools_routing import ortools_solve
    found = ortools_solve(evaluator, time_limit=1.0)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mrta.objectives import CostEvaluator

#: Integer scales: millimetres and centiseconds.
DIST_SCALE = 1000.0
TIME_SCALE = 100.0
#: Cost units per centisecond of makespan or of a delivery time (1 s = 10 m).
TIME_WEIGHT = 100
_BIG = 10**12


@dataclass
class OrToolsResult:
    """One OR-Tools run.

    Attributes
    ----------
    routes
        One list of task indices per robot (None if OR-Tools found nothing).
    value
        The evaluator's objective value of ``routes`` (inf if none).
    first
        Name of the first-solution strategy that guided local search started from.
    wall_s
        Wall time of the whole run (model building included).
    """

    routes: list[list[int]] | None
    value: float
    first: str
    wall_s: float


def have_ortools() -> bool:
    """True if OR-Tools can be imported."""
    try:
        import ortools.constraint_solver.pywrapcp  # noqa: F401
    except ImportError:
        return False
    return True


def ortools_solve(ev: CostEvaluator, time_limit: float) -> OrToolsResult:
    """Run OR-Tools on ``ev``'s instance and objective for ``time_limit`` seconds in all."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    t0 = time.perf_counter()
    c = ev.costs
    n, m = c.num_robots, c.num_tasks
    S, T, L = np.asarray(c.S), np.asarray(c.T), np.asarray(c.L)
    # Nodes 0..m-1 tasks, m..m+n-1 robot starts, m+n the free end of every route.
    N = m + n + 1
    dist = np.zeros((N, N))
    dist[:m, :m] = T + L[None, :]
    dist[m : m + n, :m] = S + L[None, :]
    np.fill_diagonal(dist, 0.0)
    dist[:, m + n] = 0.0
    finite = np.isfinite(dist)
    manager = pywrapcp.RoutingIndexManager(N, n, [m + i for i in range(n)], [m + n] * n)
    routing = pywrapcp.RoutingModel(manager)
    dist_i = np.where(finite, np.round(dist * DIST_SCALE), _BIG).astype(np.int64)
    arc = routing.RegisterTransitMatrix(dist_i.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(arc)

    def time_matrix(i: int) -> list[list[int]]:
        tt = np.zeros((N, N))
        tt[:, :m] = dist[:, :m] / ev.speed[i] + (ev.pickup_service + ev.dropoff_service)[None, :]
        tt[:, m:] = 0.0
        np.fill_diagonal(tt, 0.0)
        return np.where(finite, np.round(tt * TIME_SCALE), _BIG).astype(np.int64).tolist()

    speeds_equal = bool(np.all(ev.speed == ev.speed[0]))
    if speeds_equal:
        shared = routing.RegisterTransitMatrix(time_matrix(0))
        transits = [shared] * n
    else:
        transits = [routing.RegisterTransitMatrix(time_matrix(i)) for i in range(n)]
    horizon = 10**11
    routing.AddDimensionWithVehicleTransits(transits, 0, horizon, False, "time")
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
    if ev.restricted:
        for k in range(m):
            banned = [int(i) for i in np.flatnonzero(~ev.allowed[:, k])]
            if banned:
                routing.VehicleVar(manager.NodeToIndex(k)).RemoveValues(banned)

    strategies = routing_enums_pb2.FirstSolutionStrategy
    best, best_name = None, ""
    for name in ("PARALLEL_CHEAPEST_INSERTION", "PATH_CHEAPEST_ARC"):
        left = time_limit - (time.perf_counter() - t0)
        if left <= 0.01:
            break
        prm = pywrapcp.DefaultRoutingSearchParameters()
        prm.first_solution_strategy = getattr(strategies, name)
        prm.solution_limit = 1
        prm.time_limit.FromMilliseconds(max(1, int(left * 1000)))
        sol = routing.SolveWithParameters(prm)
        if sol is not None and (best is None or sol.ObjectiveValue() < best.ObjectiveValue()):
            best, best_name = sol, name
    left = time_limit - (time.perf_counter() - t0)
    if best is not None and left > 0.01:
        prm = pywrapcp.DefaultRoutingSearchParameters()
        prm.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
        )
        prm.time_limit.FromMilliseconds(max(1, int(left * 1000)))
        improved = routing.SolveFromAssignmentWithParameters(best, prm)
        if improved is not None and improved.ObjectiveValue() <= best.ObjectiveValue():
            best = improved
    if best is None:
        return OrToolsResult(None, float("inf"), "", time.perf_counter() - t0)
    routes = []
    for v in range(n):
        idx = best.Value(routing.NextVar(routing.Start(v)))
        route = []
        while not routing.IsEnd(idx):
            route.append(manager.IndexToNode(idx))
            idx = best.Value(routing.NextVar(idx))
        routes.append(route)
    value = ev.value(routes) if ev.feasible(routes) else float("inf")
    return OrToolsResult(routes, value, best_name, time.perf_counter() - t0)
