"""Online decentralised policies (``cbba``, ``auction``, ``cbba-aco``): what each robot knows.

The dispatcher stays the record of what physically happened (which robot
holds which item); it does not plan for these policies. Planning is done by
the robots' agents (:mod:`mrta.agents`) over a :class:`~mrta.comm.Network`
recomputed from the robots' positions at every event, and each robot plans
only with what it knows:

- a task is announced by its pickup station to the robots within range of
  the pickup, at every event while it waits (so a robot driving by learns it);
  robots pass what they know on to everyone they can reach (gossip: the
  robots of one connected component share their knowledge);
- a robot learns that a task is taken when it picks it itself, when it
  reaches a pickup whose item is gone, or from any robot of its component
  that knows it (on reconnection);
- at each planning event, the agents of the working robots run the protocol
  to convergence (or ``max_rounds``) on the frame's open tasks that they
  know of. Two components that do not hear each other may both claim a
  task; a robot keeps driving to a task it believes open even when another
  took it out of its hearing, and learns at the pickup (a duplicate trip,
  whose metres are counted as wasted).

Figures per event (rounds, messages, bytes) and the duplicate trips are
reported in the dispatcher's metrics under ``decentral``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from mrta.comm import CommSpec, Network, components, parse_comm
from mrta.dispatch.policies import DECENTRAL_POLICIES as DECENTRAL_POLICIES
from mrta.errors import InputError

if TYPE_CHECKING:
    from mrta.dispatch.frame import Frame, Routes


Point = tuple[float, float]

#: Seconds after which a robot no longer counts a fleet-mate it has not heard of as at work
#: (when it places its listening post).
ALIVE_S = 60.0


@dataclass
class DecentralStats:
    """Counters of the protocol over a whole run."""

    events: int = 0
    rounds: list[int] = field(default_factory=list)
    messages: int = 0
    bytes: int = 0
    lost: int = 0
    not_converged: int = 0
    duplicate_trips: int = 0
    wasted_m: float = 0.0
    duplicates: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary."""
        rounds = self.rounds
        return {
            "planning_events": self.events,
            "rounds_per_event": float(np.mean(rounds)) if rounds else 0.0,
            "max_rounds_per_event": max(rounds, default=0),
            "messages": self.messages,
            "messages_per_event": self.messages / self.events if self.events else 0.0,
            "bytes": self.bytes,
            "lost_messages": self.lost,
            "events_not_converged": self.not_converged,
            "duplicate_trips": self.duplicate_trips,
            "wasted_m": self.wasted_m,
            "duplicates": list(self.duplicates),
        }


class DecentralPlanner:
    """The robots' knowledge and agents for one online run.

    Parameters
    ----------
    policy
        ``cbba``, ``auction`` or ``cbba-aco``.
    comm
        The communication model (spec string or :class:`~mrta.comm.CommSpec`).
    robot_ids
        The fleet.
    seed
        Seed of the agents' colonies and of the message losses.
    max_rounds
        Most protocol rounds per planning event.
    """

    def __init__(
        self,
        policy: str,
        comm: str | CommSpec | None,
        robot_ids: Sequence[str],
        *,
        seed: int = 0,
        max_rounds: int = 500,
    ) -> None:
        if policy not in DECENTRAL_POLICIES:
            raise ValueError(f"not a decentralised policy: {policy!r}")
        self.policy = policy
        self.spec = parse_comm(comm)
        self.robot_ids = list(robot_ids)
        self.seed = seed
        self.max_rounds = max_rounds
        #: Per robot, per task it knows of: ``(time of the news, open?)``; newer news wins.
        self.news: dict[str, dict[str, tuple[float, bool]]] = {r: {} for r in self.robot_ids}
        #: Pickup of each task as its station announced it (part of the news a robot holds).
        self.pickups: dict[str, Point] = {}
        #: Drop-off of each task, as announced with it.
        self.dropoffs: dict[str, Point] = {}
        #: Per robot, per fleet-mate: when it last heard of it at work (directly or by gossip).
        self.heard: dict[str, dict[str, float]] = {r: {} for r in self.robot_ids}
        #: Per robot, per task: the fleet-mate it last knew to have claimed it, and when.
        self.claims: dict[str, dict[str, tuple[str, float]]] = {r: {} for r in self.robot_ids}
        #: Per robot, per fleet-mate: when it learnt that the mate went down.
        self.down: dict[str, dict[str, float]] = {r: {} for r in self.robot_ids}
        self._groups: list[list[str]] = []
        self.stats = DecentralStats()
        self._round = 0
        self._network = Network(self.spec, self.robot_ids, np.zeros((len(self.robot_ids), 2)))

    def snapshot(self) -> dict[str, Any]:
        """What the robots know and the protocol's counters, as JSON-able data."""
        stats = self.stats
        return {
            "news": {r: {t: list(v) for t, v in n.items()} for r, n in self.news.items()},
            "pickups": {t: list(p) for t, p in self.pickups.items()},
            "dropoffs": {t: list(p) for t, p in self.dropoffs.items()},
            "heard": {r: dict(h) for r, h in self.heard.items()},
            "claims": {r: {t: list(c) for t, c in cl.items()} for r, cl in self.claims.items()},
            "down": {r: dict(d) for r, d in self.down.items()},
            "round": self._round,
            "rng": self._network._rng.bit_generator.state,
            "stats": {
                "events": stats.events,
                "rounds": list(stats.rounds),
                "messages": stats.messages,
                "bytes": stats.bytes,
                "lost": stats.lost,
                "not_converged": stats.not_converged,
                "duplicate_trips": stats.duplicate_trips,
                "wasted_m": stats.wasted_m,
                "duplicates": list(stats.duplicates),
            },
        }

    def restore(self, snap: Mapping[str, Any]) -> None:
        """Take up the state of :meth:`snapshot` (of a planner of the same robots)."""
        news = snap["news"]
        if sorted(news) != sorted(self.robot_ids):
            raise InputError(f"the decentral state is of robots {sorted(news)}")
        self.news = {
            r: {t: (float(v[0]), bool(v[1])) for t, v in news[r].items()} for r in self.robot_ids
        }
        self.pickups = {
            str(t): (float(p[0]), float(p[1])) for t, p in snap.get("pickups", {}).items()
        }
        self.dropoffs = {
            str(t): (float(p[0]), float(p[1])) for t, p in snap.get("dropoffs", {}).items()
        }
        claims = snap.get("claims", {})
        self.claims = {
            r: {str(t): (str(c[0]), float(c[1])) for t, c in claims.get(r, {}).items()}
            for r in self.robot_ids
        }
        down = snap.get("down", {})
        self.down = {
            r: {str(k): float(v) for k, v in down.get(r, {}).items()} for r in self.robot_ids
        }
        heard = snap.get("heard", {})
        self.heard = {
            r: {str(k): float(v) for k, v in heard.get(r, {}).items()} for r in self.robot_ids
        }
        self._round = int(snap["round"])
        self._network._rng.bit_generator.state = snap["rng"]
        self.stats = DecentralStats(**snap["stats"])

    # -- knowledge --------------------------------------------------------------

    def _adjacency(self, positions: Mapping[str, Point], now: float) -> np.ndarray:
        self._network.move([positions[r] for r in self.robot_ids])
        return self._network.adjacency(now)

    def _tell(self, robot_id: str, task_id: str, time: float, is_open: bool) -> None:
        old = self.news[robot_id].get(task_id)
        if old is None or time >= old[0]:
            self.news[robot_id][task_id] = (time, is_open)

    def announce(
        self,
        waiting: Mapping[str, Point],
        positions: Mapping[str, Point],
        now: float,
        dropoffs: Mapping[str, Point] | None = None,
    ) -> None:
        """Stations of waiting tasks (id -> pickup; and drop-off) tell the robots within range."""
        rng = self.spec.range_m
        for tid, pickup in waiting.items():
            self.pickups[tid] = (float(pickup[0]), float(pickup[1]))
            if dropoffs is not None and tid in dropoffs:
                d = dropoffs[tid]
                self.dropoffs[tid] = (float(d[0]), float(d[1]))
            for rid in self.robot_ids:
                if rng is None or math.dist(positions[rid], pickup) <= rng + 1e-12:
                    self._tell(rid, tid, now, True)

    def gossip(
        self, positions: Mapping[str, Point], now: float, working: Sequence[str]
    ) -> list[list[str]]:
        """Robots of one component share what they know; returns the components (ids)."""
        adj = self._adjacency(positions, now)
        alive = [self.robot_ids.index(r) for r in working]
        sub = adj[np.ix_(alive, alive)] if alive else np.zeros((0, 0), bool)
        groups = [[working[k] for k in comp] for comp in components(sub)] if alive else []
        for group in groups:
            merged: dict[str, tuple[float, bool]] = {}
            for r in group:
                for tid, item in self.news[r].items():
                    if tid not in merged or item[0] > merged[tid][0]:
                        merged[tid] = item
            for r in group:
                self.news[r] = dict(merged)
            # who is at work: the group hears each other now, and passes on what each heard
            seen = {k: max(self.heard[r].get(k, -math.inf) for r in group) for k in self.robot_ids}
            seen.update(dict.fromkeys(group, now))
            for r in group:
                self.heard[r] = {k: v for k, v in seen.items() if v > -math.inf}
            claims: dict[str, tuple[str, float]] = {}
            down: dict[str, float] = {}
            for r in group:
                for tid, c in self.claims[r].items():
                    if tid not in claims or c[1] > claims[tid][1]:
                        claims[tid] = c
                for k, t in self.down[r].items():
                    down[k] = max(down.get(k, -math.inf), t)
            for r in group:
                self.claims[r] = dict(claims)
                self.down[r] = dict(down)
        self._groups = groups
        return groups

    def robot_down(self, robot_id: str, positions: Mapping[str, Point], now: float) -> None:
        """``robot_id`` failed: the robots within range of it notice (its claims are void)."""
        rng = self.spec.range_m
        here = positions[robot_id]
        for r in self.robot_ids:
            if r != robot_id and (rng is None or math.dist(positions[r], here) <= rng + 1e-12):
                self.down[r][robot_id] = now

    def trusted_claim(self, robot_id: str, task_id: str, now: float) -> str | None:
        """The fleet-mate out of ``robot_id``'s hearing that it trusts to do ``task_id``, if any.

        A claim is trusted while its owner is not in the robot's group, was
        heard of at work within :data:`ALIVE_S` seconds, and is not known to
        have gone down since the claim.
        """
        c = self.claims[robot_id].get(task_id)
        if c is None or c[0] == robot_id:
            return None
        owner, at = c
        group = next((g for g in self._groups if robot_id in g), [robot_id])
        if owner in group:
            return None
        if now - self.heard[robot_id].get(owner, -math.inf) > ALIVE_S:
            return None
        if self.down[robot_id].get(owner, -math.inf) >= at:
            return None
        return owner

    def listen(
        self,
        waiting: Mapping[str, Point],
        positions: Mapping[str, Point],
        now: float,
        working: Sequence[str],
        dropoffs: Mapping[str, Point] | None = None,
    ) -> bool:
        """Announcements and gossip as robots move; True if a robot's view of open work changed."""
        before = {r: self._open_set(r) for r in working}
        self.announce(waiting, positions, now, dropoffs)
        self.gossip(positions, now, working)
        return any(self._open_set(r) != before[r] for r in working)

    def _open_set(self, robot_id: str) -> set[str]:
        return {t for t, (_, is_open) in self.news[robot_id].items() if is_open}

    def listening_post(self, robot_id: str, position: Point, now: float = 0.0) -> Point | None:
        """Where idle ``robot_id`` goes to hear of work; ``None``: stay where it is.

        The robot's own choice from what it knows: the box around the
        pickups and drop-offs it has heard of (the floor, as far as it knows) is cut into
        as many strips across its long side as it knows robots at work
        (itself, and those heard of in the last :data:`ALIVE_S` seconds),
        and the ``k``-th of them listens at the centre of strip ``k``. Idle
        robots so spread over the floor, each near the stations of its strip
        and within reach of its neighbours' strips; when a robot fails, the
        others share its strip out once they have not heard of it for a
        while. ``None`` if the robot knows of no pickup yet, or stands within
        a metre of its post already.
        """
        known = self.news[robot_id]
        seen = [self.pickups[t] for t in known if t in self.pickups]
        seen += [self.dropoffs[t] for t in known if t in self.dropoffs]
        if not seen:
            return None
        xs = [p[0] for p in seen]
        ys = [p[1] for p in seen]
        x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        heard = self.heard[robot_id]
        alive = [
            r for r in self.robot_ids if r == robot_id or now - heard.get(r, -math.inf) <= ALIVE_S
        ]
        n = len(alive)
        k = alive.index(robot_id)
        if x1 - x0 >= y1 - y0:
            post = (x0 + (k + 0.5) * (x1 - x0) / n, (y0 + y1) / 2)
        else:
            post = ((x0 + x1) / 2, y0 + (k + 0.5) * (y1 - y0) / n)
        return None if math.dist(position, post) <= 1.0 else post

    def learn_taken(self, robot_id: str, task_id: str, time: float) -> None:
        """``robot_id`` knows that ``task_id`` is taken (it picked it, or found it gone)."""
        self._tell(robot_id, task_id, time, False)

    def believes_open(self, robot_id: str, task_id: str) -> bool:
        """True if ``robot_id`` knows of ``task_id`` and not that it is taken."""
        item = self.news[robot_id].get(task_id)
        return item is not None and item[1]

    def record_duplicate(self, robot_id: str, task_id: str, wasted_m: float, time: float) -> None:
        """A robot reached a pickup whose item another robot had taken."""
        self.stats.duplicate_trips += 1
        self.stats.wasted_m += wasted_m
        self.stats.duplicates.append(
            {"robot": robot_id, "task": task_id, "time": time, "wasted_m": wasted_m}
        )
        self.learn_taken(robot_id, task_id, time)

    # -- planning ---------------------------------------------------------------

    def plan(self, frame: Frame, positions: Mapping[str, Point], now: float) -> Routes:
        """Each working robot's route over the frame's tasks it knows, by the protocol."""
        from mrta.agents.routing import RobotModel
        from mrta.agents.runner import run_agents

        ids = list(frame.robot_ids)
        n = len(ids)
        ev = frame.evaluator
        col = {t: j for j, t in enumerate(frame.task_ids)}
        agents = []
        for i, rid in enumerate(ids):
            model = RobotModel.of(ev, i)
            mask = np.zeros(frame.num_tasks, dtype=bool)
            for t, (_, is_open) in self.news[rid].items():
                if is_open and t in col and self.trusted_claim(rid, t, now) is None:
                    mask[col[t]] = True
            model = _with_allowed(model, model.allowed & mask)
            agents.append(self._agent(model, n))
        # a fresh draw of losses per event, reproducible from the spec's seed
        spec = replace(self.spec, seed=(self.spec.seed + 7919 * self._round) % (2**31 - 1))
        net = Network(spec, ids, [positions[r] for r in ids])
        start = self._round
        report = run_agents(
            agents,
            net,
            max_rounds=self.max_rounds,
            start_round=start,
            time_s=lambda r: now,
        )
        self._round += report.rounds
        # what each group agreed on: its members now know who claimed which task
        owner = {frame.task_ids[j]: ids[i] for i, r in enumerate(report.routes) for j in r}
        for group in self._groups or [ids]:
            members = set(group)
            for r in group:
                if r not in self.claims:
                    continue
                mine = self.claims[r]
                for tid in [t for t, c in mine.items() if c[0] in members]:
                    del mine[tid]  # re-planned by the group: its new claims below
                for tid, who in owner.items():
                    if who in members:
                        mine[tid] = (who, now)
        self.stats.events += 1
        self.stats.rounds.append(report.rounds)
        self.stats.messages += report.messages
        self.stats.bytes += report.bytes
        self.stats.lost += report.lost
        self.stats.not_converged += not report.converged
        return [list(r) for r in report.routes]

    def _agent(self, model: Any, n: int) -> Any:
        patience = self.spec.delay + 3
        if self.policy == "cbba":
            from mrta.agents.cbba import CBBAAgent

            return CBBAAgent(model, n, patience=patience)
        if self.policy == "auction":
            from mrta.agents.auction import AuctionAgent

            return AuctionAgent(model, n, patience=patience)
        from mrta.agents.hybrid import HybridAgent

        return HybridAgent(model, n, seed=self.seed, colony_iterations=40, patience=patience)


def _with_allowed(model: Any, allowed: np.ndarray) -> Any:
    """``model`` that may do only the tasks of ``allowed``."""
    return replace(model, allowed=allowed)


__all__ = ["DECENTRAL_POLICIES", "DecentralPlanner", "DecentralStats"]
