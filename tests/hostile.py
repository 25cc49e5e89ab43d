"""Values a hostile client sends, as hypothesis strategies and as a fixed catalogue.

Shared by the property tests of the HTTP service (``tests/serve/test_fuzz.py``)
and of the ROS 2 node (``tests/ros/test_node.py``): huge integers (beyond a
float, beyond 64 bits), numbers at and beyond the float range, lone
surrogates, digits that are not ASCII, very long strings. Bodies are written
with :func:`raw_json`, which keeps surrogates as ``\\ud800`` escapes and
non-finite numbers as ``NaN`` / ``Infinity``, as a hostile client would.
"""

from __future__ import annotations

import json
from typing import Any

from hypothesis import strategies as st

#: Lone surrogates: no UTF-8 text can hold them.
SURROGATES = ("\ud800", "\udbff", "\udc00", "\udfff")
#: Digits ``str.isdigit`` accepts but ``int()`` refuses, or reads as other numbers.
NON_ASCII_DIGITS = ("²", "١٢", "٣", "१२", "𝟙", "¹²³", "①", "½", "Ⅻ", "12٣")
#: Integers no float holds, and a few at the edges of 64-bit code.
HUGE_INTS = (10**400, -(10**400), 2**63, 2**64, -(2**63) - 1, 10**30)
#: Floats at the edges of the range (finite, but overflowing sums and products).
EDGE_FLOATS = (1e308, -1e308, 1.7976931348623157e308, 5e-324, 1e-320)
#: Not JSON, but written by clients that allow it: NaN and Infinity.
NON_FINITE = (float("nan"), float("inf"), float("-inf"))

huge_integers = st.sampled_from(HUGE_INTS) | st.integers(min_value=10**309, max_value=10**420)
edge_numbers = st.sampled_from(EDGE_FLOATS + NON_FINITE)
with_surrogate = st.builds(
    lambda a, s, b: a + s + b,
    st.text(max_size=4),
    st.sampled_from(SURROGATES),
    st.text(max_size=4),
)
non_ascii_digits = st.sampled_from(NON_ASCII_DIGITS)
long_strings = st.sampled_from(["x" * 300, "é" * 2000, "1" * 5000, "r" * 20_000])
#: One hostile scalar: what a fuzzer puts in a field.
hostile_scalars = (
    huge_integers | edge_numbers | with_surrogate | non_ascii_digits | long_strings | st.none()
)
#: Hostile scalars, alone or inside a list or an object (one level).
hostile_values = hostile_scalars | st.lists(hostile_scalars, max_size=3)
#: A hostile query-parameter text (URLs carry no surrogates; httpx encodes the rest as UTF-8).
hostile_query = (
    non_ascii_digits
    | long_strings
    | st.sampled_from(["-1", "1e3", "0x10", " 7", "7 ", "1_000", "+3", "", "9" * 19])
    | st.text(max_size=12)
)

#: The same, as a fixed list, for tests that cannot afford a hypothesis search (ROS 2).
CATALOGUE: tuple[Any, ...] = (
    *HUGE_INTS[:3],
    *EDGE_FLOATS[:2],
    *NON_FINITE,
    *SURROGATES[:2],
    "a\udfffb",
    *NON_ASCII_DIGITS[:3],
    "x" * 300,
    "1" * 5000,
    None,
    [10**400],
    ["\ud800"],
)


def raw_json(data: Any) -> bytes:
    """``data`` as the bytes a careless client sends: ``\\ud800`` escapes, ``NaN`` allowed."""
    return json.dumps(data, ensure_ascii=True, allow_nan=True).encode("ascii")


__all__ = [
    "CATALOGUE",
    "EDGE_FLOATS",
    "HUGE_INTS",
    "NON_ASCII_DIGITS",
    "NON_FINITE",
    "SURROGATES",
    "hostile_query",
    "hostile_scalars",
    "hostile_values",
    "raw_json",
]
