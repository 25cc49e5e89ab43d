"""Sequential single-item auctions: the classic market baseline.

The auction runs in epochs. In epoch ``e`` every robot bids, for each task no
one has won yet, what inserting it into its own route adds to the objective
(:meth:`~mrta.agents.routing.RobotModel.best_insertion`), and announces its
bids; bids are relayed hop by hop. Once an agent holds the epoch-``e`` bids
of every agent it knows of, and all of them report the same set of agents,
it closes the epoch: each task's lowest bid (ties to the lower robot index)
is its best offer, and every robot that makes the best offer on some task
wins the cheapest of those tasks, which every agent of the component
computes identically. A robot wins at most one task per epoch (its later
bids change with its route), and a robot's bids do not depend on the
others' routes, so the awards of one epoch are those that a one-task-per-
epoch auction would make over as many epochs, in fewer rounds (about
``N_tasks / N_robots`` epochs, each the time for bids to cross the graph).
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
        #: ``bids[k] = (epoch, ((task, bid), ...), agents k knows)``.
        self.bids: list[tuple[int, tuple[tuple[int, float], ...], tuple[int, ...]] | None] = [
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
        #: Robots that won a task in the epoch before this one and the tasks won
        #: (``None``: not known, after jumping several epochs).
        self._last_awards: tuple[frozenset[int], frozenset[int]] | None = None

    def _known(self) -> tuple[int, ...]:
        return tuple(k for k, b in enumerate(self.bids) if b is not None)

    def _my_offers(self) -> tuple[tuple[int, float], ...]:
        offers = []
        for j in range(len(self.owner)):
            if self.owner[j] is not None:
                continue
            cost, _, _ = self.model.best_insertion(self.path, j)
            if math.isfinite(cost):
                offers.append((j, float(cost)))
        return tuple(offers)

    def _refresh_bid(self) -> None:
        self.bids[self.me] = (self.epoch, self._my_offers(), self._known())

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
        mine = self.bids[self.me]
        assert mine is not None
        self.bids[self.me] = (mine[0], mine[1], self._known())
        changed = before != (self.owner, self.epoch, self.done)
        if changed:
            self._final = None
        self.quiet.stamp(
            round_index, digest(self.owner, self.epoch), changed, pending=not self.done
        )
        return [self.message()]

    def receive(self, msg: Message) -> None:
        """Take a neighbour's winners if it is further on (or knows better), and its bids."""
        if int(msg["from"]) == self.me:
            return
        epoch = int(msg["epoch"])
        if epoch > self.epoch or self._merged(msg) != self.owner:
            self._adopt(msg)
        if epoch >= self.epoch:
            for k, b in enumerate(msg["bids"]):
                if b is None or k == self.me or int(b[0]) != self.epoch:
                    continue
                mine = self.bids[k]
                entry = _entry(b)
                if mine is None or mine[0] < self.epoch or len(entry[2]) >= len(mine[2]):
                    self.bids[k] = entry
        for k, b in enumerate(msg["bids"]):  # learn of agents even from older epochs
            if b is not None and self.bids[k] is None and k != self.me:
                self.bids[k] = _entry(b)
        self.quiet.merge(msg.get("acks", []))

    def _merged(self, msg: Message) -> list[int | None]:
        """The owners after merging ``msg``'s winners into this agent's (lower price wins)."""
        owner = list(self.owner)
        for j, (o, p) in enumerate(zip(msg["owner"], msg["price"], strict=True)):
            if o is not None and (
                owner[j] is None or outbids(as_bid(p), o, self.price[j], self.owner[j])
            ):
                owner[j] = int(o)
        return owner

    def _adopt(self, msg: Message) -> None:
        """Merge a neighbour's winners into this agent's and move on to the later epoch.

        In one component the tables agree on every task won in both (one
        is an earlier state of the other), so merging is taking the further
        one. Parts that auctioned apart (a robot unheard at the start) may
        have given one task to two robots: each task then goes to its lower
        price, the same merge at every agent, and when this agent knew
        something that the neighbour did not, it moves one epoch further so
        that its merged table spreads back.
        """
        before = list(self.owner)
        theirs = int(msg["epoch"])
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
        self._last_awards = None
        if theirs == self.epoch + 1:  # one epoch on: its awards are the new owners
            won = [j for j, o in enumerate(before) if o is None and self.owner[j] is not None]
            if all(before[j] == self.owner[j] for j in range(len(before)) if j not in won):
                self._last_awards = (
                    frozenset(int(self.owner[j]) for j in won),  # type: ignore[arg-type]
                    frozenset(won),
                )
        ahead = self.owner != [None if o is None else int(o) for o in msg["owner"]]
        self.epoch = max(self.epoch, theirs) + (1 if ahead else 0)
        if ahead:
            self._last_awards = None
        self.done = all(o is not None for o in self.owner)
        self._refresh_bid()

    def _close_epoch(self) -> bool:
        """Close the epoch if every known agent's bid for it is in and all know the same agents."""
        known = self._known()
        if self._roster_since is None or self._round - self._roster_since < self.patience:
            return False
        entries = [self._current_bids(k) for k in known]
        if any(e is None or tuple(e[2]) != known for e in entries):
            return False
        best: dict[int, tuple[float, int]] = {}  # task -> (lowest bid, its robot)
        for k, e in zip(known, entries, strict=True):
            assert e is not None
            for task, bid in e[1]:
                b = best.get(task)
                if b is None or outbids(bid, k, b[0], b[1]):
                    best[task] = (bid, k)
        if not best:
            self.done = True
            return False
        awards: dict[int, tuple[float, int]] = {}  # robot -> (bid, task): its cheapest best offer
        for task, (bid, k) in sorted(best.items()):
            if k not in awards or bid < awards[k][0]:
                awards[k] = (bid, task)
        for winner, (bid, task) in sorted(awards.items()):
            self.owner[task] = winner
            self.price[task] = bid
            if winner == self.me:
                _, pos, _ = self.model.best_insertion(self.path, task)
                self.path.insert(pos, task)
        self._last_awards = (frozenset(awards), frozenset(t for _, t in awards.values()))
        self.epoch += 1
        # every task won: nothing is left to auction (no need for an epoch of empty bids)
        self.done = all(o is not None for o in self.owner)
        self._refresh_bid()
        return True

    def _current_bids(
        self, k: int
    ) -> tuple[int, tuple[tuple[int, float], ...], tuple[int, ...]] | None:
        """Agent ``k``'s bids of this epoch, if known.

        A robot that won nothing in the last epoch has the route it had, so
        its bids of this epoch are those of the last one less the tasks won
        then: every agent derives them alike, and only the last epoch's
        winners must be heard again before the epoch can close.
        """
        e = self.bids[k]
        if e is None:
            return None
        if e[0] == self.epoch:
            return e
        last = self._last_awards
        if e[0] == self.epoch - 1 and last is not None and k not in last[0]:
            return (self.epoch, tuple(o for o in e[1] if o[0] not in last[1]), e[2])
        return None

    def message(self) -> Message:
        """Winners so far, this epoch's bids as known, acknowledgements."""
        return {
            "type": self.kind,
            "from": self.me,
            "epoch": self.epoch,
            "owner": list(self.owner),
            "price": list(self.price),
            "bids": [
                None if b is None else [b[0], [list(o) for o in b[1]], list(b[2])]
                for b in self.bids
            ],
            "acks": self.quiet.to_message(),
        }

    def summary(self) -> dict[str, Any]:
        """A few numbers about the agent's state, for reports."""
        return {"robot": self.me, "tasks": len(self.path), "epoch": self.epoch}


def _entry(b: Any) -> tuple[int, tuple[tuple[int, float], ...], tuple[int, ...]]:
    """A relayed bid entry of a message as the agent keeps it."""
    offers = tuple((int(o[0]), float(o[1])) for o in b[1])
    return (int(b[0]), offers, tuple(int(a) for a in b[2]))


__all__ = ["AuctionAgent"]
