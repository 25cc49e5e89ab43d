"""Peer solvers of the pickup-and-delivery problem with time windows: PyVRP and OR-Tools.

Both take a :class:`~mrta.lilim.LiLimData` and a time limit and return routes
of Li & Lim node ids (depot left out), which the benchmark checks and scores
with :func:`mrta.lilim.check_solution` in double precision, like every other
solver. Both libraries are optional: a missing one is a one-line
:class:`~mrta.errors.InputError` naming the package to install.

Both work on integers, so distances and times are scaled by :data:`SCALE`
and rounded (each leg's time rounded *up*, so that a plan feasible in the
integer model stays feasible in double precision); the objective is made
hierarchical (fewest vehicles, then distance) by a fixed cost per vehicle
larger than the distance of any sensible plan (:func:`vehicle_cost`).

- **PyVRP 0.14**: one depot, one :class:`pyvrp.Shipment` per request (pickup
  and delivery windows and service times, the demand as its amount), one
  vehicle type of ``K`` vehicles with capacity ``Q``, the depot's window as
  the shift, and the fixed cost; ``pyvrp.Model.solve`` with a
  ``MaxRuntime`` stop.
- **OR-Tools**: ``RoutingModel`` with ``AddPickupAndDelivery`` (same
  vehicle, pickup before delivery), a capacity dimension, a time dimension
  with waiting (slack) and the windows, ``SetFixedCostOfAllVehicles``, guided
  local search; run once with ``PARALLEL_CHEAPEST_INSERTION`` and once with
  ``PATH_CHEAPEST_ARC`` as first solution, each for half the time limit, the
  better kept (fewer vehicles, then less distance).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from mrta.errors import InputError
from mrta.lilim import LiLimData, check_solution

#: Integer scaling of distances and times for the peers.
SCALE = 1000


def _require(module: str, package: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(
            f"the peer needs {package!r}, which is not installed (pip install {package})"
        ) from None


def _nodes(data: LiLimData) -> list[int]:
    """Depot first, then every pickup and delivery, in file order."""
    return [0, *(nid for nid in data.nodes if nid != 0)]


def _leg(data: LiLimData, a: int, b: int) -> float:
    na, nb = data.nodes[a], data.nodes[b]
    dx, dy = na.x - nb.x, na.y - nb.y
    return math.sqrt(dx * dx + dy * dy)


def vehicle_cost(data: LiLimData) -> int:
    """A fixed cost per vehicle above the (scaled) distance of serving each request alone."""
    total = 0.0
    for p, d in data.pairs:
        total += _leg(data, 0, p) + _leg(data, p, d) + _leg(data, d, 0)
    return math.ceil(SCALE * max(total, 1.0))


def _key(data: LiLimData, routes: list[list[int]]) -> tuple[int, float, float]:
    """``(infeasible?, vehicles, distance)``: the smaller the better."""
    check = check_solution(data, routes)
    return (0 if check.is_feasible else 1, check.num_vehicles, check.distance)


def solve_pyvrp(data: LiLimData, time_limit: float, seed: int = 0) -> list[list[int]]:
    """PyVRP 0.14 on ``data`` for ``time_limit`` seconds (see the module docstring)."""
    pyvrp = _require("pyvrp", "pyvrp")
    from pyvrp.stop import MaxRuntime

    model = pyvrp.Model()
    ids = _nodes(data)
    locs = {nid: model.add_location(data.nodes[nid].x, data.nodes[nid].y) for nid in ids}
    depot_node = data.depot
    depot = model.add_depot(locs[0], tw_early=0, tw_late=int(SCALE * depot_node.latest))
    model.add_vehicle_type(
        num_available=data.num_vehicles,
        capacity=round(data.capacity),
        start_depot=depot,
        end_depot=depot,
        fixed_cost=vehicle_cost(data),
        tw_early=int(SCALE * depot_node.earliest),
        tw_late=int(SCALE * depot_node.latest),
    )
    for p, d in data.pairs:
        a, b = data.nodes[p], data.nodes[d]
        model.add_shipment(
            locs[p],
            locs[d],
            pickup_tw_early=math.ceil(SCALE * a.earliest),
            pickup_tw_late=int(SCALE * a.latest),
            pickup_service_duration=math.ceil(SCALE * a.service),
            delivery_tw_early=math.ceil(SCALE * b.earliest),
            delivery_tw_late=int(SCALE * b.latest),
            delivery_service_duration=math.ceil(SCALE * b.service),
            amount=round(a.demand),
            name=str(p),
        )
    for u in ids:
        for v in ids:
            if u != v:
                dist = SCALE * _leg(data, u, v)
                model.add_edge(locs[u], locs[v], round(dist), math.ceil(dist))
    result = model.solve(MaxRuntime(time_limit), seed=seed, display=False)
    pickups = [p for p, _ in data.pairs]
    deliveries = [d for _, d in data.pairs]
    routes: list[list[int]] = []
    for route in result.best.routes():
        seq = []
        for act in route.schedule():
            if act.is_pickup():
                seq.append(pickups[act.idx])
            elif act.is_delivery():
                seq.append(deliveries[act.idx])
        if seq:
            routes.append(seq)
    return routes


def solve_ortools(data: LiLimData, time_limit: float, seed: int = 0) -> list[list[int]]:
    """OR-Tools routing on ``data``: both first-solution strategies, half the time each."""
    _require("ortools.constraint_solver.pywrapcp", "ortools")
    from ortools.constraint_solver import routing_enums_pb2

    strategies = (
        routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION,
        routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC,
    )
    best: list[list[int]] | None = None
    best_key: tuple[int, float, float] | None = None
    start = time.perf_counter()
    for k, strategy in enumerate(strategies):
        left = time_limit - (time.perf_counter() - start)
        share = left / (len(strategies) - k)
        routes = _ortools_once(data, max(1.0, share), strategy)
        if routes is None:
            continue
        key = _key(data, routes)
        if best_key is None or key < best_key:
            best, best_key = routes, key
    if best is None:
        raise InputError(f"OR-Tools found no plan of {data.name} within {time_limit:g} s")
    return best


def _ortools_once(data: LiLimData, time_limit: float, strategy: Any) -> list[list[int]] | None:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    ids = _nodes(data)
    index_of = {nid: k for k, nid in enumerate(ids)}
    num = len(ids)
    dist = [[round(SCALE * _leg(data, a, b)) for b in ids] for a in ids]
    travel = [[math.ceil(SCALE * _leg(data, a, b)) for b in ids] for a in ids]
    service = [math.ceil(SCALE * data.nodes[nid].service) for nid in ids]
    manager = pywrapcp.RoutingIndexManager(num, data.num_vehicles, 0)
    routing = pywrapcp.RoutingModel(manager)

    def dist_cb(i: int, j: int) -> int:
        return int(dist[manager.IndexToNode(i)][manager.IndexToNode(j)])

    def time_cb(i: int, j: int) -> int:
        a, b = int(manager.IndexToNode(i)), int(manager.IndexToNode(j))
        return int(service[a] + travel[a][b])

    def demand_cb(i: int) -> int:
        return round(data.nodes[ids[manager.IndexToNode(i)]].demand)

    dist_idx = routing.RegisterTransitCallback(dist_cb)
    routing.SetArcCostEvaluatorOfAllVehicles(dist_idx)
    routing.SetFixedCostOfAllVehicles(vehicle_cost(data))
    cap_idx = routing.RegisterUnaryTransitCallback(demand_cb)
    routing.AddDimensionWithVehicleCapacity(
        cap_idx, 0, [round(data.capacity)] * data.num_vehicles, True, "load"
    )
    horizon = int(SCALE * data.depot.latest)
    time_idx = routing.RegisterTransitCallback(time_cb)
    routing.AddDimension(time_idx, horizon, horizon, False, "time")
    time_dim = routing.GetDimensionOrDie("time")
    for nid in ids[1:]:
        node = data.nodes[nid]
        index = manager.NodeToIndex(index_of[nid])
        time_dim.CumulVar(index).SetRange(
            math.ceil(SCALE * node.earliest), int(SCALE * node.latest)
        )
    for v in range(data.num_vehicles):
        time_dim.CumulVar(routing.Start(v)).SetRange(int(SCALE * data.depot.earliest), horizon)
        time_dim.CumulVar(routing.End(v)).SetRange(0, horizon)
    solver = routing.solver()
    for p, d in data.pairs:
        pi, di = manager.NodeToIndex(index_of[p]), manager.NodeToIndex(index_of[d])
        routing.AddPickupAndDelivery(pi, di)
        solver.Add(routing.VehicleVar(pi) == routing.VehicleVar(di))
        solver.Add(time_dim.CumulVar(pi) <= time_dim.CumulVar(di))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = strategy
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(1000 * time_limit))
    solution = routing.SolveWithParameters(params)
    if solution is None:
        return None
    routes = []
    for v in range(data.num_vehicles):
        index = routing.Start(v)
        seq = []
        while not routing.IsEnd(index):
            node = manager.IndexToNode(index)
            if node != 0:
                seq.append(ids[node])
            index = solution.Value(routing.NextVar(index))
        if seq:
            routes.append(seq)
    return routes


#: Peer name -> ``solve(data, time_limit, seed) -> routes``.
PEERS: dict[str, Callable[[LiLimData, float, int], list[list[int]]]] = {
    "pyvrp": solve_pyvrp,
    "ortools": solve_ortools,
}

__all__ = ["PEERS", "SCALE", "solve_ortools", "solve_pyvrp", "vehicle_cost"]
