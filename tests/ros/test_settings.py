"""The dispatcher node's parameters checked without ROS: defaults, accepted forms, refusals."""

from __future__ import annotations

import math
from typing import Any

import pytest

from mrta.errors import InputError
from mrta.ros.settings import (
    PARAMETERS,
    NodeSettings,
    check_robot_ids,
    parse_robot_skills,
    settings_from_parameters,
)


def test_settings_defaults_are_the_parameter_defaults() -> None:
    """No values give the paper's fleet; NodeSettings and PARAMETERS agree on every default."""
    from mrta.problem import DEFAULT_SPEED_MPS
    from mrta.ros.settings import ROBOT_SPEED_MPS

    assert ROBOT_SPEED_MPS == DEFAULT_SPEED_MPS  # the light copy of the library's default
    assert settings_from_parameters({}) == NodeSettings()
    defaults = {name: default for name, (default, _) in PARAMETERS.items()}
    got = settings_from_parameters(defaults)
    assert got == NodeSettings()
    assert set(PARAMETERS) == set(NodeSettings.__dataclass_fields__)


def test_accepted_forms_are_normalised() -> None:
    """Robots as one comma string, integer numbers, padded map and skill entries are accepted."""
    s = settings_from_parameters(
        {
            "robots": "a, b",
            "robot_speed": 1,
            "replan_budget": 2,
            "map": "  default ",
            "robot_skills": ["b=lift, arm,lift", "", "a="],
            "seed": 7,
        }
    )
    assert s.robots == ("a", "b")
    assert s.robot_speed == 1.0 and isinstance(s.robot_speed, float)
    assert s.replan_budget == 2.0 and isinstance(s.replan_budget, float)
    assert s.map == "default" and s.seed == 7
    assert s.robot_skills == {"b": ("arm", "lift"), "a": ()}
    assert settings_from_parameters({"robots": ["r0,r1"]}).robots == ("r0", "r1")
    assert settings_from_parameters({"robot_skills": "r1=cold"}).robot_skills == {"r1": ("cold",)}


@pytest.mark.parametrize(
    ("values", "name", "words"),
    [
        ({"robots": []}, "robots", "expected a list of robot ids"),
        ({"robots": ["r0", ""]}, "robots", "expected a list of robot ids"),
        ({"robots": ["r0", "r0"]}, "robots", "appears twice"),
        ({"robots": ["0bad"]}, "robots", "cannot name a ROS namespace"),
        ({"robots": "r0,r-1"}, "robots", "'r-1' cannot name a ROS namespace"),
        ({"replan_budget": 0.0}, "replan_budget", "a number of seconds > 0"),
        ({"replan_budget": "1"}, "replan_budget", "must be a number of seconds, got '1'"),
        ({"robot_speed": -1.0}, "robot_speed", "a speed in m/s > 0"),
        ({"robot_speed": math.inf}, "robot_speed", "> 0, got inf"),
        ({"robot_speed": math.nan}, "robot_speed", "> 0, got nan"),
        ({"robot_speed": True}, "robot_speed", "must be a speed in m/s, got True"),
        ({"nav2": "maybe"}, "nav2", "must be one of auto, on, off"),
        ({"seed": -1}, "seed", "an integer >= 0, got -1"),
        ({"seed": 1.5}, "seed", "got 1.5"),
        ({"seed": False}, "seed", "got False"),
        ({"frame_id": "1x"}, "frame id", "TF frame name"),
        ({"robot_skills": ["lift"]}, "robot_skills", "expected 'ROBOT=skill1,skill2'"),
        ({"robot_skills": ["=lift"]}, "robot_skills", "got '=lift'"),
        ({"robot_skills": ["r9=lift"]}, "robot_skills", "not one of the robots r0, r1, r2"),
        ({"robot_skills": ["r0=a", "r0 = b"]}, "robot_skills", "'r0' is listed twice"),
    ],
)
def test_a_bad_value_is_one_line_naming_the_parameter(
    values: dict[str, Any], name: str, words: str
) -> None:
    """Each refused value gives a one-line InputError that starts with (or names) the parameter."""
    with pytest.raises(InputError) as info:
        settings_from_parameters(values)
    message = str(info.value)
    assert name in message and words in message and "\n" not in message


def test_robot_ids() -> None:
    """Distinct ROS names pass in order; the refusal lists every bad id."""
    assert check_robot_ids(["tb3_1", "a", "Z9"]) == ("tb3_1", "a", "Z9")
    with pytest.raises(InputError, match=r"'r-0', '1r' cannot name"):
        check_robot_ids(["ok", "r-0", "1r"])


def test_skills_of_listed_robots_only() -> None:
    """Skills are per robot, sorted and without repeats; robots without an entry are absent."""
    got = parse_robot_skills([" r1 = b , a,b ", "  "], ["r0", "r1"])
    assert got == {"r1": ("a", "b")}
    assert parse_robot_skills([], ["r0"]) == {}


def test_the_store_parameter() -> None:
    """``db`` is a path, or '' / ':memory:' for no store."""
    assert settings_from_parameters({}).db == ""
    assert settings_from_parameters({"db": " node.db "}).db == "node.db"
    assert settings_from_parameters({"db": ":memory:"}).db == ""
