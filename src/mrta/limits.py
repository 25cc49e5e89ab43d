"""Limits on what mrta reads and allocates, and the magnitude checks behind them.

Every limit has a default that ordinary work never reaches and an
environment variable that changes it (read when the check runs, so a test or
a batch job can set it)::

    MRTA_MAX_FILE_MB      instance and plan files              (default 256 MB)
    MRTA_MAX_MAP_MB       map YAML files                        (default 1 MB)
    MRTA_MAX_MAP_PIXELS   pixels of a map image                 (default 25 000 000)
    MRTA_MAX_MEMORY_GB    memory one solve may plan to allocate (default: what is free)
    MRTA_MAX_SIM_STEPS    steps of one simulation               (default 3 000 000)

Magnitudes have fixed bounds chosen so that no arithmetic on valid input can
overflow: a coordinate is at most :data:`MAX_COORDINATE_M` in size (its square
and sums of squares stay far below the float maximum), a speed lies between
:data:`MIN_SPEED_MPS` and :data:`MAX_SPEED_MPS` (so distance / speed is finite),
a time at most :data:`MAX_DURATION_S` (:func:`seconds`).

This module is the one place where every interface (files, the CLI, HTTP,
ROS 2) checks what it is given, so that all of them refuse the same input
with the same words: numbers (:func:`as_float`, :func:`bounded_float`,
:func:`seconds`, :func:`bounded_int`), ids and names (:func:`check_name`:
valid Unicode, no lone surrogates, at most :data:`MAX_NAME_CHARS`) and
integers written as text (:func:`int_text`: ASCII digits only, at most
:data:`MAX_INT_DIGITS`). :func:`loggable` makes any text safe to log or
encode.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from typing import Any

from mrta.errors import InputError

#: Largest coordinate (m) in an instance, a map origin or a waypoint: 10 000 km.
MAX_COORDINATE_M = 1e7
#: Slowest and fastest robot speed accepted, in m/s.
MIN_SPEED_MPS = 1e-6
MAX_SPEED_MPS = 1e3
#: Longest time (s) accepted for a dwell, a service time or a simulation bound: ~1 year.
MAX_DURATION_S = 3.2e7
#: Deepest nesting of lists and objects in instance, plan and map files.
MAX_NESTING = 32
#: Longest id or name (robot, task, skill, instance name, event robot) in characters.
MAX_NAME_CHARS = 256
#: Most digits of an integer written as text (a query parameter, a count): below 2**63.
MAX_INT_DIGITS = 18
#: Largest integer an integer option (a solver parameter) accepts: what 64-bit code holds.
MAX_INT64 = 2**63 - 1

_ENV_DEFAULTS: dict[str, float] = {
    "MRTA_MAX_FILE_MB": 256.0,
    "MRTA_MAX_MAP_MB": 1.0,
    "MRTA_MAX_MAP_PIXELS": 25e6,
    "MRTA_MAX_SIM_STEPS": 3e6,
}


def env_limit(name: str) -> float:
    """The limit ``name`` from the environment, or its default.

    Raises
    ------
    InputError
        If the variable is set to something that is not a positive number.
    """
    text = os.environ.get(name)
    if text is None or not text.strip():
        return _ENV_DEFAULTS[name]
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"environment variable {name}={text!r} must be a positive number")
    return value


def max_file_bytes(what: str) -> int:
    """Largest file of kind ``what`` (``"map"`` or any other) that is read, in bytes."""
    mb = env_limit("MRTA_MAX_MAP_MB" if what == "map" else "MRTA_MAX_FILE_MB")
    return int(mb * 1_000_000)


def memory_budget() -> tuple[float, str]:
    """Bytes one solve may plan to allocate, and where that figure comes from."""
    text = os.environ.get("MRTA_MAX_MEMORY_GB")
    if text is not None and text.strip():
        try:
            gb = float(text)
        except ValueError:
            gb = math.nan
        if not math.isfinite(gb) or gb <= 0:
            raise InputError(
                f"environment variable MRTA_MAX_MEMORY_GB={text!r} must be a positive number"
            )
        return gb * 1e9, f"MRTA_MAX_MEMORY_GB={text}"
    return _available_memory(), "free memory (set MRTA_MAX_MEMORY_GB to change)"


def _available_memory() -> float:
    """Memory free for new allocations, in bytes (MemAvailable on Linux)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return math.inf


def format_bytes(num: float) -> str:
    """``1.3 TB``, ``770 MB``: a byte count for a message."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if num >= size:
            return f"{num / size:.3g} {unit}"
    return f"{num:.0f} bytes"


def check_memory(needed: float, what: str, hint: str) -> None:
    """Refuse to start work that would allocate more than :func:`memory_budget`.

    Parameters
    ----------
    needed
        Estimated peak bytes.
    what
        What needs it, e.g. ``"milp on 10000 tasks (1e8 move variables)"``.
    hint
        What to do instead, e.g. ``"use --solver aco or fewer tasks"``.

    Raises
    ------
    InputError
        Naming the estimate, the budget and the hint.
    """
    budget, source = memory_budget()
    if needed > budget:
        raise InputError(
            f"{what} needs about {format_bytes(needed)} of memory, more than the "
            f"{format_bytes(budget)} allowed by {source}; {hint}"
        )


def as_float(value: Any, where: str) -> float:
    """``value`` as a float, naming ``where`` when it is not a number or too large.

    Booleans are not numbers here; integers beyond the float range (e.g. 400
    digits) are rejected instead of raising ``OverflowError``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # numpy numbers too
        raise InputError(f"{where} must be a number, got {_short(value)}")
    try:
        return float(value)
    except OverflowError:
        raise InputError(f"{where}: {_short(value)} is too large for a float") from None


def bounded_float(
    value: Any,
    where: str,
    *,
    low: float,
    high: float,
    low_open: bool = False,
) -> float:
    """``value`` as a finite float in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    x = as_float(value, where)
    if not math.isfinite(x):
        raise InputError(f"{where} must be finite, got {x}")
    too_low = x <= low if low_open else x < low
    if too_low or x > high:
        left = "(" if low_open else "["
        raise InputError(f"{where} must lie in {left}{low:g}, {high:g}], got {x:g}")
    return x


def coordinate(value: Any, where: str) -> float:
    """A coordinate in metres: finite and at most :data:`MAX_COORDINATE_M` in size."""
    x = as_float(value, where)
    if not math.isfinite(x):
        raise InputError(f"{where}: {x} is not finite")
    if abs(x) > MAX_COORDINATE_M:
        raise InputError(
            f"{where}: {x:g} m is beyond the largest coordinate, {MAX_COORDINATE_M:g} m"
        )
    return x


def seconds(value: Any, where: str) -> float:
    """A time in seconds: a finite number from 0 to :data:`MAX_DURATION_S` (about a year).

    The one check of every time in an instance (``ready``, service times,
    ``release``) and in a dynamic instance (event ``time``).

    Examples
    --------
    >>> seconds(12, "task 't0': release")
    12.0
    >>> try:
    ...     seconds(1e308, "events[0]: time")
    ... except InputError as exc:
    ...     print(exc)
    events[0]: time must be at most 3.2e+07 s (about a year), got 1e+308
    """
    if type(value) in (float, int) and 0 <= value <= MAX_DURATION_S:  # the common case
        return float(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{where} must be a number of seconds, got {_short(value)}")
    x = as_float(value, where)
    if not math.isfinite(x) or x < 0:
        raise InputError(f"{where} must be a finite number of seconds >= 0, got {x}")
    if x > MAX_DURATION_S:
        raise InputError(f"{where} must be at most {MAX_DURATION_S:g} s (about a year), got {x:g}")
    return x


def bounded_int(value: Any, where: str, *, low: int, high: int = MAX_INT64) -> int:
    """``value`` as an integer in ``[low, high]`` (a float with an integer value is accepted)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{where} must be an integer, got {_short(value)}")
    if not isinstance(value, numbers.Integral):
        x = as_float(value, where)
        if not math.isfinite(x) or x != int(x):
            raise InputError(f"{where} must be an integer, got {_short(value)}")
        value = int(x)
    out = int(value)
    if not low <= out <= high:
        lo = "-(2**63 - 1)" if low == -MAX_INT64 else str(low)
        hi = "2**63 - 1" if high == MAX_INT64 else str(high)
        raise InputError(f"{where} must be an integer from {lo} to {hi}, got {_short(out)}")
    return out


def _has_surrogate(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return True
    return False


def check_name(value: Any, where: str, *, max_chars: int = MAX_NAME_CHARS) -> str:
    r"""``value`` if it can be an id or a name: a non-empty string of valid Unicode.

    A lone surrogate (JSON ``"\ud800"``) is refused rather than cleaned: no
    UTF-8 text can hold it, so it could be neither logged, answered nor
    written. The message shows the value escaped (``'\ud800'``) and is itself
    safe to log.

    Raises
    ------
    InputError
        Naming ``where``, for a value that is not a string, is empty, longer
        than ``max_chars`` or holds a lone surrogate.

    Examples
    --------
    >>> check_name("r0", "robots[0]: 'id'")
    'r0'
    >>> try:
    ...     check_name("a\ud800", "robots[0]: 'id'")
    ... except InputError as exc:
    ...     print(exc)
    robots[0]: 'id' must be valid Unicode text, got 'a\ud800' (a lone surrogate at character 1)
    """
    if type(value) is str and value and len(value) <= max_chars and value.isascii():
        return value  # the common case, checked fast
    if not isinstance(value, str) or not value:
        raise InputError(f"{where} must be a non-empty string, got {_short(value)}")
    if len(value) > max_chars:
        raise InputError(
            f"{where} is {len(value)} characters long, more than {max_chars}: {_short(value)}"
        )
    if _has_surrogate(value):
        at = next(k for k, c in enumerate(value) if 0xD800 <= ord(c) <= 0xDFFF)
        raise InputError(
            f"{where} must be valid Unicode text, got {_short(value)} "
            f"(a lone surrogate at character {at})"
        )
    return value


def int_text(text: str, where: str, *, low: int = 0, max_digits: int = MAX_INT_DIGITS) -> int:
    """An integer >= ``low`` written in ASCII digits (``0-9``, an optional ``-``), at most
    ``max_digits`` of them.

    ``str.isdigit`` and ``int()`` accept far more: superscripts (``²``),
    other scripts' digits (``١٢``), ``_`` separators and spaces; and ``int()``
    refuses strings beyond 4300 digits with a ``ValueError`` of its own. Query
    parameters and other integers given as text are read here instead.

    Raises
    ------
    InputError
        Naming ``where`` and showing the text (escaped, cut when long).

    Examples
    --------
    >>> int_text("12", "tasks")
    12
    >>> try:
    ...     int_text("١٢", "tasks")
    ... except InputError as exc:
    ...     print(exc)
    tasks must be an integer >= 0 in ASCII digits, got '١٢'
    """
    body = text[1:] if text[:1] == "-" else text
    shown = _short(text)
    if not (body.isascii() and body.isdigit()):
        raise InputError(f"{where} must be an integer >= {low} in ASCII digits, got {shown}")
    if len(body) > max_digits:
        raise InputError(f"{where} has {len(body)} digits, more than {max_digits}: {shown}")
    value = int(text)
    if value < low:
        raise InputError(f"{where} must be an integer >= {low}, got {shown}")
    return value


def loggable(text: Any, max_chars: int = 2000) -> str:
    """``text`` as a string that any UTF-8 sink (a logger, a C library) accepts, on one line.

    Lone surrogates and other characters that cannot be encoded become
    ``\\udXXX`` escapes, NUL and line breaks are escaped, and the text is
    cut to ``max_chars``. For log lines and last-resort error replies only:
    input is refused with :func:`check_name`, never cleaned with this.
    """
    s = str(text)
    if len(s) > max_chars:
        s = f"{s[: max_chars - 30]}... ({len(s)} characters)"
    if not s.isascii():
        s = s.encode("utf-8", "backslashreplace").decode("utf-8")
    if not s.isprintable():
        s = "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in s)
    return s


def short_repr(value: Any) -> str:
    """``repr(value)`` for a message: escaped (surrogates, line breaks), cut when long."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        # repr of a 5000-digit int is itself an error (Python's int-string limit)
        digits = int(value.bit_length() * 0.30103) + 1
        return f"an integer of {digits} digits"
    if isinstance(value, str) and len(value) > 40:  # no repr of a megabyte string
        return f"{value[:20]!r}...{value[-8:]!r} ({len(value)} characters)"
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...{text[-8:]} ({len(text)} characters)"


_short = short_repr


def check_nesting(data: Any, where: str, max_depth: int = MAX_NESTING) -> None:
    """Raise if lists and mappings in ``data`` nest deeper than ``max_depth``.

    Also rejects integers too large for a float, naming their place
    (``tasks[3].pickup[0]``). Iterative, and each container is visited once
    (YAML aliases share one object), so hostile input cannot make it recurse
    or run long; places are worked out only once something is wrong.
    """
    if type(data) is not list and type(data) is not dict:
        if type(data) is int and not -_FLOAT_MAX_INT <= data <= _FLOAT_MAX_INT:
            raise InputError(f"{where}: {_short(data)} is too large for a float")
        return
    seen: set[int] = set()
    stack: list[tuple[Any, int]] = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if depth >= max_depth:
            raise InputError(f"{where} is nested more than {max_depth} levels deep")
        if id(node) in seen:
            continue
        seen.add(id(node))
        for value in node.values() if type(node) is dict else node:
            kind = type(value)
            if kind is list or kind is dict:
                stack.append((value, depth + 1))
            elif kind is int and not -_FLOAT_MAX_INT <= value <= _FLOAT_MAX_INT:
                raise InputError(
                    f"{where}: the integer at {_place_of(data, value)} ({_short(value)}) "
                    "is too large for a float"
                )


#: The largest integer a float holds without overflowing.
_FLOAT_MAX_INT = int(sys.float_info.max)


def _place_of(data: Any, target: int) -> str:
    """Where in ``data`` the object ``target`` lies, as ``a.b[2]`` (only used for messages)."""
    stack: list[tuple[Any, str]] = [(data, "")]
    seen: set[int] = set()
    while stack:
        node, place = stack.pop()
        if node is target:
            return place or "top level"
        if not isinstance(node, (list, dict)) or id(node) in seen:
            continue
        seen.add(id(node))
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, value in items:
            sub = (
                f"{place}[{key}]"
                if isinstance(node, list)
                else (f"{place}.{key}" if place else str(key))
            )
            stack.append((value, sub))
    return "top level"


__all__ = [
    "MAX_COORDINATE_M",
    "MAX_DURATION_S",
    "MAX_INT64",
    "MAX_INT_DIGITS",
    "MAX_NAME_CHARS",
    "MAX_NESTING",
    "MAX_SPEED_MPS",
    "MIN_SPEED_MPS",
    "as_float",
    "bounded_float",
    "bounded_int",
    "check_memory",
    "check_name",
    "check_nesting",
    "coordinate",
    "env_limit",
    "format_bytes",
    "int_text",
    "loggable",
    "max_file_bytes",
    "memory_budget",
    "seconds",
    "short_repr",
]
