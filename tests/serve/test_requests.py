"""Request parsing: strict JSON, size caps, and the library's own checks as 400/413/422."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from typing import Any

import pytest

from mrta.errors import InputError, MrtaWarning
from mrta.limits import check_nesting
from mrta.objectives import parse_objective
from mrta.problem import problem_from_dict
from mrta.serve.config import ServeConfig
from mrta.serve.errors import RequestError, too_large
from mrta.serve.requests import (
    SOLVE_FIELDS,
    check_fields,
    check_instance_size,
    collect_warnings,
    json_object,
    library_errors,
    non_finite,
    parse_json,
    parse_map_name,
    parse_problem,
    parse_solve_request,
    parse_time_limit,
)
from mrta.solvers import DEFAULT_SOLVER, get_solver

CONFIG = ServeConfig(max_tasks=3, max_robots=2, max_time_limit=10.0)
MAPS = ("default", "aisle")
SMALL = {
    "robots": [{"id": "r0", "start": [0.0, 0.0]}],
    "tasks": [{"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0]}],
}


def refusal(status: int, fn: Any, *args: Any) -> str:
    """The one-line detail of the RequestError with ``status`` that ``fn(*args)`` raises."""
    with pytest.raises(RequestError) as info:
        fn(*args)
    assert info.value.status == status, info.value.detail
    assert "\n" not in info.value.detail
    return info.value.detail


def instance(num_tasks: int = 1, num_robots: int = 1) -> dict[str, Any]:
    """Instance JSON with ``num_robots`` robots and ``num_tasks`` tasks on a line."""
    return {
        "robots": [{"id": f"r{i}", "start": [float(i), 0.0]} for i in range(num_robots)],
        "tasks": [
            {"id": f"t{j}", "pickup": [float(j), 1.0], "dropoff": [float(j), 2.0]}
            for j in range(num_tasks)
        ],
    }


# --- parse_json ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text", ['{"a": [1, 2.5, null, true], "b": {"c": "d"}}', '"caf\u00e9"', "[]", "12345678901234"]
)
def test_strict_json_reads_as_json_loads(text: str) -> None:
    """Strict JSON decodes to what json.loads gives."""
    assert parse_json(text.encode(), 1000) == json.loads(text)


@pytest.mark.parametrize(
    ("body", "words"),
    [
        (b"{not json", ["not valid JSON", "line 1"]),
        (b"", ["empty"]),
        (b" \n\t", ["empty"]),
        (b"\xff\xfe", ["UTF-8"]),
        (b'{"instance": {}, "seed": NaN}', ["NaN"]),
        (b'{"a": [-Infinity]}', ["-Infinity"]),
        (b'{"instance": {}, "instance": {}}', ["'instance' appears twice"]),
        (b'{"a": [{"b": 1, "b": 1}]}', ["'b' appears twice"]),
        (b"[" * 100_000, ["nested too deeply"]),
    ],
)
def test_malformed_bodies_are_400(body: bytes, words: list[str]) -> None:
    """Bodies that are not strict JSON are 400 with a one-line reason."""
    detail = refusal(400, parse_json, body, 200_000)
    assert all(w in detail for w in words), detail


def test_a_syntax_error_names_its_line_and_column() -> None:
    """The place of a syntax error is the one json.loads finds."""
    text = '{\n  "robots": [],\n  "tasks": [1,, 2]\n}'
    with pytest.raises(json.JSONDecodeError) as reference:
        json.loads(text)
    detail = refusal(400, parse_json, text.encode(), 1000)
    assert f"line {reference.value.lineno} column {reference.value.colno}" in detail


def test_the_byte_cap_is_inclusive() -> None:
    """A body of exactly ``limit`` bytes is read; one byte more is 413 naming both sizes."""
    body = json.dumps({"pad": "x" * 50}).encode()
    assert parse_json(body, len(body)) == {"pad": "x" * 50}
    detail = refusal(413, parse_json, body + b" ", len(body))
    assert f"{len(body) + 1} bytes" in detail and f"{len(body)} bytes" in detail


@pytest.mark.parametrize(
    ("data", "kind"),
    [
        (None, "null"),
        (True, "a boolean"),
        (3, "a number"),
        (2.5, "a number"),
        ("x", "a string"),
        ([1, 2], "an array"),
    ],
)
def test_a_body_that_is_not_an_object_is_400(data: Any, kind: str) -> None:
    """json_object names the JSON type it got instead of an object."""
    assert refusal(400, json_object, data, "a task") == f"a task must be a JSON object, got {kind}"


def test_an_object_passes_as_it_is() -> None:
    """json_object returns the very object it was given."""
    body = {"instance": {}}
    assert json_object(body) is body


# --- non_finite, check_fields, library_errors, collect_warnings ------------------------


@pytest.mark.parametrize(
    ("data", "where"),
    [
        ({"a": [1.0, {"b": math.inf}]}, "a.1.b"),
        ([0.5, -math.inf], "1"),
        (math.nan, "value"),
        ({"routes": {"r0": (1.0, math.nan)}, "cost": math.inf}, "routes.r0.1"),
    ],
)
def test_non_finite_finds_the_first_and_its_path(data: Any, where: str) -> None:
    """The first inf or nan in document order, with its dotted path."""
    found = non_finite(data)
    assert found is not None and found[0] == where and not math.isfinite(found[1])


@pytest.mark.parametrize("data", [{"a": [1.0, 2, "inf", None]}, 10**400, [], "nan", {"x": True}])
def test_non_finite_passes_what_json_holds(data: Any) -> None:
    """Finite floats, ints of any size, strings and null are fine."""
    assert non_finite(data) is None


def test_check_fields_names_the_first_unknown_field() -> None:
    """The first field not allowed is named, with what is allowed; allowed ones pass."""
    check_fields({"seed": 1, "map": None}, SOLVE_FIELDS, "request")
    detail = refusal(422, check_fields, {"seed": 1, "sed": 2, "zz": 3}, ("seed",), "request")
    assert detail == "request: unknown field 'sed'; expected some of seed"


@pytest.mark.parametrize(
    "error", [InputError("robot 'r0': speed must be positive"), ValueError("bad value")]
)
def test_library_refusals_become_422(error: Exception) -> None:
    """InputError and ValueError turn into 422 with the library's message, word for word."""

    def fail() -> None:
        with library_errors():
            raise error

    assert refusal(422, fail) == str(error)


def test_library_errors_keeps_request_errors_and_bugs() -> None:
    """A RequestError goes through as it is; an unexpected error is not disguised as a 422."""
    original = too_large("too big")
    with pytest.raises(RequestError) as info, library_errors():
        raise original
    assert info.value is original
    with pytest.raises(TypeError), library_errors():
        raise TypeError("a bug")


def test_collect_warnings_returns_the_mrta_warnings() -> None:
    """The value and the texts of every MrtaWarning, repeats included; no other warning."""

    def noisy() -> int:
        for _ in range(2):
            warnings.warn("task 't0': ignoring unknown key(s) 'x'", MrtaWarning, stacklevel=1)
        warnings.warn("something else", UserWarning, stacklevel=1)
        return 7

    value, notes = collect_warnings(noisy)
    assert value == 7 and notes == ["task 't0': ignoring unknown key(s) 'x'"] * 2


# --- instances, time limits and maps ---------------------------------------------------


@pytest.mark.parametrize(
    ("num_tasks", "num_robots", "words"),
    [(4, 1, ["4 tasks", "at most 3", "--max-tasks"]), (1, 3, ["3 robots", "at most 2"])],
)
def test_an_instance_over_a_cap_is_413(num_tasks: int, num_robots: int, words: list[str]) -> None:
    """One task or robot over the server's cap is 413 naming the count, the cap and its flag."""
    data = instance(num_tasks, num_robots)
    detail = refusal(413, check_instance_size, data, CONFIG)
    assert all(w in detail for w in words), detail
    check_instance_size(instance(3, 2), CONFIG)  # at the caps


def test_the_caps_come_before_the_library_checks() -> None:
    """Too many tasks is 413 even when the tasks are garbage; other shapes go to the library."""
    refusal(413, parse_problem, {"robots": [], "tasks": ["x"] * 4}, CONFIG)
    check_instance_size(["not", "an", "object"], CONFIG)
    check_instance_size({"tasks": "many"}, CONFIG)
    refusal(422, parse_problem, {"robots": [], "tasks": "many"}, CONFIG)


def test_parse_problem_is_the_library_reading() -> None:
    """The problem and the warnings are what problem_from_dict gives."""
    data = {**SMALL, "robots": [{"id": "r0", "start": [0.0, 0.0], "colour": "red"}]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MrtaWarning)
        expected = problem_from_dict(data)
    problem, notes = parse_problem(data, CONFIG)
    assert problem == expected
    assert notes == ["robot 'r0': ignoring unknown key(s) 'colour'"]
    assert parse_problem(SMALL, CONFIG)[1] == []


@pytest.mark.parametrize(
    "data",
    [
        {"robots": [{"id": "r0", "start": [0.0, 0.0], "speed": 0}], "tasks": []},
        {"robots": [{"id": "r0"}], "tasks": []},
        {**SMALL, "tasks": [{"id": "t0", "pickup": [1.0, 2**1100], "dropoff": [0, 0]}]},
    ],
    ids=["speed", "no-start", "huge-int"],
)
def test_an_invalid_instance_is_422_in_the_library_words(data: dict[str, Any]) -> None:
    """422 whose detail is the library's own message for the same instance."""
    detail = refusal(422, parse_problem, data, CONFIG)
    with pytest.raises(InputError) as reference:
        check_nesting(data, "instance")
        problem_from_dict(data)
    assert detail == str(reference.value)


def test_a_deep_instance_is_422() -> None:
    """An instance nested too deeply is refused before the library walks it."""
    deep: Any = SMALL
    for _ in range(40):
        deep = {"x": deep}
    assert "nested more than" in refusal(422, parse_problem, deep, CONFIG)


@pytest.mark.parametrize(("value", "expected"), [(None, 10.0), (3, 3.0), (0.25, 0.25), (10, 10.0)])
def test_time_limit_within_the_cap(value: Any, expected: float) -> None:
    """A limit up to the cap is kept (as a float); none is the cap."""
    limit = parse_time_limit(value, CONFIG)
    assert limit == expected and type(limit) is float


@pytest.mark.parametrize(
    ("value", "words"),
    [
        (True, "must be a number"),
        ("1", "must be a number"),
        ([1], "must be a number"),
        (0, "positive"),
        (-2.0, "positive"),
        (math.nan, "positive"),
        (math.inf, "positive"),
        (10.001, "exceeds this server's limit of 10 s (--max-time-limit)"),
    ],
)
def test_a_bad_time_limit_is_422(value: Any, words: str) -> None:
    """A time limit that is not a positive number within the cap is refused, naming it."""
    detail = refusal(422, parse_time_limit, value, CONFIG)
    assert "time_limit" in detail and words in detail


def test_maps_by_name_only() -> None:
    """A map is named as the server offers it; paths and other types are refused."""
    assert parse_map_name(None, MAPS) is None
    assert parse_map_name("aisle", MAPS) == "aisle"
    for value in ("maps/aisle.yaml", "Default", ["default"], 3):
        detail = refusal(422, parse_map_name, value, MAPS)
        assert detail == f"unknown map {value!r}; this server offers: default, aisle"


# --- parse_solve_request ---------------------------------------------------------------


def test_a_bare_request_gets_the_defaults() -> None:
    """Only an instance: the default solver with its default params, seed 0, the time cap."""
    req = parse_solve_request({"instance": SMALL}, CONFIG, MAPS)
    defaults = dataclasses.asdict(get_solver(DEFAULT_SOLVER).Params())
    assert (req.solver, req.seed, req.time_limit, req.map) == (DEFAULT_SOLVER, 0, 10.0, None)
    assert req.params == defaults and req.objective == parse_objective("distance")
    assert req.problem == problem_from_dict(SMALL) and req.warnings == ()


def test_a_full_request_keeps_every_option() -> None:
    """Every option given is in the parsed request; unnamed params keep their defaults."""
    body = {
        "instance": SMALL,
        "solver": "pso",
        "objective": {"distance": 1, "makespan": 0.5},
        "time_limit": 2,
        "seed": 9,
        "map": "aisle",
        "params": {"particles": 7},
    }
    req = parse_solve_request(body, CONFIG, MAPS)
    defaults = dataclasses.asdict(get_solver("pso").Params())
    assert (req.solver, req.seed, req.time_limit, req.map) == ("pso", 9, 2.0, "aisle")
    assert req.params == {**defaults, "particles": 7}
    assert req.objective == parse_objective("distance=1,makespan=0.5")


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"solver": "simplex"}, ["unknown solver 'simplex'", "aco"]),
        ({"solver": 3}, ["solver must be a string"]),
        ({"seed": -1}, ["seed must be an integer >= 0"]),
        ({"seed": "7"}, ["seed must be an integer"]),
        ({"time_limit": "fast"}, ["time_limit must be a number"]),
        ({"map": "/etc/passwd"}, ["unknown map '/etc/passwd'", "default"]),
        ({"params": {"ants": "many"}}, ["'ants'", "not a valid int"]),
        ({"params": {"colony": 3}}, ["unknown parameter 'colony'"]),
        ({"params": [1]}, ["params must be an object", "an array"]),
        ({"time_limt": 1}, ["unknown field 'time_limt'"]),
        ({"objective": "fun"}, ["unknown objective 'fun'"]),
        ({"objective": 3}, ["objective must be a name or weights"]),
        ({"objective": {"makespan": -1}}, ["weight of 'makespan' must be >= 0"]),
        (
            {"objective": "makespan", "solver": "milp", "params": {"enumerate_max_tasks": 40}},
            ["enumerate_max_tasks", "in [0, 16]"],
        ),
    ],
)
def test_invalid_options_are_422(change: dict[str, Any], words: list[str]) -> None:
    """Options of the wrong type or value are 422 naming the field."""
    detail = refusal(422, parse_solve_request, {"instance": SMALL, **change}, CONFIG, MAPS)
    assert all(w in detail for w in words), detail


def test_missing_instance_or_not_an_object() -> None:
    """No instance is 422 naming the field; a body that is not an object is 400."""
    assert "missing field 'instance'" in refusal(
        422, parse_solve_request, {"solver": "aco"}, CONFIG, MAPS
    )
    refusal(400, parse_solve_request, [SMALL], CONFIG, MAPS)
