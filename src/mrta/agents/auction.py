"""Sequential single-item auctions: the classic market baseline.

The auction runs in epochs. In epoch ``e`` every robot bids, for each task no
one has won yet, what inserting it into its own route adds to the objective
(:meth:`~mrta.agents.routing.RobotModel.best_insertion`), and announces its
lowest bid; bids are relayed hop by hop. Once an agent holds the epoch-``e``
bid of every agent it knows of, and all of them report the same set of
agents, it closes the epoch: the lowest bid (ties to the lower robot index)
wins its task, which every agent of the component computes identically.
The auction ends when no one bids. Agents that never hear each other run
separate auctions (their claims may overlap: the solver reports it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from mrta.agents.cbba import outbids
from mrta.agents.protocol import Message, PathOutcome, Quiescence, as_bid, check_message, digest
from mrta.agents.routing import RobotModel


class AuctionAgent(PathOutcome):
    """One robot's auction agent.

    Parameters
    ----------
    model
        The robot's own costs.
    num_agents
        Size of the fleet.
    reorder
        Re-order the final route with the robot's own route search.
    patience
        Rounds the set of known agents must stay the same before an epoch may
        close (so that a robot does not auction everything to itself before it
        has heard its neighbours; a robot that hears no one plans alone after it).
    """

    kind = "auction"

    def __init__(
        self, model: RobotModel, num_agents: int, *, reorder: bool = True, patience: int = 3
    ) -> None:
        self.model = model
        self.me = model.index
        self.num_agents = num_agents
        m = model.num_tasks
        #: Winner and winning bid of each task (``None``: not auctioned yet).
        self.owner: list[int | None] = [None] * m
        self.price: list[float | None] = [None] * m
        self.epoch = 0
        #: ``bids[k] = (epoch, task or None, bid or None, agents k knows)``.
        self.bids: list[tuple[int, int | None, float | None, tuple[int, ...]] | None] = [
            None
        ] * num_agents
        self.path: list[int] = []
        self.reorder = reorder
        self.quiet = Quiescence(self.me, num_agents, patience)
        self.done = False
        self._final: list[int] | None = None
        self.patience = patience
        self._round = 0
        self._roster_since: int | None = None

    def _known(self) -> tuple[int, ...]:
        return tuple(k for k, b in enumerate(self.bids) if b is not None)

    def _my_bid(self) -> tuple[int | None, float | None]:
        best: tuple[float, int] | None = None
        for j in range(len(self.owner)):
            if self.owner[j] is not None:
                continue
            cost, _, _ = self.model.best_insertion(self.path, j)
            if math.isfinite(cost) and (best is None or cost < best[0]):
                best = (cost, j)
        return (None, None) if best is None else (best[1], best[0])

    def _refresh_bid(self) -> None:
        task, bid = self._my_bid()
        self.bids[self.me] = (self.epoch, task, bid, ())
        self.bids[self.me] = (self.epoch, task, bid, self._known())

    def step(self, round_index: int, inbox: Sequence[Message]) -> list[Message]:
        """One round: merge tables and bids, close the epoch if every bid is in."""
        before = (list(self.owner), self.epoch, self.done)
        self._round = round_index
        if self._roster_since is None:
            self._roster_since = round_index
        if self.bids[self.me] is None:
            self._refresh_bid()
        roster = self._known()
        for msg in inbox:
            if check_message(msg, self.kind):
                self.receive(msg)
        if self._known() != roster:
            self._roster_since = round_index
        while self._close_epoch():
            pass
        self.bids[self.me] = (*self.bids[self.me][:3], self._known())  # type: ignore[index]
        changed = before != (self.owner, self.epoch, self.done)
        if changed:
            self._final = None
        self.quiet.stamp(
            round_index, digest(self.owner, self.epoch), changed, pending=not self.done
        )
        return [self.message()]

    def receive(self, msg: Message) -> None:
        """Take a neighbour's table if it is further on, and its relayed bids of this epoch."""
        if int(msg["from"]) == self.me:
            return
        epoch = int(msg["epoch"])
        if epoch > self.epoch:
            self._adopt(msg)
        if epoch >= self.epoch:
            for k, b in enumerate(msg["bids"]):
                if b is None or k == self.me or int(b[0]) != self.epoch:
                    continue
                mine = self.bids[k]
                entry = (int(b[0]), b[1], as_bid(b[2]), tuple(int(a) for a in b[3]))
                if mine is None or mine[0] < self.epoch or len(entry[3]) >= len(mine[3]):
                    self.bids[k] = entry
        for k, b in enumerate(msg["bids"]):  # learn of agents even from older epochs
            if b is not None and self.bids[k] is None and k != self.me:
                self.bids[k] = (int(b[0]), b[1], as_bid(b[2]), tuple(int(a) for a in b[3]))
        self.quiet.merge(msg.get("acks", []))

    def _adopt(self, msg: Message) -> None:
        """A neighbour closed more epochs: take its winners (the same in one component)."""
        for j, (o, p) in enumerate(zip(msg["owner"], msg["price"], strict=True)):
            if o is None:
                continue
            if self.owner[j] is None or outbids(as_bid(p), o, self.price[j], self.owner[j]):
                if self.owner[j] == self.me and o != self.me:
                    self.path.remove(j)
                if o == self.me and self.owner[j] != self.me:
                    _, pos, _ = self.model.best_insertion(self.path, j)
                    self.path.insert(max(pos, 0), j)
                self.owner[j], self.price[j] = int(o), as_bid(p)
        self.epoch = int(msg["epoch"])
        self.done = False
        self._refresh_bid()

    def _close_epoch(self) -> bool:
        """Close the epoch if every known agent's bid for it is in and all know the same agents."""
        known = self._known()
        if self._roster_since is None or self._round - self._roster_since < self.patience:
            return False
        entries = [self.bids[k] for k in known]
        if any(e is None or e[0] != self.epoch or tuple(e[3]) != known for e in entries):
            return False
        offers = [(e[2], k, e[1]) for k, e in zip(known, entries, strict=True) if e[1] is not None]  # type: ignore[index]
        if not offers:
            self.done = True
            return False
        best = offers[0]
        for o in offers[1:]:
            if outbids(o[0], o[1], best[0], best[1]):
                best = o
        bid, winner, task = best
        assert task is not None
        self.owner[task] = winner
        self.price[task] = bid
        if winner == self.me:
            _, pos, _ = self.model.best_insertion(self.path, task)
            self.path.insert(pos, task)
        self.epoch += 1
        self._refresh_bid()
        return True

    def message(self) -> Message:
        """Winners so far, this epoch's bids as known, acknowledgements."""
        return {
            "type": self.kind,
            "from": self.me,
            "epoch": self.epoch,
            "owner": list(self.owner),
            "price": list(self.price),
            "bids": [None if b is None else [b[0], b[1], b[2], list(b[3])] for b in self.bids],
            "acks": self.quiet.to_message(),
        }

    def summary(self) -> dict[str, Any]:
        """A few numbers about the agent's state, for reports."""
        return {"robot": self.me, "tasks": len(self.path), "epoch": self.epoch}


__all__ = ["AuctionAgent"]
