"""Exceptions and warnings raised by mrta.

Bad input raises :class:`InputError`, which is also a :class:`ValueError`, so
callers that only know built-in exceptions still catch it. Algorithm outcomes
have their own small hierarchy under :class:`MrtaError`.
"""

from __future__ import annotations


class MrtaError(Exception):
    """Base class of every error mrta raises on purpose."""


class InputError(MrtaError, ValueError):
    """An instance, plan, map or parameter given by the user is invalid."""


class OutputError(MrtaError):
    """A file or folder cannot be written (the path is named; what was there is kept)."""


class UnreachableError(MrtaError):
    """A task cannot be reached by any robot (e.g. walled off by obstacles)."""


class NoSolutionError(MrtaError):
    """A solver stopped (e.g. at its time limit) without any feasible plan."""


class MrtaWarning(UserWarning):
    """Legal but suspicious input, e.g. an unknown key in an instance file."""
