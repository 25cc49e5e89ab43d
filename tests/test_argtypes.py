"""argparse value types: accepted values and their one-line errors."""

from __future__ import annotations

import argparse

import pytest

from mrta.argtypes import int_at_least, non_negative_float, non_negative_int, positive_float


def test_numbers_in_range_are_accepted() -> None:
    """Plain numbers parse to floats and ints."""
    assert positive_float("0.5") == 0.5
    assert non_negative_float("0") == 0.0
    assert non_negative_int("7") == 7
    assert int_at_least(2)("2") == 2


@pytest.mark.parametrize(
    "parse, text",
    [
        (positive_float, "0"),
        (positive_float, "-1"),
        (positive_float, "nan"),
        (positive_float, "inf"),
        (positive_float, "abc"),
        (non_negative_float, "-0.1"),
        (non_negative_int, "-1"),
        (non_negative_int, "1.5"),
        (int_at_least(1), "0"),
        (non_negative_int, "١٢"),  # int() reads it as 12
        (non_negative_int, "²"),
        (positive_float, "١٫٥"),
    ],
)
def test_out_of_range_or_malformed_values_are_argument_errors(parse, text: str) -> None:  # type: ignore[no-untyped-def]
    """Each bad value raises ArgumentTypeError with a message that quotes it."""
    with pytest.raises(argparse.ArgumentTypeError) as info:
        parse(text)
    assert repr(text) in str(info.value)
    assert "\n" not in str(info.value)


def test_an_integer_of_1001_digits_is_refused_in_one_short_line() -> None:
    """More digits than any count or seed: refused before int() reads them, quoted short."""
    with pytest.raises(argparse.ArgumentTypeError, match="has more than 1000 digits") as info:
        non_negative_int("9" * 1001)
    assert len(str(info.value)) < 100
