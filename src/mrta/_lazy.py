"""Lazy re-exports for package ``__init__`` modules (PEP 562).

A package lists which of its modules defines each public name; a name's
module is imported the first time the name is used. This keeps ``import
mrta`` and ``mrta --help`` from loading numpy, numba, scipy, matplotlib,
HiGHS or ir-sim before a command needs them.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any


def attach(
    package: str, exports: Mapping[str, Sequence[str]]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``, given module -> public names.

    Examples
    --------
    >>> getattr_, dir_ = attach("mrta", {"mrta.errors": ["InputError"]})
    >>> getattr_("InputError").__name__
    'InputError'
    """
    home = {name: module for module, names in exports.items() for name in names}

    def getattr_(name: str) -> Any:
        module = home.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later lookups skip this function
        return value

    def dir_() -> list[str]:
        return sorted({*vars(sys.modules[package]), *home})

    return getattr_, dir_
