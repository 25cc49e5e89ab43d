"""Tests of mrta.limits: magnitude checks and limits from the environment."""

from __future__ import annotations

import math

import pytest

from mrta.errors import InputError
from mrta.limits import as_float, check_memory, check_nesting, coordinate, env_limit, format_bytes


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
