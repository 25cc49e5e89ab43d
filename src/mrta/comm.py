"""Who hears whom, round by round: the communication model of decentralised agents.

Agents (see :mod:`mrta.agents`) share nothing but messages, and this module
decides which message arrives where and when:

- ``range=R``: robots hear each other directly when their current positions
  are at most ``R`` metres apart (straight line: radio goes through shelves);
  information travels further only hop by hop, so the diameter ``D`` of the
  graph matters. No range: everyone hears everyone.
- ``loss=p``: each directed message is dropped with probability ``p``
  (seeded: ``seed=k``).
- ``delay=k``: a message sent in round ``r`` is delivered in round ``r + k``.
- partitions: from time ``t0`` to ``t1`` (seconds), the robots of different
  ``groups`` do not hear each other; robots named in no group form one more
  group of their own.
- ``round=s``: seconds one round of messages takes (default 1), which is how
  a static solve maps its rounds onto the partitions' clock.

One spec string serves the CLI: ``range=6,loss=0.1,delay=1,seed=3``
(:func:`parse_comm`); ``full`` (or an empty string) is the default network.

Examples
--------
>>> spec = parse_comm("range=6,loss=0.1,delay=1,seed=3")
>>> spec.range_m, spec.loss, spec.delay, spec.seed
(6.0, 0.1, 1, 3)
>>> net = Network(spec, ["r0", "r1", "r2"], [(0, 0), (5, 0), (0, 4)])
>>> net.diameter()
2
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrta.errors import InputError

#: Keys of the spec string.
SPEC_KEYS = ("range", "loss", "delay", "seed", "round")


@dataclass(frozen=True)
class Partition:
    """From ``start_s`` to ``end_s`` seconds only robots of one group hear each other.

    Parameters
    ----------
    start_s, end_s
        The partition holds for ``start_s <= t < end_s``.
    groups
        Robot ids per group; a robot in no group is in the group of the unnamed.
    """

    start_s: float
    end_s: float
    groups: tuple[tuple[str, ...], ...]

    def __post_init__(self) -> None:
        for name in ("start_s", "end_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"partition: {name[:-2]!r} must be a finite number, got {v!r}")
        if self.end_s < self.start_s:
            raise InputError(f"partition: 'to' ({self.end_s}) lies before 'from' ({self.start_s})")
        groups = tuple(tuple(g) for g in self.groups)
        seen: set[str] = set()
        for g in groups:
            for rid in g:
                if not isinstance(rid, str):
                    raise InputError(f"partition: robot ids must be strings, got {rid!r}")
                if rid in seen:
                    raise InputError(f"partition: robot {rid!r} is in two groups")
                seen.add(rid)
        object.__setattr__(self, "groups", groups)

    def active(self, time_s: float) -> bool:
        """True while the partition holds."""
        return self.start_s <= time_s < self.end_s

    def group_of(self, robot_id: str) -> int:
        """Index of ``robot_id``'s group (``len(groups)`` for the unnamed)."""
        for k, g in enumerate(self.groups):
            if robot_id in g:
                return k
        return len(self.groups)


@dataclass(frozen=True)
class CommSpec:
    """Parameters of the communication model (see the module docstring).

    Parameters
    ----------
    range_m
        Radio range in metres, or ``None`` for no limit.
    loss
        Probability in ``[0, 1)`` that one directed message is dropped.
    delay
        Rounds a message takes to arrive (0: the next round's inbox).
    seed
        Seed of the loss draws.
    round_s
        Seconds per round (maps rounds onto partition times in a static solve).
    partitions
        Scheduled partitions.
    """

    range_m: float | None = None
    loss: float = 0.0
    delay: int = 0
    seed: int = 0
    round_s: float = 1.0
    partitions: tuple[Partition, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.range_m is not None and not (math.isfinite(self.range_m) and self.range_m > 0):
            raise InputError(f"comm: range must be a positive number of metres, got {self.range_m}")
        if not (math.isfinite(self.loss) and 0 <= self.loss < 1):
            raise InputError(f"comm: loss must lie in [0, 1), got {self.loss}")
        if isinstance(self.delay, bool) or not isinstance(self.delay, int) or self.delay < 0:
            raise InputError(f"comm: delay must be a whole number of rounds >= 0, got {self.delay}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"comm: seed must be an integer >= 0, got {self.seed}")
        if not (math.isfinite(self.round_s) and self.round_s > 0):
            raise InputError(
                f"comm: round must be a positive number of seconds, got {self.round_s}"
            )
        object.__setattr__(self, "partitions", tuple(self.partitions))

    @property
    def is_full(self) -> bool:
        """True for the default network: everyone hears everyone, at once, always."""
        return self.range_m is None and self.loss == 0 and self.delay == 0 and not self.partitions

    def describe(self) -> str:
        """The spec string that gives this model (partitions are counted, not spelt out)."""
        parts = []
        if self.range_m is not None:
            parts.append(f"range={self.range_m:g}")
        if self.loss:
            parts.append(f"loss={self.loss:g}")
        if self.delay:
            parts.append(f"delay={self.delay}")
        if self.seed:
            parts.append(f"seed={self.seed}")
        if self.round_s != 1.0:
            parts.append(f"round={self.round_s:g}")
        text = ",".join(parts) or "full"
        if self.partitions:
            text += f" (+{len(self.partitions)} partition(s))"
        return text

    def with_partitions(self, partitions: Sequence[Partition]) -> CommSpec:
        """The same model with ``partitions`` added."""
        return CommSpec(
            self.range_m,
            self.loss,
            self.delay,
            self.seed,
            self.round_s,
            self.partitions + tuple(partitions),
        )


FULL = CommSpec()


def parse_comm(text: str | CommSpec | None) -> CommSpec:
    """A :class:`CommSpec` from ``"range=6,loss=0.1,delay=1,seed=3"`` (or ``full``).

    Raises
    ------
    InputError
        For an unknown key, a repeated key or a bad value (the message names it).

    Examples
    --------
    >>> parse_comm("full").is_full
    True
    >>> parse_comm("range=4.5").range_m
    4.5
    """
    if text is None:
        return FULL
    if isinstance(text, CommSpec):
        return text
    if not isinstance(text, str):
        raise InputError(f"comm must be a spec string such as 'range=6,loss=0.1', got {text!r}")
    spec = text.strip()
    if spec in ("", "full"):
        return FULL
    values: dict[str, str] = {}
    for part in spec.split(","):
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or not value.strip():
            raise InputError(f"comm {text!r}: write key=value, got {part.strip()!r}")
        if key not in SPEC_KEYS:
            raise InputError(f"comm {text!r}: unknown key {key!r}; use {', '.join(SPEC_KEYS)}")
        if key in values:
            raise InputError(f"comm {text!r}: {key!r} is given twice")
        values[key] = value.strip()

    def number(key: str) -> float:
        try:
            return float(values[key])
        except ValueError:
            raise InputError(f"comm {text!r}: {key} {values[key]!r} is not a number") from None

    def whole(key: str) -> int:
        try:
            return int(values[key])
        except ValueError:
            raise InputError(
                f"comm {text!r}: {key} {values[key]!r} is not a whole number"
            ) from None

    return CommSpec(
        range_m=number("range") if "range" in values else None,
        loss=number("loss") if "loss" in values else 0.0,
        delay=whole("delay") if "delay" in values else 0,
        seed=whole("seed") if "seed" in values else 0,
        round_s=number("round") if "round" in values else 1.0,
    )


def partitions_from_dict(
    data: Any, robot_ids: Sequence[str] | None = None
) -> tuple[Partition, ...]:
    """The ``partitions`` list of an instance: ``[{"from", "to", "groups"}, ...]``.

    Raises
    ------
    InputError
        For a malformed entry or (with ``robot_ids``) an unknown robot.
    """
    if data is None:
        return ()
    if not isinstance(data, list):
        raise InputError("instance 'partitions' must be a list of {from, to, groups}")
    known = None if robot_ids is None else set(robot_ids)
    out = []
    for k, entry in enumerate(data):
        where = f"partitions[{k}]"
        if not isinstance(entry, Mapping):
            raise InputError(f"{where}: expected an object with from, to and groups")
        for key in ("from", "to", "groups"):
            if key not in entry:
                raise InputError(f"{where}: missing field {key!r}")
        groups = entry["groups"]
        if not isinstance(groups, list) or not all(isinstance(g, list) for g in groups):
            raise InputError(f"{where}: 'groups' must be a list of lists of robot ids")
        if known is not None:
            for g in groups:
                for rid in g:
                    if rid not in known:
                        raise InputError(f"{where}: unknown robot {rid!r}")
        try:
            out.append(Partition(entry["from"], entry["to"], tuple(tuple(g) for g in groups)))
        except InputError as exc:
            raise InputError(f"{where}: {exc}".replace("partition: ", "")) from None
    return tuple(out)


def instance_partitions(path: str | Path, robot_ids: Sequence[str]) -> tuple[Partition, ...]:
    """The ``partitions`` of the instance file ``path`` (none if it has no such key)."""
    from mrta.io import read_json

    data = read_json(path, "instance")
    return partitions_from_dict(
        data.get("partitions") if isinstance(data, Mapping) else None, robot_ids
    )


def message_bytes(message: Any) -> int:
    """Size of ``message`` on the wire: its compact JSON in UTF-8."""
    return len(json.dumps(message, separators=(",", ":")).encode())


def graph_diameter(adjacency: np.ndarray) -> int:
    """Largest hop distance between two robots of one connected component (0 if alone)."""
    n = adjacency.shape[0]
    best = 0
    for s in range(n):
        dist = [-1] * n
        dist[s] = 0
        queue = deque([s])
        while queue:
            u = queue.popleft()
            for v in np.flatnonzero(adjacency[u]):
                if dist[v] < 0:
                    dist[v] = dist[u] + 1
                    queue.append(int(v))
        best = max(best, max(dist))
    return best


def components(adjacency: np.ndarray) -> list[list[int]]:
    """Connected components of the graph, each sorted, in order of their first robot."""
    n = adjacency.shape[0]
    seen = [False] * n
    out = []
    for s in range(n):
        if seen[s]:
            continue
        comp = []
        stack = [s]
        seen[s] = True
        while stack:
            u = stack.pop()
            comp.append(u)
            for v in np.flatnonzero(adjacency[u]):
                if not seen[v]:
                    seen[v] = True
                    stack.append(int(v))
        out.append(sorted(comp))
    return out


@dataclass
class Envelope:
    """One directed message in flight: from ``sender`` to ``receiver``, due in round ``due``."""

    sender: int
    receiver: int
    due: int
    message: dict[str, Any]


class Network:
    """The communication model bound to a fleet: links, losses and delays, round by round.

    Parameters
    ----------
    spec
        The model.
    robot_ids
        The robots, in index order.
    positions
        Their current positions ``(n, 2)`` in metres (update with :meth:`move`).

    Notes
    -----
    A round: every agent hands its outgoing messages to :meth:`send` (a
    broadcast goes to each robot it hears now, as one directed message per
    receiver), then :meth:`deliver` returns each robot's inbox of messages due
    this round. Counters ``num_messages`` and ``num_bytes`` count the
    directed messages put on the air, lost ones included.
    """

    def __init__(
        self,
        spec: CommSpec | str | None,
        robot_ids: Sequence[str],
        positions: Sequence[Sequence[float]] | np.ndarray,
    ) -> None:
        self.spec = parse_comm(spec)
        self.robot_ids = list(robot_ids)
        n = len(self.robot_ids)
        if n < 1:
            raise InputError("comm: a network needs at least one robot")
        self._rng = np.random.default_rng(self.spec.seed)
        self._queue: list[Envelope] = []
        self.positions = np.zeros((n, 2))
        self.move(positions)
        self.num_messages = 0
        self.num_bytes = 0
        self.num_lost = 0
        self.max_diameter = 0

    @property
    def num_robots(self) -> int:
        """Number of robots."""
        return len(self.robot_ids)

    def move(self, positions: Sequence[Sequence[float]] | np.ndarray) -> None:
        """Set the robots' current positions (metres)."""
        pts = np.asarray(positions, dtype=float).reshape(-1, 2)
        if pts.shape != (self.num_robots, 2):
            raise InputError(f"comm: expected {self.num_robots} positions, got {len(pts)}")
        self.positions = pts.copy()

    def adjacency(self, time_s: float = 0.0) -> np.ndarray:
        """``(n, n)`` bool: robots that hear each other directly at ``time_s`` (no self loops)."""
        n = self.num_robots
        adj = np.ones((n, n), dtype=bool)
        if self.spec.range_m is not None:
            diff = self.positions[:, None, :] - self.positions[None, :, :]
            adj &= np.hypot(diff[..., 0], diff[..., 1]) <= self.spec.range_m + 1e-12
        for part in self.spec.partitions:
            if part.active(time_s):
                g = np.array([part.group_of(r) for r in self.robot_ids])
                adj &= g[:, None] == g[None, :]
        np.fill_diagonal(adj, False)
        return adj

    def diameter(self, time_s: float = 0.0) -> int:
        """Diameter (hops) of the graph at ``time_s``: the largest over its components."""
        return graph_diameter(self.adjacency(time_s))

    def send(
        self,
        round_index: int,
        time_s: float,
        outgoing: Sequence[Sequence[dict[str, Any]]],
    ) -> None:
        """Put each robot's messages on the air in round ``round_index`` at ``time_s``.

        ``outgoing[i]`` are robot ``i``'s messages; one with a ``"to"`` key
        (a robot index) goes only to that robot, if it hears it now; the
        others are broadcast to every robot it hears.
        """
        adj = self.adjacency(time_s)
        self.max_diameter = max(self.max_diameter, graph_diameter(adj))
        due = round_index + 1 + self.spec.delay
        for i, messages in enumerate(outgoing):
            for msg in messages:
                to = msg.get("to")
                receivers = np.flatnonzero(adj[i]) if to is None else [to]
                size = message_bytes(msg)
                for k in receivers:
                    k = int(k)
                    if not adj[i, k]:
                        continue
                    self.num_messages += 1
                    self.num_bytes += size
                    if self.spec.loss and self._rng.random() < self.spec.loss:
                        self.num_lost += 1
                        continue
                    self._queue.append(Envelope(i, k, due, msg))

    def deliver(self, round_index: int) -> list[list[dict[str, Any]]]:
        """Each robot's inbox for round ``round_index`` (messages due by then, in send order)."""
        inbox: list[list[dict[str, Any]]] = [[] for _ in range(self.num_robots)]
        keep = []
        for env in self._queue:
            if env.due <= round_index:
                inbox[env.receiver].append(env.message)
            else:
                keep.append(env)
        self._queue = keep
        return inbox

    @property
    def in_flight(self) -> int:
        """Messages sent but not yet delivered."""
        return len(self._queue)


__all__ = [
    "FULL",
    "CommSpec",
    "Network",
    "Partition",
    "components",
    "graph_diameter",
    "instance_partitions",
    "message_bytes",
    "parse_comm",
    "partitions_from_dict",
]
