"""Tests of mrta.limits: magnitude checks and limits from the environment."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest

from mrta.errors import InputError
from mrta.limits import (
    MAX_DURATION_S,
    as_float,
    bounded_int,
    check_memory,
    check_name,
    check_nesting,
    coordinate,
    env_limit,
    format_bytes,
    int_text,
    loggable,
    seconds,
    short_repr,
)


def test_as_float_names_a_huge_integer() -> None:
    """An integer beyond the float range is an InputError naming the field, not OverflowError."""
    with pytest.raises(InputError, match=r"speed: an integer of 401 digits is too large"):
        as_float(10**400, "speed")
    with pytest.raises(InputError, match="must be a number"):
        as_float(True, "speed")
    assert as_float(3, "x") == 3.0


def test_coordinate_bound_keeps_squares_finite() -> None:
    """Any accepted coordinate can be squared and summed without overflow."""
    big = coordinate(1e7, "x")
    assert math.isfinite(big * big + big * big)
    with pytest.raises(InputError, match="beyond the largest coordinate"):
        coordinate(1e160, "x")


def test_check_nesting_visits_shared_nodes_once() -> None:
    """A structure that shares one list many times (YAML aliases) is walked in linear time."""
    shared: list[object] = [1, 2, 3]
    for _ in range(25):
        shared = [shared, shared]  # 2**25 paths, 26 distinct lists
    check_nesting(shared, "map", max_depth=32)
    with pytest.raises(InputError, match="nested more than 8 levels"):
        check_nesting(shared, "map", max_depth=8)


def test_memory_budget_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """MRTA_MAX_MEMORY_GB caps what a solve may plan to allocate; the message has the estimate."""
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "1")
    check_memory(5e8, "a thing", "do less")
    with pytest.raises(InputError, match=r"a thing needs about 2 GB .* 1 GB .*; do less"):
        check_memory(2e9, "a thing", "do less")
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "-3")
    with pytest.raises(InputError, match="MRTA_MAX_MEMORY_GB"):
        check_memory(1.0, "a thing", "do less")


def test_env_limit_default_and_override(monkeypatch: pytest.MonkeyPatch) -> None:
    """Limits have defaults and follow their variables."""
    monkeypatch.delenv("MRTA_MAX_SIM_STEPS", raising=False)
    assert env_limit("MRTA_MAX_SIM_STEPS") == 3e6
    monkeypatch.setenv("MRTA_MAX_SIM_STEPS", "10")
    assert env_limit("MRTA_MAX_SIM_STEPS") == 10
    assert format_bytes(1.3e12) == "1.3 TB" and format_bytes(770e6) == "770 MB"


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("\ud800", "lone surrogate at character 0"),
        ("ab\udfffc", "lone surrogate at character 2"),
        ("x" * 257, "257 characters long, more than 256"),
        ("", "non-empty string"),
        (7, "non-empty string, got 7"),
        (10**400, "an integer of 401 digits"),
    ],
)
def test_check_name_refuses_what_cannot_be_an_id(value: Any, words: str) -> None:
    """Surrogates, overlong and non-string ids are refused naming the field, in one safe line."""
    with pytest.raises(InputError) as info:
        check_name(value, "task 't0': 'id'")
    text = str(info.value)
    assert text.startswith("task 't0': 'id'") and words in text
    text.encode("utf-8")  # the message itself can be logged and sent
    assert "\n" not in text and len(text) < 200


def test_check_name_keeps_valid_unicode() -> None:
    """Other scripts, superscripts and emoji are ids like any other, unchanged."""
    for name in ("r0", "r²", "١٢", "tâche", "🤖", "x" * 256):
        assert check_name(name, "id") is name


@pytest.mark.parametrize("text", ["²", "١٢", "1_0", " 7", "7 ", "+3", "1e3", "0x10", "", "-"])
def test_int_text_takes_ascii_digits_only(text: str) -> None:
    """What str.isdigit or int() accept beyond ASCII digits is refused, naming the field."""
    with pytest.raises(InputError, match="tasks must be an integer >= 0"):
        int_text(text, "tasks")


def test_int_text_bounds() -> None:
    """Up to 18 digits and >= low; 5000 digits are refused without Python's own error."""
    assert int_text("007", "seed") == 7 and int_text("9" * 18, "seed") == 10**18 - 1
    assert int_text("-4", "x", low=-10) == -4
    with pytest.raises(InputError, match="has 19 digits, more than 18"):
        int_text("9" * 19, "seed")
    with pytest.raises(InputError, match="has 5000 digits") as info:
        int_text("1" * 5000, "limit")
    assert len(str(info.value)) < 120
    with pytest.raises(InputError, match="must be an integer >= 0, got '-1'"):
        int_text("-1", "limit")


@pytest.mark.parametrize(
    ("value", "words"),
    [
        (1e308, "at most 3.2e+07 s"),
        (10**400, "an integer of 401 digits is too large"),
        (-1, ">= 0"),
        (math.nan, "finite"),
        ("12", "number of seconds"),
        (True, "number of seconds"),
    ],
)
def test_seconds_caps_every_time(value: Any, words: str) -> None:
    """A time is a finite number of seconds in [0, 3.2e7], else one line naming it."""
    with pytest.raises(InputError, match=re.escape(words)):
        seconds(value, "events[0]: time")
    assert seconds(12, "t") == 12.0 and seconds(MAX_DURATION_S, "t") == MAX_DURATION_S


def test_bounded_int() -> None:
    """Integers (and integral floats) within bounds; 2**63 and 1e308 are refused."""
    assert bounded_int(5, "n", low=1) == 5 and bounded_int(5.0, "n", low=1) == 5
    for bad, words in ((2**63, "2**63 - 1"), (1e308, "2**63 - 1"), (0, "from 1"), (2.5, "integer")):
        with pytest.raises(InputError, match=re.escape(words)):
            bounded_int(bad, "n", low=1)


def test_loggable_and_short_repr_make_any_text_safe() -> None:
    """Surrogates, NUL and line breaks escaped, long text cut: safe for a logger or a C call."""
    text = loggable("a\ud800b\x00c\nd" + "x" * 5000)
    text.encode("utf-8")
    assert "\\ud800" in text and "\\x00" in text and "\\n" in text and "\n" not in text
    assert len(text) < 2100 and text.endswith("characters)")
    assert short_repr("é" * 5000) == "'éééééééééééééééééééé'...'éééééééé' (5000 characters)"
    assert short_repr(10**5000) == "an integer of 5001 digits"  # repr would raise ValueError
