"""The one shape every solver has, and the pieces they share.

A solver is a class with a ``name``, a frozen ``Params`` dataclass (checked in
``__post_init__``), the set of objective components it can optimise
(``objectives``) and a ``solve(costs, params, seed, budget, evaluator,
initial)`` method that sees only :class:`~mrta.costs.CostMatrices` and the
:class:`~mrta.objectives.CostEvaluator` and returns a :class:`SolverOutput`
of task indices. :func:`mrta.solve` wraps it into a
:class:`~mrta.result.Result` with a :class:`~mrta.plan.Plan`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import time
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

from mrta.costs import CostMatrices
from mrta.errors import InputError
from mrta.limits import MAX_INT64, as_float, bounded_int, int_text, short_repr
from mrta.objectives import CostEvaluator


class Budget:
    """Wall-clock budget of one solve, plus a cooperative stop request.

    Solvers call :meth:`exhausted` between iterations. The CLI's Ctrl-C handler
    calls :meth:`request_stop`, so a long solve ends cleanly with its best plan.

    Parameters
    ----------
    time_limit
        Seconds allowed from ``start``, or ``None`` for no limit.
    on_progress
        Called as ``on_progress(iteration, best_cost)`` when a solver reports.
    start
        ``time.perf_counter()`` value the limit counts from (default: now).
    reserve
        Seconds at the end of the limit kept for the work after the solve
        (writing the results): the solver sees them as already spent.
    """

    def __init__(
        self,
        time_limit: float | None = None,
        on_progress: Callable[[int, float], None] | None = None,
        *,
        start: float | None = None,
        reserve: float = 0.0,
    ) -> None:
        if time_limit is not None and (not math.isfinite(time_limit) or time_limit <= 0):
            raise InputError(f"time limit must be a positive number of seconds, got {time_limit}")
        if not (math.isfinite(reserve) and reserve >= 0):
            raise InputError(f"a budget's reserve must be >= 0 seconds, got {reserve}")
        self.time_limit = time_limit
        self.start = time.perf_counter() if start is None else start
        self.reserve = reserve
        self.stop_requested = False
        self.on_progress = on_progress

    def elapsed(self) -> float:
        """Seconds since the budget started."""
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        """Seconds left (``inf`` without a limit, 0 once stopped)."""
        if self.stop_requested:
            return 0.0
        if self.time_limit is None:
            return math.inf
        return max(0.0, self.time_limit - self.reserve - self.elapsed())

    def used_fraction(self) -> float | None:
        """Share of the solver's part of the limit used so far (``None`` without a limit)."""
        if self.time_limit is None:
            return None
        span = self.time_limit - self.reserve
        return 1.0 if span <= 0 else min(1.0, self.elapsed() / span)

    def exhausted(self) -> bool:
        """True once the time is up or a stop was requested."""
        return self.remaining() <= 0.0

    def report(self, iteration: int, best_cost: float) -> None:
        """Tell an observer (e.g. the CLI's progress bar) the best cost so far."""
        if self.on_progress is not None:
            self.on_progress(iteration, best_cost)

    def request_stop(self) -> None:
        """Ask the running solver to stop and return its best plan so far."""
        self.stop_requested = True


@dataclass
class SolverOutput:
    """What a solver returns, in task indices.

    Attributes
    ----------
    routes
        One list of task indices per robot.
    cost
        Objective value of ``routes`` (``evaluator.value``; the total
        distance for the ``distance`` objective).
    num_iterations
        Iterations (or equivalent) performed.
    history
        Best cost after each iteration.
    status
        ``"optimal"`` (proven), ``"feasible"``, ``"time_limit"`` or
        ``"interrupted"``.
    lower_bound
        A proven lower bound on the optimal objective value, if the solver has one.
    decentral
        What a decentralised solver's protocol cost (rounds, messages, bytes,
        converged, conflicts, diameter); ``None`` for the others.
    stops
        One list of stop nodes per robot (``j``: pickup of task ``j``,
        ``m + j``: its drop-off, as in :attr:`mrta.costs.CostMatrices.D`), from
        solvers of the full model; ``None``: each task's drop-off right after
        its pickup, in the order of ``routes``.
    note
        What the user should know about how the plan was found (e.g. the
        time limit ran out while the kernels compiled), or ``None``.
    """

    routes: list[list[int]]
    cost: float
    num_iterations: int = 0
    history: list[float] = field(default_factory=list)
    status: str = "feasible"
    lower_bound: float | None = None
    decentral: dict[str, Any] | None = None
    stops: list[list[int]] | None = None
    note: str | None = None


class Solver(Protocol):
    """Protocol every registered solver follows.

    A solver that sets ``full_model = True`` solves the full
    pickup-and-delivery model (loads, windows, ends, shifts: the evaluator's
    ``full`` flag, the stop matrix ``costs.D``) and returns
    :attr:`SolverOutput.stops`; :func:`mrta.solve` refuses the full model to
    every other solver, naming the field (:func:`check_model`).
    """

    name: ClassVar[str]
    Params: ClassVar[type[Any]]
    #: True for solvers whose result depends on the seed.
    is_stochastic: ClassVar[bool]
    #: Objective components the solver optimises (see :mod:`mrta.objectives`).
    objectives: ClassVar[frozenset[str]]

    def solve(
        self,
        costs: CostMatrices,
        params: Any,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator | None = None,
        initial: list[list[int]] | None = None,
    ) -> SolverOutput:  # pragma: no cover - protocol
        """Solve the problem given by ``costs`` for ``evaluator``'s objective (distance if None)."""
        ...


#: Every objective component.
ALL_OBJECTIVES = frozenset({"distance", "makespan", "delivery"})


def default_evaluator(costs: CostMatrices, evaluator: CostEvaluator | None) -> CostEvaluator:
    """``evaluator``, or the distance evaluator of ``costs`` when it is None."""
    return CostEvaluator(costs) if evaluator is None else evaluator


def check_objective(solver: Any, evaluator: CostEvaluator) -> None:
    """Raise ``InputError`` if ``solver`` cannot optimise ``evaluator``'s objective."""
    missing = sorted(evaluator.objective.components - solver.objectives)
    if missing:
        raise InputError(
            f"solver {solver.name!r} cannot optimise {', '.join(missing)}; it supports "
            f"{', '.join(sorted(solver.objectives))} (try aco, greedy, pso or aco-paper)"
        )


def check_model(solver: Any, problem: Any) -> None:
    """Raise ``InputError`` if ``problem`` uses a field of the full model that ``solver`` lacks."""
    if problem.is_classic or getattr(solver, "full_model", False):
        return
    from mrta.solvers import SOLVERS  # only on refusal: it imports every solver

    able = [name for name in SOLVERS if getattr(SOLVERS[name], "full_model", False)]
    fields = problem.full_model_fields()
    more = f" (nor {len(fields) - 1} more field(s) of the full model)" if len(fields) > 1 else ""
    use = f"; solvers of the full model: {', '.join(able)}" if able else ""
    raise InputError(f"solver {solver.name!r} does not model {fields[0]}{more}{use}")


def usable_initial(
    initial: list[list[int]] | None, evaluator: CostEvaluator
) -> list[list[int]] | None:
    """``initial`` if it is a complete plan the evaluator can score finitely, else None."""
    if initial is None:
        return None
    n, m = evaluator.costs.num_robots, evaluator.costs.num_tasks
    if len(initial) != n or sorted(j for r in initial for j in r) != list(range(m)):
        return None
    routes = [list(map(int, r)) for r in initial]
    return routes if evaluator.feasible(routes) else None


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> None:
    """Raise ``InputError`` unless ``value`` is a positive (or >= 0) finite number."""
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"parameter {name!r} must be {bound}, got {value}")


def check_fraction(name: str, value: float, *, closed: bool = False) -> None:
    """Raise ``InputError`` unless ``value`` lies in (0, 1) (or [0, 1])."""
    ok = (0 <= value <= 1) if closed else (0 < value < 1)
    if not math.isfinite(value) or not ok:
        interval = "[0, 1]" if closed else "(0, 1)"
        raise InputError(f"parameter {name!r} must lie in {interval}, got {value}")


def _field_type(params_cls: type[Any], f: dataclasses.Field[Any]) -> Any:
    hints = typing.get_type_hints(params_cls)
    return hints[f.name]


def _number_type(typ: Any) -> Any:
    """``int`` or ``float`` for a field of that type (or ``X | None``), else None."""
    if typing.get_origin(typ) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        typ = args[0] if len(args) == 1 else None
    return typ if typ in (int, float) else None


def _check_number(value: Any, typ: Any, name: str) -> Any:
    """``value`` unchanged once it is known to fit a numeric field: finite, within range.

    An integer too large for a float (400 digits in a JSON body) or for
    64-bit code is refused here, naming the parameter, before any solver
    does arithmetic on it; the range each parameter allows is its ``Params``'s
    own check.
    """
    kind = _number_type(typ)
    if kind is None or isinstance(value, bool) or not isinstance(value, numbers.Real):
        return value  # the Params class names what is wrong with other values
    where = f"parameter {name!r}"
    if kind is int and isinstance(value, numbers.Integral):
        return bounded_int(value, where, low=-MAX_INT64, high=MAX_INT64)
    x = as_float(value, where)
    if not math.isfinite(x):
        raise InputError(f"{where} must be finite, got {x}")
    if kind is int and x == int(x):
        bounded_int(x, where, low=-MAX_INT64, high=MAX_INT64)
    return value


def _convert(text: str, typ: Any, name: str) -> Any:
    origin = typing.get_origin(typ)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        if text.lower() in ("none", "null"):
            return None
        typ = args[0]
    try:
        if typ is bool:
            low = text.lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError
        if typ is int:  # ASCII digits only: int() also reads '١٢' as 12
            return int_text(text.strip(), f"parameter {name!r}", low=-MAX_INT64)
        if typ is float:
            if not text.isascii():  # float() also reads '١٫٢' and '١٢'
                raise ValueError(text)
            return float(text)
        if typ is str:
            return text
    except ValueError:
        pass
    else:
        raise InputError(f"parameter {name!r} has unsupported type {typ}")
    tname = getattr(typ, "__name__", str(typ))
    raise InputError(f"parameter {name!r}: {short_repr(text)} is not a valid {tname}")


def param_names(params_cls: type[Any]) -> list[str]:
    """Names of a solver's parameters."""
    return [f.name for f in dataclasses.fields(params_cls)]


def describe_params(params_cls: type[Any]) -> str:
    """``name=default`` for every parameter, comma-separated."""
    defaults = params_cls()
    names = param_names(params_cls)
    if not names:
        return "none (this solver takes no parameters)"
    return ", ".join(f"{n}={getattr(defaults, n)!r}" for n in names)


def make_params(params_cls: type[Any], overrides: Mapping[str, Any] | None = None) -> Any:
    """Build a ``Params`` instance, converting string values by field type.

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones) or a bad value.
    """
    overrides = dict(overrides or {})
    fields = {f.name: f for f in dataclasses.fields(params_cls)}
    kwargs = {}
    for key, value in overrides.items():
        if key not in fields:
            raise InputError(
                f"unknown parameter {short_repr(key)}; "
                f"valid parameters: {describe_params(params_cls)}"
            )
        typ = _field_type(params_cls, fields[key])
        try:
            if isinstance(value, str):
                value = _convert(value, typ, key)
            value = _check_number(value, typ, key)
        except InputError as exc:
            raise InputError(f"{exc}; valid parameters: {describe_params(params_cls)}") from None
        kwargs[key] = value
    try:
        return params_cls(**kwargs)
    except InputError as exc:
        raise InputError(f"{exc}; valid parameters: {describe_params(params_cls)}") from None
    except TypeError as exc:
        raise InputError(f"bad parameters: {exc}") from None
