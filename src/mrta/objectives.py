"""Objectives and the one cost evaluator every solver and consumer uses.

Three components, and weighted sums of them:

- ``distance``: total distance driven (metres; the paper's objective);
- ``makespan``: the time the last robot completes its last drop-off (seconds);
- ``delivery``: the sum over tasks of the drop-off completion times (seconds).

Times follow each robot's own speed and the tasks' service times. Robot
``i`` with speed ``v`` is free at its start at ``ready[i]``; along its route
``j1, j2, ...``::

    arrival at pickup j1   = ready[i] + S[i, j1] / v
    drop-off of j complete = arrival at pickup j + pickup_service[j]
                             + L[j] / v + dropoff_service[j]
    arrival at pickup k    = drop-off of the previous task complete + T[j, k] / v

A fourth term, ``robots`` (the number of robots with at least one task),
serves the pickup-and-delivery benchmarks: ``robots=1000,distance=1`` puts a
fixed cost on each robot used, and names without weights,
``robots,distance``, are *lexicographic*: fewest robots first, then least
distance (the Li & Lim / SINTEF rule).

The value of a plan is ``w_distance * distance + w_makespan * makespan +
w_delivery * delivery + w_robots * robots``; two plans of equal value are
ranked by total distance (so no plan drives more than it must for the same
finish). A lexicographic objective ranks plans by its levels in order, then
by distance; its ``value`` is the first level's.
:class:`CostEvaluator` computes all of it in one place, in the manner of
PyVRP's ``CostEvaluator``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from mrta.errors import InputError
from mrta.limits import as_float, short_repr

if TYPE_CHECKING:
    from mrta.costs import CostMatrices
    from mrta.problem import Problem

#: The objective components, in the order used everywhere.
COMPONENTS = ("distance", "makespan", "delivery")
#: Largest weight of an objective component (larger ones only risk overflowing sums).
MAX_WEIGHT = 1e6

#: Every term an objective may name: the components and ``robots`` (robots used).
TERMS = (*COMPONENTS, "robots")

#: Relative tolerance under which two objective values count as equal.
REL_TOL = 1e-9


@dataclass(frozen=True)
class Objective:
    """A weighted sum of ``distance``, ``makespan`` and ``delivery``.

    Parameters
    ----------
    weights
        Non-negative weight per term; terms left out weigh 0. At least one
        weight must be positive. A single term always weighs 1 (scaling it
        changes no ranking of plans).
    levels
        Term names in order of priority for a lexicographic objective
        (``("robots", "distance")``); ``weights`` is then ignored.

    Examples
    --------
    >>> Objective({"makespan": 1.0}).name
    'makespan'
    >>> parse_objective("distance=1,makespan=0.5").weights
    {'distance': 1.0, 'makespan': 0.5}
    """

    weights: Mapping[str, float] = field(default_factory=lambda: {"distance": 1.0})
    levels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.levels:
            levels = tuple(self.levels)
            for name in levels:
                if name not in TERMS:
                    raise InputError(f"unknown objective {name!r}; choose from {', '.join(TERMS)}")
            if len(set(levels)) != len(levels):
                raise InputError(f"objective {','.join(levels)!r} names a term twice")
            object.__setattr__(self, "levels", levels if len(levels) > 1 else ())
            object.__setattr__(self, "weights", {name: 1.0 for name in levels})
            return
        if not isinstance(self.weights, Mapping):
            raise InputError("objective weights must map component names to numbers")
        clean: dict[str, float] = {}
        for key in TERMS:
            if key in self.weights:
                w = self.weights[key]
                if isinstance(w, bool) or not isinstance(w, (int, float, np.number)):
                    raise InputError(
                        f"objective weight of {key!r} must be a number, got {short_repr(w)}"
                    )
                w = as_float(w, f"objective weight of {key!r}")
                if not math.isfinite(w) or w < 0:
                    raise InputError(f"objective weight of {key!r} must be >= 0, got {w}")
                if w > MAX_WEIGHT:
                    raise InputError(
                        f"objective weight of {key!r} must be at most {MAX_WEIGHT:g}, got {w:g}"
                    )
                if w > 0:
                    clean[key] = w
        unknown = sorted(set(self.weights) - set(TERMS))
        if unknown:
            raise InputError(
                f"unknown objective {short_repr(unknown[0])}; choose from {', '.join(TERMS)}, "
                "weights such as distance=1,makespan=0.5 or levels such as robots,distance"
            )
        if not clean:
            raise InputError("objective: at least one weight must be positive")
        if len(clean) == 1:  # one component: its weight does not change which plan is best
            clean = {key: 1.0 for key in clean}
        object.__setattr__(self, "weights", clean)

    @property
    def name(self) -> str:
        """``"distance"``, ``"distance=1,makespan=0.5"`` or ``"robots,distance"``."""
        if self.levels:
            return ",".join(self.levels)
        if len(self.weights) == 1 and next(iter(self.weights.values())) == 1.0:
            return next(iter(self.weights))
        return ",".join(f"{k}={_fmt(w)}" for k, w in self.weights.items())

    @property
    def components(self) -> frozenset[str]:
        """The components with a positive weight."""
        return frozenset(self.weights)

    def weight(self, component: str) -> float:
        """Weight of ``component`` (0 if absent)."""
        return float(self.weights.get(component, 0.0))

    @property
    def is_distance(self) -> bool:
        """True when only distance counts (the paper's objective, up to scale)."""
        return self.components == {"distance"}

    @property
    def is_lexicographic(self) -> bool:
        """True for names without weights (``robots,distance``): levels in order."""
        return bool(self.levels)

    def to_dict(
        self, value: float | None = None, levels: Sequence[float] | None = None
    ) -> dict[str, Any]:
        """``{"name", "weights", "value"}`` as written in plan JSON.

        A lexicographic objective writes ``{"name", "levels", "value"}`` with
        ``levels`` mapping each term to its value (when ``levels`` is given).
        """
        if self.levels:
            out: dict[str, Any] = {"name": self.name, "levels": list(self.levels)}
            if levels is not None:
                out["levels"] = dict(zip(self.levels, levels, strict=True))
        else:
            out = {"name": self.name, "weights": dict(self.weights)}
        if value is not None:
            out["value"] = value
        return out


def _fmt(w: float) -> str:
    return str(int(w)) if w == int(w) else repr(w)


DISTANCE = Objective({"distance": 1.0})


def parse_objective(spec: str | Objective | Mapping[str, float] | None) -> Objective:
    """An :class:`Objective` from a name, ``"name=w,name=w"`` text, a mapping or itself.

    Raises
    ------
    InputError
        For an unknown name, a bad weight or no positive weight.

    Examples
    --------
    >>> parse_objective("delivery").name
    'delivery'
    >>> parse_objective("distance=2,makespan=0").name
    'distance'
    """
    if spec is None:
        return DISTANCE
    if isinstance(spec, Objective):
        return spec
    if isinstance(spec, Mapping):
        return Objective(dict(spec))
    if not isinstance(spec, str):
        raise InputError(f"objective must be a name or weights, got {short_repr(spec)}")
    text = spec.strip()
    if not text:
        raise InputError("objective is empty; choose from " + ", ".join(TERMS))
    if "=" not in text and "," not in text:
        return Objective({text: 1.0})
    if "=" not in text:  # names without weights: lexicographic
        names = [part.strip() for part in text.split(",")]
        if "" in names:
            raise InputError(f"objective {spec!r}: an empty name between commas")
        return Objective(levels=tuple(names))
    weights: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(
                f"objective {short_repr(spec)}: write weights as name=number, "
                f"got {short_repr(part)} (or names only, such as robots,distance, "
                "for levels in order)"
            )
        if name in weights:
            raise InputError(f"objective {short_repr(spec)}: {short_repr(name)} is given twice")
        try:
            weights[name] = float(value)
        except ValueError:
            raise InputError(
                f"objective {short_repr(spec)}: weight {short_repr(value.strip())} is not a number"
            ) from None
    return Objective(weights)


def _frozen(a: Any, dtype: Any = np.float64) -> np.ndarray:
    out: np.ndarray = np.ascontiguousarray(a, dtype=dtype)
    out.setflags(write=False)
    return out


class CostEvaluator:
    """Objective values, route times and schedules of plans on one problem.

    Parameters
    ----------
    costs
        Distance matrices ``S``, ``T``, ``L`` (metres).
    objective
        What to minimise (:func:`parse_objective` accepts names and weights).
    speed
        ``(n,)`` robot speeds in m/s (default 1).
    ready
        ``(n,)`` seconds at which each robot is free at its start (default 0).
    pickup_service, dropoff_service
        ``(m,)`` seconds spent at each pickup and drop-off (default 0).
    allowed
        ``(n, m)`` bool: robot ``i`` may do task ``j`` (default all).
    demand, capacity
        ``(m,)`` task loads and ``(n,)`` robot capacities (default 1 each).
    pickup_window, dropoff_window
        ``(m, 2)`` ``[earliest, latest]`` service start times (default ``[0, inf]``).
    shift
        ``(n, 2)`` ``[start, end]`` of each robot's shift (default ``[0, inf]``).
    full
        Score routes as stops with loads, windows, ends and shifts (the full
        model; needs ``costs.D``). Default: when any of the above is given.

    Examples
    --------
    >>> from mrta.costs import CostMatrices
    >>> c = CostMatrices([[3.0, 1.0]], [[0.0, 2.0], [2.0, 0.0]], [1.0, 1.0])
    >>> ev = CostEvaluator(c, "delivery", speed=[1.0])
    >>> ev.route_stats(0, [1, 0])  # distance, finish, sum of drop-off times
    (5.0, 5.0, 7.0)
    """

    def __init__(
        self,
        costs: CostMatrices,
        objective: str | Objective | Mapping[str, float] | None = None,
        *,
        speed: Sequence[float] | np.ndarray | None = None,
        ready: Sequence[float] | np.ndarray | None = None,
        pickup_service: Sequence[float] | np.ndarray | None = None,
        dropoff_service: Sequence[float] | np.ndarray | None = None,
        allowed: np.ndarray | None = None,
        demand: Sequence[float] | np.ndarray | None = None,
        capacity: Sequence[float] | np.ndarray | None = None,
        pickup_window: np.ndarray | None = None,
        dropoff_window: np.ndarray | None = None,
        shift: np.ndarray | None = None,
        full: bool | None = None,
    ) -> None:
        n, m = costs.num_robots, costs.num_tasks
        given = (demand, capacity, pickup_window, dropoff_window, shift)
        self.full = any(a is not None for a in given) if full is None else full
        if self.full and costs.D is None:
            raise InputError(
                "evaluator: the full model (loads, windows, ends) needs the stop matrix D"
            )
        unbounded = np.tile([0.0, np.inf], (m, 1))
        self.demand = _frozen(np.ones(m) if demand is None else demand)
        self.capacity = _frozen(np.ones(n) if capacity is None else capacity)
        self.pickup_window = _frozen(unbounded if pickup_window is None else pickup_window)
        self.dropoff_window = _frozen(unbounded if dropoff_window is None else dropoff_window)
        self.shift = _frozen(np.tile([0.0, np.inf], (n, 1)) if shift is None else shift)
        self.costs = costs
        self.objective = parse_objective(objective)
        self.speed = _frozen(np.ones(n) if speed is None else speed)
        self.ready = _frozen(np.zeros(n) if ready is None else ready)
        self.pickup_service = _frozen(np.zeros(m) if pickup_service is None else pickup_service)
        self.dropoff_service = _frozen(np.zeros(m) if dropoff_service is None else dropoff_service)
        self.allowed = _frozen(np.ones((n, m), bool) if allowed is None else allowed, np.bool_)
        for name, a, shape in (
            ("speed", self.speed, (n,)),
            ("ready", self.ready, (n,)),
            ("pickup_service", self.pickup_service, (m,)),
            ("dropoff_service", self.dropoff_service, (m,)),
            ("allowed", self.allowed, (n, m)),
            ("demand", self.demand, (m,)),
            ("capacity", self.capacity, (n,)),
            ("pickup_window", self.pickup_window, (m, 2)),
            ("dropoff_window", self.dropoff_window, (m, 2)),
            ("shift", self.shift, (n, 2)),
        ):
            if a.shape != shape:
                raise InputError(f"evaluator: {name} must have shape {shape}, got {a.shape}")
        if not (np.isfinite(self.speed).all() and (self.speed > 0).all()):
            raise InputError("evaluator: speeds must be positive and finite")
        self.restricted = not bool(self.allowed.all())
        self.w_distance = self.objective.weight("distance")
        self.w_makespan = self.objective.weight("makespan")
        self.w_delivery = self.objective.weight("delivery")
        self.w_robots = self.objective.weight("robots")
        #: When each robot may leave its start: the later of ``ready`` and its shift's start.
        self.depart = _frozen(np.maximum(self.ready, self.shift[:, 0]))
        #: ``L[j] / v + services``: time from arrival at pickup ``j`` to its drop-off done,
        #: per robot, ``(n, m)``.
        self.task_time = _frozen(
            costs.L[None, :] / self.speed[:, None]
            + (self.pickup_service + self.dropoff_service)[None, :]
        )

    @property
    def is_distance(self) -> bool:
        """True when the objective is distance only and every robot may do every task."""
        return self.objective.is_distance and not self.restricted

    # -- single routes --------------------------------------------------------

    def route_stats(self, robot: int, route: Sequence[int]) -> tuple[float, float, float]:
        """``(distance, finish time, sum of drop-off completion times)`` of one route.

        An empty route finishes at the robot's ``ready`` time.
        """
        c = self.costs
        v = float(self.speed[robot])
        t = float(self.ready[robot])
        dist = 0.0
        total = 0.0
        prev = -1
        for j in route:
            leg = float(c.S[robot, j] if prev < 0 else c.T[prev, j])
            dist += leg + float(c.L[j])
            t += leg / v + float(self.task_time[robot, j])
            total += t
            prev = int(j)
        return dist, t, total

    # -- whole plans ----------------------------------------------------------

    def components(self, routes: Sequence[Sequence[int]]) -> tuple[float, float, float]:
        """``(total distance, makespan, total delivery time)`` of a plan."""
        dist = mk = deliv = 0.0
        for i, route in enumerate(routes):
            d, f, s = self.route_stats(i, route)
            dist += d
            deliv += s
            if route:
                mk = max(mk, f)
        return dist, mk, deliv

    def combine(
        self, distance: float, makespan: float, delivery: float, robots: float = 0.0
    ) -> float:
        """The objective value of the given term values (a lexicographic one: its first level)."""
        if self.objective.levels:
            return self.levels(distance, makespan, delivery, robots)[0]
        value = 0.0
        if self.w_robots:
            value += self.w_robots * robots
        if self.w_distance:
            value += self.w_distance * distance
        if self.w_makespan:
            value += self.w_makespan * makespan
        if self.w_delivery:
            value += self.w_delivery * delivery
        return value

    def levels(
        self, distance: float, makespan: float, delivery: float, robots: float = 0.0
    ) -> tuple[float, ...]:
        """Values of a lexicographic objective's levels, in order (``(value,)`` if weighted)."""
        if not self.objective.levels:
            return (self.combine(distance, makespan, delivery, robots),)
        terms = {"distance": distance, "makespan": makespan, "delivery": delivery}
        terms["robots"] = robots
        return tuple(terms[name] for name in self.objective.levels)

    def rank(
        self, distance: float, makespan: float, delivery: float, robots: float = 0.0
    ) -> tuple[float, ...]:
        """The key plans are compared by: the levels (or the value), then distance."""
        return (*self.levels(distance, makespan, delivery, robots), distance)

    @staticmethod
    def num_used(routes: Sequence[Sequence[int]]) -> int:
        """Robots with at least one task (the ``robots`` term)."""
        return sum(1 for route in routes if len(route))

    def value(self, routes: Sequence[Sequence[int]]) -> float:
        """Objective value of a plan (``inf`` if it uses an impossible move)."""
        return self.combine(*self.components(routes), float(self.num_used(routes)))

    def key(self, routes: Sequence[Sequence[int]]) -> tuple[float, ...]:
        """``(value, distance)``, or ``(level values..., distance)``: compare plans by this."""
        return self.rank(*self.components(routes), float(self.num_used(routes)))

    def better(self, a: tuple[float, ...], b: tuple[float, ...]) -> bool:
        """True if key ``a`` is strictly better than key ``b`` (with tolerance)."""
        for x, y in zip(a, b, strict=True):
            tol = REL_TOL * max(1.0, abs(y)) if math.isfinite(y) else 0.0
            if x < y - tol:
                return True
            if x > y + tol:
                return False
        return False

    def feasible(self, routes: Sequence[Sequence[int]]) -> bool:
        """True if every task is on a robot allowed to do it and every leg is finite."""
        for i, route in enumerate(routes):
            if route and not self.allowed[i, list(route)].all():
                return False
        return math.isfinite(self.components(routes)[0])

    def schedule(self, routes: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
        """``(pickup arrival, drop-off completion)`` in seconds, one entry per task."""
        m = self.costs.num_tasks
        arrive = np.full(m, np.nan)
        done = np.full(m, np.nan)
        c = self.costs
        for i, route in enumerate(routes):
            v = float(self.speed[i])
            t = float(self.ready[i])
            prev = -1
            for j in route:
                t += float(c.S[i, j] if prev < 0 else c.T[prev, j]) / v
                arrive[j] = t
                t += float(self.task_time[i, j])
                done[j] = t
                prev = int(j)
        return arrive, done

    def with_objective(self, objective: str | Objective | Mapping[str, float]) -> CostEvaluator:
        """The same fleet and tasks scored by another objective."""
        return CostEvaluator(
            self.costs,
            objective,
            speed=self.speed,
            ready=self.ready,
            pickup_service=self.pickup_service,
            dropoff_service=self.dropoff_service,
            allowed=self.allowed,
            demand=self.demand,
            capacity=self.capacity,
            pickup_window=self.pickup_window,
            dropoff_window=self.dropoff_window,
            shift=self.shift,
            full=self.full,
        )

    # -- the full model: routes of stops ---------------------------------------

    @cached_property
    def stop_matrix(self) -> np.ndarray:
        """``costs.D``, or (capacity 1, no ``D``) the one built from ``S``, ``T``, ``L``."""
        if self.costs.D is not None:
            return np.asarray(self.costs.D)
        from mrta.costs import capacity_one_stops

        return capacity_one_stops(self.costs)

    def stop_route(self, robot: int, stops: Sequence[int]) -> StopRouteStats:
        """Drive one route of stops as early as the windows allow and measure it.

        ``stops`` are nodes of ``costs.D``: ``j`` the pickup of task ``j``,
        ``m + j`` its drop-off. The robot leaves at :attr:`depart`, waits at a
        stop for its window's earliest time, serves it, drives on, and finally
        drives to its end (an open route: no leg). Nothing is skipped when a
        window is missed: the service simply starts late, and the lateness is
        recorded.

        A capacity-1 evaluator without ``D`` drives the one that
        :func:`mrta.costs.capacity_one_stops` builds (once).
        """
        D = self.stop_matrix
        m, n = self.costs.num_tasks, self.costs.num_robots
        v = float(self.speed[robot])
        t = float(self.depart[robot])
        prev = 2 * m + robot
        k = len(stops)
        start = np.empty(k)
        late = np.zeros(k)
        load = np.empty(k)
        dist = delivery = cur = 0.0
        for pos, node in enumerate(stops):
            node = int(node)
            j, is_pickup = (node, True) if node < m else (node - m, False)
            leg = float(D[prev, node])
            dist += leg
            t += leg / v
            window = self.pickup_window[j] if is_pickup else self.dropoff_window[j]
            t = max(t, float(window[0]))
            start[pos] = t
            late[pos] = max(0.0, t - float(window[1]))
            t += float(self.pickup_service[j] if is_pickup else self.dropoff_service[j])
            cur += float(self.demand[j]) if is_pickup else -float(self.demand[j])
            load[pos] = cur
            if not is_pickup:
                delivery += t
            prev = node
        if k:
            leg = float(D[prev, 2 * m + n + robot])
            dist += leg
            t += leg / v
        peak = float(load.max()) if k else 0.0
        return StopRouteStats(
            distance=dist,
            finish=t,
            delivery=delivery,
            start=start,
            lateness=late,
            load=load,
            overload=max(0.0, peak - float(self.capacity[robot])),
            late_return=max(0.0, t - float(self.shift[robot, 1])) if k else 0.0,
        )

    def stop_components(self, stops: Sequence[Sequence[int]]) -> tuple[float, float, float]:
        """``(total distance, makespan, total delivery time)`` of a plan of stop routes."""
        dist = mk = deliv = 0.0
        for i, route in enumerate(stops):
            st = self.stop_route(i, route)
            dist += st.distance
            deliv += st.delivery
            if len(route):
                mk = max(mk, st.finish)
        return dist, mk, deliv

    def stop_value(self, stops: Sequence[Sequence[int]]) -> float:
        """Objective value of a plan of stop routes (feasibility not checked)."""
        return self.combine(*self.stop_components(stops), float(self.num_used(stops)))

    def stop_key(self, stops: Sequence[Sequence[int]]) -> tuple[float, ...]:
        """:meth:`key` of a plan of stop routes."""
        return self.rank(*self.stop_components(stops), float(self.num_used(stops)))


@dataclass(frozen=True)
class StopRouteStats:
    """One route of stops driven as early as the windows allow (:meth:`CostEvaluator.stop_route`).

    Attributes
    ----------
    distance
        Metres, the leg to the robot's end included.
    finish
        Seconds: arrival at the end, or completion of the last stop on an
        open route.
    delivery
        Sum of the drop-off completion times, seconds.
    start
        Service start time at each stop (arrival, or the window's earliest).
    lateness
        Per stop, seconds by which service starts after the window's latest (0 if in time).
    load
        Load on board after each stop.
    overload
        Load units by which the peak load exceeds the capacity (0 if none).
    late_return
        Seconds by which the robot finishes after its shift's end (0 if in time).
    """

    distance: float
    finish: float
    delivery: float
    start: np.ndarray
    lateness: np.ndarray
    load: np.ndarray
    overload: float
    late_return: float

    @property
    def is_feasible(self) -> bool:
        """True when every window, the capacity and the shift's end are kept."""
        return (
            math.isfinite(self.distance)
            and not self.lateness.any()
            and self.overload <= 0.0
            and self.late_return <= 0.0
        )


def evaluator_for(
    problem: Problem,
    costs: CostMatrices,
    objective: str | Objective | Mapping[str, float] | None = None,
) -> CostEvaluator:
    """The :class:`CostEvaluator` of ``problem`` on ``costs`` for ``objective``."""
    full: dict[str, Any] = {}
    if not problem.is_classic:
        inf = math.inf

        def windows(name: str) -> np.ndarray:
            w = [getattr(t, name) or (0.0, inf) for t in problem.tasks]
            return np.array(w, dtype=float).reshape(-1, 2)

        full = {
            "demand": np.array([t.demand for t in problem.tasks], dtype=float),
            "capacity": np.array([r.capacity for r in problem.robots], dtype=float),
            "pickup_window": windows("pickup_window"),
            "dropoff_window": windows("dropoff_window"),
            "shift": np.array([r.shift or (0.0, inf) for r in problem.robots], dtype=float),
            "full": True,
        }
    return CostEvaluator(
        costs,
        objective,
        speed=problem.speeds(),
        ready=np.array([r.ready for r in problem.robots], dtype=float),
        pickup_service=np.array([t.pickup_service for t in problem.tasks], dtype=float),
        dropoff_service=np.array([t.dropoff_service for t in problem.tasks], dtype=float),
        allowed=problem.allowed(),
        **full,
    )
