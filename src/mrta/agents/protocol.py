"""What every agent shares with the others: the message shape and convergence detection.

An agent is an object with ``step(round_index, inbox) -> outbox`` (lists of
JSON-able dicts), a ``converged`` flag and a ``route`` (its own tasks in
driving order). It reads nothing but its own fields and the messages in its
inbox, so it can run in its own process (see :mod:`mrta.agents.runner`).

Convergence is detected without a centre. Every message carries the
sender's table of *acknowledgements*: for each agent it has heard of
(directly or relayed), the latest ``[round, digest, settled]`` it knows, where
``digest`` is a checksum of that agent's allocation table and ``settled``
says that the agent changed nothing in that round and has no work pending.
An agent declares convergence when every agent it knows of has reported,
in a round after its own last change, the same digest as its own and
settled. One quiet round is not enough on a multi-hop graph (a change may
still be travelling); equal digests from everyone are.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

Message = dict[str, Any]


def digest(*tables: Any) -> int:
    """A checksum of JSON-able tables (the same in every process, unlike ``hash``)."""
    text = json.dumps(tables, separators=(",", ":"), sort_keys=True)
    return zlib.crc32(text.encode())


class Quiescence:
    """An agent's knowledge of who has settled on what (see the module docstring).

    Parameters
    ----------
    me
        The agent's index.
    num_agents
        Size of the fleet (ids are ``0..num_agents-1``; not all need be heard).
    patience
        Rounds the set of agents heard of must stay the same before this agent
        may declare convergence: at least the network's delay plus two, so that
        a robot does not settle alone before its neighbours' first messages
        arrive (a robot that hears no one settles alone after it).
    """

    def __init__(self, me: int, num_agents: int, patience: int = 3) -> None:
        self.me = me
        self.patience = patience
        self._known_since: int | None = None  # the first round counts from the first stamp
        self._round = 0
        #: ``acks[k] = (round, digest, settled)`` or None (never heard of ``k``).
        self.acks: list[tuple[int, int, bool] | None] = [None] * num_agents
        self.last_change = -1

    def merge(self, acks: Sequence[Sequence[Any] | None]) -> None:
        """Take the newer entries of a received acknowledgement table."""
        for k, entry in enumerate(acks):
            if entry is None or k == self.me:
                continue
            mine = self.acks[k]
            if mine is None:
                self._known_since = self._round
            if mine is None or int(entry[0]) > mine[0]:
                self.acks[k] = (int(entry[0]), int(entry[1]), bool(entry[2]))

    def stamp(self, round_index: int, table_digest: int, changed: bool, pending: bool) -> None:
        """Record this agent's own state at the end of ``round_index``."""
        if changed:
            self.last_change = round_index
        if self._known_since is None:
            self._known_since = round_index
        self._round = round_index + 1
        self.acks[self.me] = (round_index, table_digest, not changed and not pending)

    @property
    def converged(self) -> bool:
        """Everyone heard of has settled on this agent's digest after its last change."""
        mine = self.acks[self.me]
        if mine is None or not mine[2]:
            return False
        since = mine[0] if self._known_since is None else self._known_since
        if mine[0] - since < self.patience:
            return False
        for entry in self.acks:
            if entry is None:
                continue
            if entry[1] != mine[1] or not entry[2] or entry[0] <= self.last_change:
                return False
        return True

    def known(self) -> list[int]:
        """Agents heard of (this one included)."""
        return [k for k, e in enumerate(self.acks) if e is not None]

    def to_message(self) -> list[list[Any] | None]:
        """The table as sent: ``[round, digest, settled]`` or ``None`` per agent."""
        return [None if e is None else [e[0], e[1], e[2]] for e in self.acks]


def stamps_merge(mine: list[int | None], theirs: Sequence[Any], skip: int) -> None:
    """``mine[k] = max(mine[k], theirs[k])`` for every ``k`` but ``skip``, in place."""
    for k, s in enumerate(theirs):
        if k == skip or s is None:
            continue
        if mine[k] is None or int(s) > int(mine[k]):  # type: ignore[arg-type]
            mine[k] = int(s)


def as_bid(value: Any) -> float | None:
    """A bid read from a message: a float, or None for no bid."""
    return None if value is None else float(value)


def check_message(msg: Mapping[str, Any], kind: str) -> bool:
    """True if ``msg`` is a message of ``kind`` (others are ignored, not errors)."""
    return isinstance(msg, Mapping) and msg.get("type") == kind


__all__ = ["Message", "Quiescence", "as_bid", "check_message", "digest", "stamps_merge"]


class PathOutcome:
    """What an agent's path turns into: the route it drives, and whether it has converged.

    Agents that use it set ``path``, ``reorder``, ``model`` (with ``improve``), ``quiet``
    and ``_final`` (``None`` until the final re-ordering is made).
    """

    path: list[int]
    reorder: bool
    model: Any
    quiet: Quiescence
    _final: list[int] | None

    @property
    def converged(self) -> bool:
        """True once everyone heard of agrees and is settled (see :class:`Quiescence`)."""
        return self.quiet.converged

    @property
    def route(self) -> list[int]:
        """The robot's tasks in driving order (re-ordered by its route search if asked)."""
        if not self.reorder:
            return list(self.path)
        if self._final is None:
            self._final = list(self.model.improve(self.path))
        return list(self._final)

    def current_route(self) -> list[int]:
        """The path as it stands (no final re-ordering)."""
        return list(self.path)
