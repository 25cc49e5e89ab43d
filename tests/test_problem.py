"""Tests of the problem model and the instance format."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from mrta.errors import InputError, MrtaWarning
from mrta.problem import (
    Problem,
    Robot,
    Task,
    problem_from_dict,
    problem_to_dict,
    read_instance,
    write_instance,
)

# bad file -> words the one-line error must contain
BAD_FILES = {
    "malformed_json.json": ["not valid JSON", "line"],
    "not_utf8.json": ["not UTF-8"],
    "top_level_not_object.json": ["JSON object"],
    "missing_robots.json": ["missing field 'robots'"],
    "missing_tasks.json": ["missing field 'tasks'"],
    "no_robots.json": ["no robots"],
    "robots_not_list.json": ["'robots' must be a list"],
    "robot_missing_id.json": ["robots[0]", "'id'"],
    "robot_id_not_string.json": ["robots[0]", "'id'"],
    "robot_missing_start.json": ["robot 'r0'", "'start'"],
    "start_3d.json": ["robot 'r0'", "start", "2 coordinates"],
    "start_not_list.json": ["robot 'r0'", "start", "point"],
    "start_coordinate_not_number.json": ["robot 'r0'", "start", "not a number"],
    "start_coordinate_bool.json": ["robot 'r0'", "start", "not a number"],
    "speed_zero.json": ["robot 'r0'", "speed", "positive"],
    "speed_negative.json": ["robot 'r0'", "speed", "positive"],
    "speed_not_number.json": ["robot 'r0'", "speed", "number"],
    "duplicate_robot_id.json": ["duplicate robot id 'r0'"],
    "duplicate_task_id.json": ["duplicate task id 't0'"],
    "pickup_nan.json": ["task 't0'", "pickup", "finite"],
    "dropoff_infinite.json": ["task 't0'", "dropoff", "finite"],
    "task_missing_dropoff.json": ["task 't0'", "'dropoff'"],
    "pickup_1d.json": ["task 't0'", "pickup", "2 coordinates"],
    "task_not_object.json": ["tasks[0]", "object"],
    "name_not_string.json": ["'name'", "string"],
    "duplicate_key.json": ["key 'start' appears twice"],
    "coordinate_1e200.json": ["task 't0'", "pickup", "beyond the largest coordinate"],
    "coordinate_huge_int.json": ["tasks[0].pickup[0]", "too large for a float"],
    "speed_huge_int.json": ["robots[2].speed", "too large for a float"],
    "speed_denormal.json": ["robot 'r0'", "speed", "positive"],
    "ready_too_large.json": ["robot 'r0'", "ready", "at most"],
    "nested_deep.json": ["nested more than 32 levels"],
    "task_id_surrogate.json": ["tasks[0]: 'id'", "valid Unicode", "'t\\ud800'"],
    "robot_id_surrogate.json": ["robots[0]: 'id'", "valid Unicode", "'\\udfff'"],
    "name_surrogate.json": ["instance 'name'", "lone surrogate at character 5"],
    "skill_surrogate.json": ["robot 'r0': skill", "valid Unicode"],
    "robot_id_too_long.json": ["robots[0]: 'id'", "300 characters long, more than 256"],
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_instance_file_names_the_defect(data_dir: Path, name: str) -> None:
    """Each broken instance file raises one InputError naming item and field."""
    with pytest.raises(InputError) as info:
        read_instance(data_dir / "bad" / name)
    message = str(info.value)
    assert "\n" not in message
    for words in BAD_FILES[name]:
        assert words in message


def test_every_bad_file_is_covered(data_dir: Path) -> None:
    """No file in tests/data/bad is left without an expectation (or vice versa)."""
    on_disk = {p.name for p in (data_dir / "bad").glob("*.json")}
    assert on_disk == set(BAD_FILES)


def test_missing_file_is_input_error(tmp_path: Path) -> None:
    """A file that does not exist gives an InputError naming it."""
    with pytest.raises(InputError, match=r"cannot read instance .*nope.json"):
        read_instance(tmp_path / "nope.json")


def test_round_trip(tmp_path: Path, paper5: Problem) -> None:
    """Writing and reading an instance gives the same problem."""
    write_instance(paper5, tmp_path / "p.json")
    assert read_instance(tmp_path / "p.json") == paper5
    assert problem_from_dict(json.loads(json.dumps(problem_to_dict(paper5)))) == paper5


def test_defaults_and_accessors(paper5: Problem) -> None:
    """Speed defaults to 0.22 m/s; arrays have the documented shapes."""
    assert paper5.robots[1].speed == 0.22
    assert paper5.robots[2].speed == 0.3
    assert paper5.starts().shape == (3, 2)
    assert paper5.pickups().shape == (5, 2)
    assert paper5.task_index("t3") == 3
    assert paper5.robot_index("r2") == 2


def test_zero_tasks_is_valid(data_dir: Path) -> None:
    """An instance without tasks loads."""
    p = read_instance(data_dir / "good" / "no_tasks.json")
    assert p.num_tasks == 0
    assert p.pickups().shape == (0, 2)


def test_unknown_keys_warn_but_load() -> None:
    """Unknown keys are ignored with an MrtaWarning that names them."""
    data = {"robots": [{"id": "r0", "start": [0, 0], "colour": "red"}], "tasks": [], "extra": 1}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = problem_from_dict(data)
    messages = [str(w.message) for w in caught if issubclass(w.category, MrtaWarning)]
    assert any("'extra'" in m for m in messages)
    assert any("robot 'r0'" in m and "'colour'" in m for m in messages)
    assert p.num_robots == 1


def test_problem_is_immutable(paper5: Problem) -> None:
    """Problems, robots and tasks cannot be modified."""
    with pytest.raises(AttributeError):
        paper5.name = "x"  # type: ignore[misc]
    with pytest.raises(AttributeError):
        paper5.robots[0].speed = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: Robot("r0", (0.0, math.nan)), "not a finite point"),
        (lambda: Robot("", (0.0, 0.0)), "non-empty string"),
        (lambda: Robot("r0", (0.0, 0.0), speed=math.inf), "positive and finite"),
        (lambda: Task("t0", (0.0, 0.0), (1.0,)), "2 coordinates"),  # type: ignore[arg-type]
        (lambda: Problem((), ()), "no robots"),
        (lambda: Problem((Robot("a", (0, 0)), Robot("a", (1, 1))), ()), "duplicate robot id"),
    ],
)
def test_api_validation(make: object, words: str) -> None:
    """Building bad objects directly raises the same InputErrors."""
    with pytest.raises(InputError, match=words):
        make()  # type: ignore[operator]


def test_numpy_points_accepted() -> None:
    """Points given as numpy arrays are stored as plain float tuples."""
    r = Robot("r0", np.array([1, 2]))  # type: ignore[arg-type]
    assert r.start == (1.0, 2.0)
    assert isinstance(r.start[0], float)


def test_deeply_nested_json_is_input_error(tmp_path: Path) -> None:
    """JSON nested beyond the parser's recursion limit is a clear error, not a crash."""
    f = tmp_path / "deep.json"
    f.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match="nested too deeply"):
        read_instance(f)
