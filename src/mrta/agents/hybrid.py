"""``cbba-aco``: CBBA on assignments, then each robot's colony and exchanges between neighbours.

Two phases, both by messages only:

1. **CBBA** (:class:`~mrta.agents.cbba.CBBAAgent`) with bids priced on the
   robot's own route, kept in order by its route search, until the agent
   detects that the allocation has settled.
2. **Colony and exchanges.** The robot orders its bundle with its own
   bi-layer colony (the library's ``aco`` on its tasks alone). Then a robot
   offers its route (and its row of start costs, speed, ready time and
   skills) to each neighbour of higher index in turn; the neighbour runs the
   two-robot colony over both bundles, warm-started from the current pair,
   and if the pair's objective falls, it writes the new owners of the tasks
   of both with a higher *version*. A record of a higher version beats any
   record of a lower one in every agent's consensus (version 0 is CBBA's,
   judged by its table); versions carry the writer's index, so two records
   never tie. A robot answers one offer at a time and makes one at a time
   (the lower index proposes), so two exchanges never share a robot. Each
   pair that has been tried on its current bundles without gain is marked
   done; the agent settles when every neighbour pair is done.

Records travel with every broadcast, so a lost answer only delays the
proposer: it adopts the new records from the neighbour's next broadcast.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mrta.agents.cbba import RESET, UPDATE, CBBAAgent, decide
from mrta.agents.protocol import Message, as_bid, digest, stamps_merge
from mrta.agents.routing import TOL, RobotModel, pair_evaluator, split_pair


class HybridAgent(CBBAAgent):
    """One robot's ``cbba-aco`` agent.

    Parameters
    ----------
    model
        The robot's own costs.
    num_agents
        Size of the fleet.
    seed
        Seed of its colonies (mixed with its index and the round).
    colony_iterations
        Iterations of its own colony and of each two-robot colony.
    exchange_timeout
        Rounds to wait for the answer to an offer before trying again.
    exchange_rounds
        No new offer after this many rounds from the agent's first (``None``:
        ``N_tasks + 5``, at least 20): the exchanges only polish an allocation
        that CBBA has settled, and a chain of them on a lossy multi-hop graph
        would otherwise keep the network busy for long.
    patience
        See :class:`~mrta.agents.protocol.Quiescence`.
    """

    kind = "cbba-aco"

    def __init__(
        self,
        model: RobotModel,
        num_agents: int,
        *,
        seed: int = 0,
        colony_iterations: int = 80,
        exchange_timeout: int = 6,
        exchange_rounds: int | None = None,
        patience: int = 3,
    ) -> None:
        super().__init__(model, num_agents, reorder=True, patience=patience)
        m = model.num_tasks
        self.seed = seed
        self.colony_iterations = colony_iterations
        self.exchange_timeout = exchange_timeout
        self.exchange_rounds = max(20, m + 5) if exchange_rounds is None else exchange_rounds
        self._first_round: int | None = None
        #: Version of each task's record: 0 from CBBA, else ``count * n + writer``.
        self.ver: list[int] = [0] * m
        #: Position key of each task in its owner's route, as written by an exchange.
        self.key: list[float | None] = [None] * m
        self.exchanging = False
        self.order: list[int] = []
        self._offer: tuple[int, int, int] | None = None  # (to, id, deadline)
        self._offer_msg: Message | None = None  # sent again every round until answered
        self._answered: dict[int, tuple[int, Message]] = {}  # proposer -> (offer id, reply)
        self._offers_made = 0
        self._tried: dict[int, int] = {}
        self._heard: dict[int, int] = {}
        self._outbox: list[Message] = []
        self._rekey = False

    # -- the protocol -----------------------------------------------------------

    def step(self, round_index: int, inbox: Sequence[Message]) -> list[Message]:
        """One round of whichever phase the agent is in."""
        self.round = round_index
        if self._first_round is None:
            self._first_round = round_index
        self._outbox = []
        before = (list(self.z), list(self.y), list(self.ver), list(self.bundle), list(self.order))
        offers, replies = [], []
        self._rekey = False
        neighbour_exchanging = False
        for msg in inbox:
            if not isinstance(msg, dict):
                continue
            kind = msg.get("type")
            if kind == self.kind:
                self._heard[int(msg["from"])] = round_index
                self.receive(msg)
                neighbour_exchanging |= bool(msg.get("x"))
            elif kind == self.kind + "-offer" and msg.get("to") == self.me:
                offers.append(msg)
            elif kind == self.kind + "-reply" and msg.get("to") == self.me:
                replies.append(msg)
        # Only an agent that detected the end of CBBA (a property of the whole
        # component) exchanges, so its neighbours may follow it at once.
        if not self.exchanging and (any(v > 0 for v in self.ver) or neighbour_exchanging or offers):
            self._start_exchanges()
        if self.exchanging:
            self._sync_route()
            for msg in replies:
                self._on_reply(msg)
            for msg in offers:
                self._on_offer(msg)
            if self._offer is not None and round_index >= self._offer[2]:
                self._offer = None  # no answer: try again later
            if self._offer is not None and self._offer_msg is not None:
                # a lost offer or reply costs a round, not a timeout: the offer goes
                # out again, and a neighbour that answered it already repeats its answer
                self._outbox.append(self._offer_msg)
            if self._offer is None and not offers:
                self._propose()
        else:
            self.release()
            self.build_bundle()
        changed = before != (self.z, self.y, self.ver, self.bundle, self.order)
        self.s[self.me] = round_index
        self.quiet.stamp(round_index, self.table_digest(), changed, self.pending())
        if not self.exchanging and self.quiet.converged:
            self._start_exchanges()
            self.quiet.stamp(round_index, self.table_digest(), False, self.pending())
        return [self.message(), *self._outbox]

    def table_digest(self) -> int:
        """Checksum of winners, bids and versions."""
        return digest(super().table_digest(), self.ver)

    def message(self) -> Message:
        """The CBBA table plus record versions and route keys."""
        out = super().message()
        out["v"] = list(self.ver)
        out["k"] = list(self.key)
        out["x"] = self.exchanging
        return out

    def receive(self, msg: Message) -> None:
        """Versioned records first (higher wins), CBBA's table for version 0."""
        k = int(msg["from"])
        if k == self.me:
            return
        s_k = [None if v is None else int(v) for v in msg["s"]]
        s_i = list(self.s)
        for j in range(len(self.z)):
            v_k = int(msg["v"][j])
            z_k = None if msg["z"][j] is None else int(msg["z"][j])
            if v_k > self.ver[j]:
                if z_k == self.me or self.z[j] == self.me:
                    self._rekey = True
                self.ver[j] = v_k
                self.z[j] = z_k
                self.y[j] = as_bid(msg["y"][j])
                self.key[j] = None if msg["k"][j] is None else float(msg["k"][j])
                continue
            if v_k < self.ver[j] or v_k > 0:
                continue
            action = decide(self.me, k, z_k, as_bid(msg["y"][j]), self.z[j], self.y[j], s_k, s_i)
            if action == UPDATE:
                self.z[j], self.y[j] = z_k, as_bid(msg["y"][j])
            elif action == RESET:
                self.z[j], self.y[j] = None, None
        sent = s_k[k]
        if sent is not None and (self.s[k] is None or sent > self.s[k]):  # type: ignore[operator]
            self.s[k] = sent
        stamps_merge(self.s, s_k, self.me)
        self.quiet.merge(msg.get("acks", []))

    def pending(self) -> bool:
        """An offer is out, or a neighbour pair has not been tried on its current bundles."""
        if not self.exchanging:
            return False
        if self._offer is not None:
            return True
        if self._closed():
            return False
        return any(self._tried.get(k) != self._signature(k) for k in self._neighbours())

    # -- phase 2 ----------------------------------------------------------------

    def _start_exchanges(self) -> None:
        self.exchanging = True
        mine = [j for j in self.path if self.z[j] == self.me]
        self.order = self.model.colony(mine, self._seed(), self.colony_iterations)
        self.bundle = list(self.order)

    def _seed(self, salt: int = 0) -> int:
        return (self.seed * 1_000_003 + self.round * 7919 + self.me * 31 + salt) % (2**31 - 1)

    def _neighbours(self) -> list[int]:
        """Agents heard directly in the last few rounds."""
        return sorted(k for k, r in self._heard.items() if self.round - r <= self.quiet.patience)

    def _tasks_of(self, k: int) -> list[int]:
        return sorted(j for j, z in enumerate(self.z) if z == k)

    def _signature(self, k: int) -> int:
        a, b = sorted((self.me, k))
        return digest(a, self._tasks_of(a), b, self._tasks_of(b))

    def _sync_route(self) -> None:
        """Keep the route in step with the records: drop lost tasks, place gained ones."""
        mine = set(self._tasks_of(self.me))
        route = [j for j in self.order if j in mine]
        if self._rekey:  # an exchange wrote this route: the writer's order, by key
            route = sorted(mine, key=lambda j: (self.key[j] is None, self.key[j] or 0.0, j))
        for j in sorted(mine - set(route)):
            _, pos, _ = self.model.best_insertion(route, j)
            route.insert(max(pos, 0), j)
        self.order = route
        self.bundle = list(route)

    def _closed(self) -> bool:
        """True once the agent makes no new offers (see ``exchange_rounds``)."""
        first = self.round if self._first_round is None else self._first_round
        return self.round - first >= self.exchange_rounds

    def _propose(self) -> None:
        if self._closed():
            return
        for k in self._neighbours():
            if k <= self.me or self._tried.get(k) == self._signature(k):
                continue
            self._offers_made += 1
            oid = self._offers_made
            self._offer = (k, oid, self.round + self.exchange_timeout)
            self._offer_msg = {
                "type": self.kind + "-offer",
                "from": self.me,
                "to": k,
                "id": oid,
                "route": list(self.order),
                "S": [None if not np.isfinite(x) else float(x) for x in self.model.S],
                "speed": self.model.speed,
                "ready": self.model.ready,
                "allowed": [bool(a) for a in self.model.allowed],
                "sig": self._signature(k),
            }
            self._outbox.append(self._offer_msg)
            return

    def _reply(self, to: int, oid: int, accepted: bool, busy: bool) -> None:
        reply = {
            "type": self.kind + "-reply",
            "from": self.me,
            "to": to,
            "id": oid,
            "accepted": accepted,
            "busy": busy,
            "sig": self._signature(to),
        }
        if not busy:
            self._answered[to] = (oid, reply)
        self._outbox.append(reply)

    def _on_reply(self, msg: Message) -> None:
        if self._offer is None or int(msg["id"]) != self._offer[1]:
            return
        k = int(msg["from"])
        self._offer = self._offer_msg = None
        if not msg["busy"]:
            self._tried[k] = int(msg["sig"])

    def _on_offer(self, msg: Message) -> None:
        k = int(msg["from"])
        oid = int(msg["id"])
        done = self._answered.get(k)
        if done is not None and done[0] == oid:  # the same offer again: its answer was lost
            self._outbox.append(done[1])
            return
        theirs = [int(j) for j in msg["route"]]
        if (
            self._offer is not None
            or sorted(theirs) != self._tasks_of(k)
            or int(msg["sig"]) != self._signature(k)
        ):
            self._reply(k, oid, False, True)  # busy, or our tables differ: later
            return
        mine = list(self.order)
        union = mine + theirs
        if not union:
            self._tried[k] = self._signature(k)
            self._reply(k, oid, False, False)
            return
        S_k = np.array([np.inf if x is None else float(x) for x in msg["S"]])
        ev = pair_evaluator(
            self.model,
            S_k,
            float(msg["speed"]),
            float(msg["ready"]),
            np.array(msg["allowed"], dtype=bool),
            union,
        )
        initial = [list(range(len(mine))), list(range(len(mine), len(union)))]
        new = split_pair(ev, initial, self._seed(k + 1), self.colony_iterations)
        old_value, new_value = ev.value(initial), ev.value(new)
        if not new_value < old_value - TOL * max(1.0, abs(old_value)):
            self._tried[k] = self._signature(k)
            self._reply(k, oid, False, False)
            return
        count = max(self.ver[j] // self.num_agents for j in union) + 1
        version = count * self.num_agents + self.me
        for robot, route in ((self.me, new[0]), (k, new[1])):
            for pos, local in enumerate(route):
                j = union[local]
                self.z[j] = robot
                self.ver[j] = version
                self.key[j] = float(pos)
                self.y[j] = float(pos)
        self.order = [union[x] for x in new[0]]
        self.bundle = list(self.order)
        self._tried[k] = self._signature(k)
        self._reply(k, oid, True, False)

    # -- outcome ----------------------------------------------------------------

    @property
    def route(self) -> list[int]:
        """The robot's tasks in driving order (its colony's, or its last exchange's)."""
        if self.exchanging:
            return list(self.order)
        return super().route

    def current_route(self) -> list[int]:
        """The route as it stands."""
        return list(self.order) if self.exchanging else list(self.path)

    def summary(self) -> dict[str, Any]:
        """A few numbers about the agent's state, for reports."""
        out = super().summary()
        out["exchanging"] = self.exchanging
        out["offers_made"] = self._offers_made
        return out


__all__ = ["HybridAgent"]
