"""What every solver shares: the budget and parameter parsing."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from mrta.errors import InputError
from mrta.solvers.base import (
    Budget,
    check_fraction,
    check_positive,
    describe_params,
    make_params,
    param_names,
)


@dataclass(frozen=True)
class _Params:
    count: int = 3
    rate: float = 0.5
    flag: bool = False
    limit: int | None = None
    label: str = "x"

    def __post_init__(self) -> None:
        check_fraction("rate", self.rate)


def test_budget_without_limit_runs_until_stopped() -> None:
    """No limit: never exhausted until a stop is requested, then nothing remains."""
    budget = Budget(None)
    assert not budget.exhausted()
    assert budget.remaining() == float("inf")
    budget.request_stop()
    assert budget.exhausted() and budget.remaining() == 0.0


def test_budget_reports_progress_to_its_observer() -> None:
    """``report`` forwards iteration and best cost to ``on_progress``."""
    seen: list[tuple[int, float]] = []
    budget = Budget(5.0, on_progress=lambda i, c: seen.append((i, c)))
    budget.report(3, 12.5)
    assert seen == [(3, 12.5)]
    assert 0 < budget.remaining() <= 5.0


def test_budget_counts_from_its_start_and_keeps_its_reserve() -> None:
    """A start 3 s ago and a 2 s reserve leave 5 of 10 s; the used share counts to 8 s."""
    import time

    budget = Budget(10.0, start=time.perf_counter() - 3.0, reserve=2.0)
    assert 4.9 < budget.remaining() <= 5.0
    assert 3.0 / 8.0 <= budget.used_fraction() < 3.1 / 8.0  # type: ignore[operator]
    assert Budget(None).used_fraction() is None
    late = Budget(1.0, start=time.perf_counter() - 5.0, reserve=0.5)
    assert late.exhausted() and late.used_fraction() == 1.0
    with pytest.raises(InputError, match="reserve must be >= 0"):
        Budget(1.0, reserve=-1.0)


@pytest.mark.parametrize("limit", [0.0, -1.0, float("nan"), float("inf")])
def test_budget_rejects_limits_that_are_not_positive_and_finite(limit: float) -> None:
    """A time limit must be a positive number of seconds."""
    with pytest.raises(InputError, match="time limit must be a positive number"):
        Budget(limit)


def test_make_params_converts_strings_by_field_type() -> None:
    """CLI strings become ints, floats, bools, None and strings as the fields say."""
    p = make_params(
        _Params, {"count": "4", "rate": "0.25", "flag": "yes", "limit": "none", "label": "y"}
    )
    assert p == _Params(4, 0.25, True, None, "y")
    assert make_params(_Params, {"limit": "7"}).limit == 7
    assert make_params(_Params, {"count": 9}).count == 9  # non-strings pass through
    assert make_params(_Params) == _Params()


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"cnt": "1"}, r"unknown parameter 'cnt'; valid parameters: count=3, rate=0.5"),
        ({"count": "1.5"}, r"'count': '1.5' is not a valid int"),
        ({"flag": "maybe"}, r"'flag': 'maybe' is not a valid bool"),
        ({"rate": "2"}, r"'rate' must lie in \(0, 1\), got 2.0; valid parameters"),
        ({"count": "١٢"}, r"'count': '١٢' is not a valid int"),
        ({"count": 10**400}, r"'count' must be an integer .* got an integer of 401 digits"),
        ({"count": 2**63}, r"'count' must be an integer from -\(2\*\*63 - 1\) to 2\*\*63 - 1"),
        ({"count": 1e308}, r"'count' must be an integer from"),
        ({"rate": 10**400}, r"'rate': an integer of 401 digits is too large for a float"),
        ({"c" * 5000: 1}, r"unknown parameter 'cccccccccccccccccccc'\.\.\."),
    ],
)
def test_bad_parameters_name_the_valid_ones(overrides: dict[str, str], message: str) -> None:
    """Every parameter error lists the parameters and their defaults."""
    with pytest.raises(InputError, match=message):
        make_params(_Params, overrides)


def test_parameter_descriptions() -> None:
    """Names in field order, and ``name=default`` pairs."""
    assert param_names(_Params) == ["count", "rate", "flag", "limit", "label"]
    assert describe_params(_Params) == "count=3, rate=0.5, flag=False, limit=None, label='x'"


def test_range_checks() -> None:
    """Positive and fraction checks accept their ranges and name the parameter otherwise."""
    check_positive("a", 1.0)
    check_positive("a", 0.0, allow_zero=True)
    check_fraction("b", 1.0, closed=True)
    with pytest.raises(InputError, match="'a' must be > 0"):
        check_positive("a", 0.0)
    with pytest.raises(InputError, match=r"'b' must lie in \[0, 1\]"):
        check_fraction("b", 1.5, closed=True)
