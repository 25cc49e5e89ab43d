"""Request bodies -> library objects, with the library's own validation and messages.

Nothing here knows HTTP beyond the status each refusal maps to
(:mod:`mrta.serve.errors`): malformed JSON is a 400, a body or instance over the
server's caps a 413, and anything the library refuses (an
:class:`~mrta.errors.InputError` naming the field) a 422.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import MrtaError, MrtaWarning
from mrta.generate import check_seed
from mrta.io import no_duplicate_keys
from mrta.limits import as_float, check_nesting, int_text, short_repr
from mrta.objectives import CostEvaluator, Objective, parse_objective
from mrta.problem import Problem, problem_from_dict
from mrta.serve.config import ServeConfig
from mrta.serve.errors import RequestError, bad_request, invalid, too_large
from mrta.solvers import DEFAULT_SOLVER, SOLVERS, get_solver, make_params
from mrta.solvers.base import check_objective

T = TypeVar("T")

#: Cost matrices of one robot and no task, to check a solver against an objective early.
_NO_COSTS = CostMatrices(np.zeros((1, 0)), np.zeros((0, 0)), np.zeros(0))

#: Fields of a ``POST /solve`` or ``POST /jobs`` body.
SOLVE_FIELDS = ("instance", "solver", "objective", "time_limit", "seed", "map", "params")


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON (numbers must be finite)")


def parse_json(body: bytes, limit: int) -> Any:
    """Decode a request body as strict JSON.

    Raises
    ------
    RequestError
        413 if ``body`` is longer than ``limit`` bytes; 400 if it is not UTF-8
        JSON, holds ``NaN``/``Infinity`` or repeats a key in one object.
    """
    if len(body) > limit:
        raise too_large(f"request body of {len(body)} bytes exceeds this server's {limit} bytes")
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError:
        raise bad_request("request body is not UTF-8 text") from None
    if not text.strip():
        raise bad_request("request body is empty; expected a JSON object")
    try:
        return json.loads(
            text, object_pairs_hook=no_duplicate_keys, parse_constant=_reject_constant
        )
    except RecursionError:
        raise bad_request("request body is nested too deeply to be read") from None
    except json.JSONDecodeError as exc:
        raise bad_request(
            f"request body is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except ValueError as exc:  # a duplicate key (InputError) or NaN / Infinity
        raise bad_request(f"request body: {exc}") from None


def json_object(data: Any, what: str = "request body") -> dict[str, Any]:
    """``data`` if it is a JSON object, else a 400."""
    if not isinstance(data, dict):
        raise bad_request(f"{what} must be a JSON object, got {_json_type(data)}")
    return data


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    return "an object"


def non_finite(data: Any, path: str = "") -> tuple[str, float] | None:
    """The first number in JSON-able ``data`` that JSON cannot hold (inf, nan), with its path."""
    if isinstance(data, float) and not math.isfinite(data):
        return path or "value", data
    if isinstance(data, dict):
        items: Any = data.items()
    elif isinstance(data, (list, tuple)):
        items = enumerate(data)
    else:
        return None
    for key, value in items:
        found = non_finite(value, f"{path}.{key}" if path else str(key))
        if found is not None:
            return found
    return None


def check_fields(data: Mapping[str, Any], allowed: tuple[str, ...], what: str) -> None:
    """422 naming the first field of ``data`` that is not in ``allowed``.

    Request options are checked strictly: a misspelt ``time_limt`` silently
    ignored would change what the caller gets without saying so.
    """
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise invalid(
            f"{what}: unknown field {short_repr(unknown[0])}; expected some of {', '.join(allowed)}"
        )


@contextmanager
def library_errors() -> Iterator[None]:
    """Turn the library's refusals (InputError, other MrtaErrors) into 422s."""
    try:
        yield
    except RequestError:
        raise
    except (MrtaError, ValueError) as exc:
        raise invalid(str(exc)) from None


def collect_warnings(fn: Callable[[], T]) -> tuple[T, list[str]]:
    """Run ``fn`` and return its value with the texts of the MrtaWarnings it raised.

    The library warns (and goes on) about legal but suspicious input, such as
    an unknown key in an instance; the service passes these texts back to the
    caller instead of printing them. ``catch_warnings`` is process-wide: this
    runs in the event loop's thread, where no two requests interleave, and the
    solver threads warn about nothing.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MrtaWarning)
        value = fn()
    return value, [str(w.message) for w in caught if issubclass(w.category, MrtaWarning)]


def check_instance_size(data: Any, config: ServeConfig) -> None:
    """413 if instance JSON has more robots or tasks than the server accepts."""
    if not isinstance(data, Mapping):
        return  # problem_from_dict names the error
    for key, cap, flag in (
        ("tasks", config.max_tasks, "--max-tasks"),
        ("robots", config.max_robots, "--max-robots"),
    ):
        items = data.get(key)
        if isinstance(items, list) and len(items) > cap:
            raise too_large(
                f"instance has {len(items)} {key}; this server accepts at most {cap} ({flag})"
            )


def parse_problem(data: Any, config: ServeConfig) -> tuple[Problem, list[str]]:
    """Instance JSON -> :class:`~mrta.problem.Problem` (413 if too large, 422 if invalid)."""
    check_instance_size(data, config)
    with library_errors():
        check_nesting(data, "instance")  # as for instance files: depth, integers too large
        return collect_warnings(lambda: problem_from_dict(data))


def seconds_option(value: Any, name: str, config: ServeConfig) -> float:
    """A positive number of seconds within ``--max-time-limit`` (``time_limit``,
    ``replan_budget``), else a 422 naming ``name``.

    Range and finiteness are checked before the number is used, with the
    library's own conversion (:func:`mrta.limits.as_float`): an integer of
    400 digits is refused naming ``name``, never an ``OverflowError``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise invalid(f"{name} must be a number of seconds, got {short_repr(value)}")
    with library_errors():
        x = as_float(value, name)
    if not math.isfinite(x) or x <= 0:
        raise invalid(f"{name} must be a positive number of seconds, got {x}")
    if x > config.max_time_limit:
        raise invalid(
            f"{name} {x:g} s exceeds this server's limit of "
            f"{config.max_time_limit:g} s (--max-time-limit)"
        )
    return x


def parse_time_limit(value: Any, config: ServeConfig) -> float:
    """The time limit of a solve: the request's, within the server's cap (the cap if none)."""
    if value is None:
        return config.max_time_limit
    return seconds_option(value, "time_limit", config)


def query_int(params: Mapping[str, str], key: str, default: int) -> int:
    """Query parameter ``key`` as an integer >= 0 in ASCII digits (``default`` if absent).

    ``?tasks=²`` and ``?tasks=١٢`` are refused (``str.isdigit`` takes both),
    and so are more than :data:`mrta.limits.MAX_INT_DIGITS` digits: a 422
    naming the parameter.
    """
    text = params.get(key)
    if text is None:
        return default
    with library_errors():
        return int_text(text, key)


def parse_map_name(value: Any, names: tuple[str, ...]) -> str | None:
    """A map the server offers, by name; never a path."""
    if value is None:
        return None
    if not isinstance(value, str) or value not in names:
        raise invalid(f"unknown map {short_repr(value)}; this server offers: {', '.join(names)}")
    return value


@dataclass(frozen=True)
class SolveRequest:
    """A parsed ``POST /solve`` or ``POST /jobs`` body.

    Attributes
    ----------
    problem
        The instance.
    solver, seed, params
        As for :func:`mrta.solve`; ``params`` already checked by the solver's
        ``Params``.
    time_limit
        Seconds, within the server's cap.
    objective
        What to minimise.
    map
        Name of a server map to plan on (geodesic distances), or ``None``
        (Euclidean).
    warnings
        What the library warned about while reading the instance.
    """

    problem: Problem
    solver: str
    seed: int
    time_limit: float
    params: dict[str, Any]
    objective: Objective
    map: str | None
    warnings: tuple[str, ...]


def parse_solve_request(data: Any, config: ServeConfig, map_names: tuple[str, ...]) -> SolveRequest:
    """Check a solve body: ``{"instance": {...}, "solver", "objective", "time_limit", ...}``.

    Raises
    ------
    RequestError
        400, 413 or 422 naming what is wrong.
    """
    body = json_object(data)
    check_fields(body, SOLVE_FIELDS, "request")
    if "instance" not in body:
        raise invalid("request: missing field 'instance' (the instance JSON, as in files)")
    solver = body.get("solver", DEFAULT_SOLVER)
    if not isinstance(solver, str):
        raise invalid(f"solver must be a string naming one of {', '.join(SOLVERS)}")
    raw_params = body.get("params", {})
    if not isinstance(raw_params, dict):
        raise invalid(f"params must be an object of NAME: VALUE, got {_json_type(raw_params)}")
    with library_errors():
        impl = get_solver(solver)
        prm = make_params(impl.Params, raw_params)
        seed = check_seed(body.get("seed", 0))
        objective = parse_objective(body.get("objective"))
        missing = sorted(objective.components - impl.objectives)
        if missing:  # found before a job is queued; mrta.solve would refuse it the same way
            check_objective(impl, CostEvaluator(_NO_COSTS, objective))
    time_limit = parse_time_limit(body.get("time_limit"), config)
    map_name = parse_map_name(body.get("map"), map_names)
    problem, notes = parse_problem(body["instance"], config)
    return SolveRequest(
        problem=problem,
        solver=solver,
        seed=seed,
        time_limit=time_limit,
        params={k: getattr(prm, k) for k in prm.__dataclass_fields__},
        objective=objective,
        map=map_name,
        warnings=tuple(notes),
    )
