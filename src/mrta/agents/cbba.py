"""The consensus-based bundle algorithm (CBBA; Choi, Brunet & How, IEEE T-RO 2009).

Each agent ``i`` keeps, per task ``j``: the winner ``z[j]`` it believes in
(a robot index, or ``None``: no winner; never 0, which is a robot), the
winning bid ``y[j]`` (a *cost*: lower is better, ties go to the lower robot
index), and per agent ``k`` the round ``s[k]`` of its freshest information
from ``k``. Rounds alternate two phases:

1. **Consensus**: for each received message (sender ``k``), every task goes
   through Table 1 of the paper (:func:`decide`: update, reset or leave),
   judged with the timestamps as they were *before* this message; only then
   are the timestamps merged. The first task of the bundle that the agent no
   longer wins is released with every task added after it (those are reset:
   their bids assumed the earlier bundle).
2. **Bundle**: while some task's bid beats the known winner, add the task of
   the best bid; the bid is what inserting it into the agent's own route
   (path) adds to the objective (:mod:`mrta.agents.routing`), at the best
   place of the path, not in bundle order. Bids are warped so that they never
   fall as the bundle grows (``bid = max(bid, last bid of the bundle)``):
   the diminishing-marginal-gain condition under which CBBA converges, for
   distance, makespan and delivery alike.

An agent starts with no winner anywhere (not itself) and sends its whole
table every round; :class:`~mrta.agents.protocol.Quiescence` detects the end.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from mrta.agents.protocol import (
    Message,
    PathOutcome,
    Quiescence,
    as_bid,
    check_message,
    digest,
    stamps_merge,
)
from mrta.agents.routing import TOL, RobotModel

UPDATE, RESET, LEAVE = "update", "reset", "leave"


def outbids(y_a: float | None, a: int | None, y_b: float | None, b: int | None) -> bool:
    """True if bid ``y_a`` of robot ``a`` beats bid ``y_b`` of robot ``b`` (costs).

    No bid (``None``) beats nothing; equal bids (within a relative 1e-9) go
    to the lower robot index.
    """
    if y_a is None or a is None:
        return False
    if y_b is None or b is None:
        return True
    tol = TOL * max(1.0, abs(y_b))
    if y_a < y_b - tol:
        return True
    if y_a > y_b + tol:
        return False
    return a < b


def _newer(s_k: Sequence[int | None], s_i: Sequence[int | None], m: int) -> bool:
    """True if the sender's information on agent ``m`` is fresher than the receiver's."""
    a, b = s_k[m], s_i[m]
    if a is None:
        return False
    return b is None or a > b


def decide(
    i: int,
    k: int,
    z_k: int | None,
    y_k: float | None,
    z_i: int | None,
    y_i: float | None,
    s_k: Sequence[int | None],
    s_i: Sequence[int | None],
) -> str:
    """Table 1 of Choi et al. (2009): what receiver ``i`` does with sender ``k``'s view of a task.

    ``z_k, y_k`` and ``z_i, y_i`` are the sender's and the receiver's winner
    and bid; ``s_k``, ``s_i`` their timestamps per agent. Returns
    ``"update"`` (take the sender's winner and bid), ``"reset"`` (no winner)
    or ``"leave"``.

    Examples
    --------
    >>> decide(0, 1, 1, 3.0, 0, 5.0, [None, 4], [4, 3])  # k wins with a cheaper bid
    'update'
    >>> decide(0, 1, 0, 3.0, 1, 5.0, [None, 4], [4, 3])  # k says i wins, i thought k
    'reset'
    """
    if z_k == k:
        if z_i == i:
            return UPDATE if outbids(y_k, z_k, y_i, z_i) else LEAVE
        if z_i == k or z_i is None:
            return UPDATE
        m = z_i
        return UPDATE if _newer(s_k, s_i, m) or outbids(y_k, z_k, y_i, z_i) else LEAVE
    if z_k == i:
        if z_i == i or z_i is None:
            return LEAVE
        if z_i == k:
            return RESET
        return RESET if _newer(s_k, s_i, z_i) else LEAVE
    if z_k is not None:  # a third agent m
        m = z_k
        if z_i == i:
            return UPDATE if _newer(s_k, s_i, m) and outbids(y_k, z_k, y_i, z_i) else LEAVE
        if z_i == k:
            return UPDATE if _newer(s_k, s_i, m) else RESET
        if z_i == m:
            return UPDATE if _newer(s_k, s_i, m) else LEAVE
        if z_i is None:
            return UPDATE if _newer(s_k, s_i, m) else LEAVE
        n = z_i  # a fourth agent
        if _newer(s_k, s_i, m) and _newer(s_k, s_i, n):
            return UPDATE
        if _newer(s_k, s_i, m) and outbids(y_k, z_k, y_i, z_i):
            return UPDATE
        if _newer(s_k, s_i, n) and _newer(s_i, s_k, m):
            return RESET
        return LEAVE
    # the sender knows no winner
    if z_i == i or z_i is None:
        return LEAVE
    if z_i == k:
        return UPDATE
    return UPDATE if _newer(s_k, s_i, z_i) else LEAVE


class CBBAAgent(PathOutcome):
    """One robot's CBBA agent: its own model, tables and route, and nothing else.

    Parameters
    ----------
    model
        The robot's own costs (:class:`~mrta.agents.routing.RobotModel`).
    num_agents
        Size of the fleet.
    reorder
        Re-order the path with the robot's own route search once converged
        (``route``); the bids are those of the insertion path either way.
    max_bundle
        Most tasks in one bundle (``None``: no limit).
    patience
        Rounds without news of a new agent before it may declare convergence
        (see :class:`~mrta.agents.protocol.Quiescence`; at least the delay + 2).
    """

    kind = "cbba"

    def __init__(
        self,
        model: RobotModel,
        num_agents: int,
        *,
        reorder: bool = True,
        max_bundle: int | None = None,
        patience: int = 3,
    ) -> None:
        self.model = model
        self.me = model.index
        self.num_agents = num_agents
        m = model.num_tasks
        self.z: list[int | None] = [None] * m
        self.y: list[float | None] = [None] * m
        self.s: list[int | None] = [None] * num_agents
        self.bundle: list[int] = []
        self.path: list[int] = []
        self.reorder = reorder
        self.max_bundle = m if max_bundle is None else max_bundle
        self.quiet = Quiescence(self.me, num_agents, patience)
        self.round = -1
        self._final: list[int] | None = None

    # -- the protocol -----------------------------------------------------------

    def step(self, round_index: int, inbox: Sequence[Message]) -> list[Message]:
        """One round: consensus on ``inbox``, release, bundle; returns the message to send."""
        self.round = round_index
        before = (list(self.z), list(self.y), list(self.bundle))
        for msg in inbox:
            if check_message(msg, self.kind):
                self.receive(msg)
        self.release()
        self.build_bundle()
        changed = before != (self.z, self.y, self.bundle)
        self.s[self.me] = round_index
        self.quiet.stamp(round_index, self.table_digest(), changed, self.pending())
        if changed:
            self._final = None
        return [self.message()]

    def pending(self) -> bool:
        """Work this agent still has to do before it may settle (none for plain CBBA)."""
        return False

    def table_digest(self) -> int:
        """Checksum of the winners and bids (equal at every agent once they agree)."""
        return digest(self.z, [None if b is None else round(b, 9) for b in self.y])

    def message(self) -> Message:
        """The agent's whole table, as broadcast."""
        return {
            "type": self.kind,
            "from": self.me,
            "z": list(self.z),
            "y": list(self.y),
            "s": list(self.s),
            "acks": self.quiet.to_message(),
        }

    def receive(self, msg: Message) -> None:
        """Consensus with one message: Table 1 per task, then merge the timestamps."""
        k = int(msg["from"])
        if k == self.me:
            return
        s_k = [None if v is None else int(v) for v in msg["s"]]
        z_k = msg["z"]
        y_k = msg["y"]
        s_i = list(self.s)  # the rules use the timestamps from before this message
        for j in range(len(self.z)):
            action = decide(self.me, k, z_k[j], as_bid(y_k[j]), self.z[j], self.y[j], s_k, s_i)
            if action == UPDATE:
                self.z[j] = None if z_k[j] is None else int(z_k[j])
                self.y[j] = as_bid(y_k[j])
            elif action == RESET:
                self.z[j] = None
                self.y[j] = None
        sent = s_k[k]
        if sent is not None and (self.s[k] is None or sent > self.s[k]):  # type: ignore[operator]
            self.s[k] = sent
        stamps_merge(self.s, s_k, self.me)
        self.quiet.merge(msg.get("acks", []))

    def release(self) -> None:
        """Drop the first task no longer won and every later one (those are reset)."""
        for pos, j in enumerate(self.bundle):
            if self.z[j] != self.me:
                for later in self.bundle[pos + 1 :]:
                    if self.z[later] == self.me:
                        self.z[later] = None
                        self.y[later] = None
                dropped = set(self.bundle[pos:])
                self.bundle = self.bundle[:pos]
                self.path = [t for t in self.path if t not in dropped]  # path order kept
                return

    def bid(self, task: int) -> tuple[float, int]:
        """``(bid, position in path)`` for ``task`` (warped: never below the bundle's last)."""
        cost, pos, _ = self.model.best_insertion(self.path, task)
        if self.bundle and math.isfinite(cost):
            last = self.y[self.bundle[-1]]
            if last is not None:
                cost = max(cost, last)
        return cost, pos

    def build_bundle(self) -> None:
        """Add tasks while some bid beats the known winner's."""
        while len(self.bundle) < self.max_bundle:
            best: tuple[float, int, int] | None = None
            held = set(self.bundle)
            for j in range(len(self.z)):
                if j in held:
                    continue
                cost, pos = self.bid(j)
                if not math.isfinite(cost):
                    continue
                if not outbids(cost, self.me, self.y[j], self.z[j]):
                    continue
                if best is None or cost < best[0] - TOL * max(1.0, abs(best[0])):
                    best = (cost, j, pos)  # the cheapest bid; ties to the lower task index
            if best is None:
                return
            cost, j, pos = best
            self.bundle.append(j)
            self.path.insert(pos, j)
            if self.reorder:
                self.path = self.model.improve(self.path)
            self.y[j] = cost
            self.z[j] = self.me

    # -- outcome ----------------------------------------------------------------

    def claims(self) -> list[int]:
        """Tasks this agent holds now."""
        return list(self.bundle)

    def summary(self) -> dict[str, Any]:
        """A few numbers about the agent's state, for reports."""
        return {"robot": self.me, "tasks": len(self.bundle), "converged": self.converged}


__all__ = ["LEAVE", "RESET", "UPDATE", "CBBAAgent", "decide", "outbids"]
