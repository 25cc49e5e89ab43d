"""argparse value types shared by every ``mrta`` command.

Each raises ``argparse.ArgumentTypeError`` with a short message, which the
parser turns into a one-line ``mrta: error: ...`` and exit code 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from mrta.limits import short_repr

#: Most digits of an integer option (more is no count or seed; int() stops at 4300).
_MAX_TEXT_DIGITS = 1000

if TYPE_CHECKING:
    from mrta.comm import CommSpec
    from mrta.objectives import Objective


def _number(text: str) -> float:
    if not text.isascii():  # float() also reads '١٫٥'
        raise argparse.ArgumentTypeError(f"{short_repr(text)} is not a number")
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}")
    return value


def int_at_least(low: int) -> Callable[[str], int]:
    """A parser of integers >= ``low``."""

    def parse(text: str) -> int:
        digits = text.strip().removeprefix("-").removeprefix("+")
        # ASCII digits only: int() also reads '١٢' as 12; the command checks the range
        # (a seed below 2**63), within a length int() can read
        if not (digits.isascii() and digits.isdigit()):
            raise argparse.ArgumentTypeError(f"{short_repr(text)} is not an integer")
        if len(digits) > _MAX_TEXT_DIGITS:
            raise argparse.ArgumentTypeError(
                f"{short_repr(text)} has more than {_MAX_TEXT_DIGITS} digits"
            )
        value = int(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {text!r}")
        return value

    return parse


#: An integer >= 0 (counts, seeds).
non_negative_int = int_at_least(0)


def objective(text: str) -> Objective:
    """An objective name or weights (``makespan``, ``distance=1,makespan=0.5``)."""
    from mrta.errors import InputError
    from mrta.objectives import parse_objective

    try:
        return parse_objective(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def comm(text: str) -> CommSpec:
    """A communication model spec (``range=6,loss=0.1,delay=1,seed=3`` or ``full``)."""
    from mrta.comm import parse_comm
    from mrta.errors import InputError

    try:
        return parse_comm(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
