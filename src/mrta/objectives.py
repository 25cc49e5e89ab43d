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

The value of a plan is ``w_distance * distance + w_makespan * makespan +
w_delivery * delivery``; two plans of equal value are ranked by total
distance (so no plan drives more than it must for the same finish).
:class:`CostEvaluator` computes all of it in one place, in the manner of
PyVRP's ``CostEvaluator``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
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

#: Relative tolerance under which two objective values count as equal.
REL_TOL = 1e-9


@dataclass(frozen=True)
class Objective:
    """A weighted sum of ``distance``, ``makespan`` and ``delivery``.

    Parameters
    ----------
    weights
        Non-negative weight per component; components left out weigh 0. At
        least one weight must be positive. A single component always weighs 1
        (scaling it changes no ranking of plans).

    Examples
    --------
    >>> Objective({"makespan": 1.0}).name
    'makespan'
    >>> parse_objective("distance=1,makespan=0.5").weights
    {'distance': 1.0, 'makespan': 0.5}
    """

    weights: Mapping[str, float] = field(default_factory=lambda: {"distance": 1.0})

    def __post_init__(self) -> None:
        if not isinstance(self.weights, Mapping):
            raise InputError("objective weights must map component names to numbers")
        clean: dict[str, float] = {}
        for key in COMPONENTS:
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
        unknown = sorted(set(self.weights) - set(COMPONENTS))
        if unknown:
            raise InputError(
                f"unknown objective {short_repr(unknown[0])}; choose from {', '.join(COMPONENTS)} "
                "or weights such as distance=1,makespan=0.5"
            )
        if not clean:
            raise InputError("objective: at least one weight must be positive")
        if len(clean) == 1:  # one component: its weight does not change which plan is best
            clean = {key: 1.0 for key in clean}
        object.__setattr__(self, "weights", clean)

    @property
    def name(self) -> str:
        """``"distance"``, ``"makespan"``, ``"delivery"`` or ``"distance=1,makespan=0.5"``."""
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

    def to_dict(self, value: float | None = None) -> dict[str, Any]:
        """``{"name", "weights", "value"}`` as written in plan JSON."""
        out: dict[str, Any] = {"name": self.name, "weights": dict(self.weights)}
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
        raise InputError("objective is empty; choose from " + ", ".join(COMPONENTS))
    if "=" not in text and "," not in text:
        return Objective({text: 1.0})
    weights: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(
                f"objective {short_repr(spec)}: write weights as name=number, "
                f"got {short_repr(part)}"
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
    ) -> None:
        n, m = costs.num_robots, costs.num_tasks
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
        ):
            if a.shape != shape:
                raise InputError(f"evaluator: {name} must have shape {shape}, got {a.shape}")
        if not (np.isfinite(self.speed).all() and (self.speed > 0).all()):
            raise InputError("evaluator: speeds must be positive and finite")
        self.restricted = not bool(self.allowed.all())
        self.w_distance = self.objective.weight("distance")
        self.w_makespan = self.objective.weight("makespan")
        self.w_delivery = self.objective.weight("delivery")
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

    def combine(self, distance: float, makespan: float, delivery: float) -> float:
        """The objective value of the given component values."""
        value = 0.0
        if self.w_distance:
            value += self.w_distance * distance
        if self.w_makespan:
            value += self.w_makespan * makespan
        if self.w_delivery:
            value += self.w_delivery * delivery
        return value

    def value(self, routes: Sequence[Sequence[int]]) -> float:
        """Objective value of a plan (``inf`` if it uses an impossible move)."""
        return self.combine(*self.components(routes))

    def key(self, routes: Sequence[Sequence[int]]) -> tuple[float, float]:
        """``(value, distance)``: compare plans by this, lexicographically."""
        d, mk, s = self.components(routes)
        return self.combine(d, mk, s), d

    def better(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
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
        )


def evaluator_for(
    problem: Problem,
    costs: CostMatrices,
    objective: str | Objective | Mapping[str, float] | None = None,
) -> CostEvaluator:
    """The :class:`CostEvaluator` of ``problem`` on ``costs`` for ``objective``."""
    return CostEvaluator(
        costs,
        objective,
        speed=problem.speeds(),
        ready=np.array([r.ready for r in problem.robots], dtype=float),
        pickup_service=np.array([t.pickup_service for t in problem.tasks], dtype=float),
        dropoff_service=np.array([t.dropoff_service for t in problem.tasks], dtype=float),
        allowed=problem.allowed(),
    )
