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
:data:`MIN_SPEED_MPS` and :data:`MAX_SPEED_MPS` (so distance / speed is finite).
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
        raise InputError(f"{where}: the integer {_short(value)} is too large for a float") from None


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


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...{text[-8:]} ({len(text)} characters)"


def check_nesting(data: Any, where: str, max_depth: int = MAX_NESTING) -> None:
    """Raise if lists and mappings in ``data`` nest deeper than ``max_depth``.

    Also rejects integers too large for a float, naming their place
    (``tasks[3].pickup[0]``). Iterative, and each container is visited once
    (YAML aliases share one object), so hostile input cannot make it recurse
    or run long; places are worked out only once something is wrong.
    """
    if type(data) is not list and type(data) is not dict:
        if type(data) is int and not -_FLOAT_MAX_INT <= data <= _FLOAT_MAX_INT:
            raise InputError(f"{where}: the integer {_short(data)} is too large for a float")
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
    "MAX_NESTING",
    "MAX_SPEED_MPS",
    "MIN_SPEED_MPS",
    "as_float",
    "bounded_float",
    "check_memory",
    "check_nesting",
    "coordinate",
    "env_limit",
    "format_bytes",
    "max_file_bytes",
    "memory_budget",
]
