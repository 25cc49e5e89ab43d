"""Run agents round by round over a :class:`~mrta.comm.Network`, in one process or many.

The runner is the radio, not a planner: each round it hands every agent the
messages the network delivers to it, collects what the agents send and puts
it on the air. It reads nothing of an agent but its outbox, its
``converged`` flag and, at the end, its route. :class:`AgentProcess` runs an
agent in a process of its own, behind a pipe, to show that the agents share
no memory.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from mrta.agents.protocol import Message
from mrta.comm import Network, components


class Agent(Protocol):
    """What the runner needs of an agent."""

    def step(self, round_index: int, inbox: Sequence[Message]) -> list[Message]:
        """One round: read ``inbox``, return the messages to send."""
        ...  # pragma: no cover - protocol

    @property
    def converged(self) -> bool:
        """True once the agent has detected that the allocation has settled."""
        ...  # pragma: no cover - protocol

    @property
    def route(self) -> list[int]:
        """The robot's tasks in driving order."""
        ...  # pragma: no cover - protocol


@dataclass
class RunReport:
    """What a run of the protocol cost and how it ended.

    Attributes
    ----------
    rounds
        Rounds run.
    messages, bytes, lost
        Directed messages put on the air, their JSON bytes, and how many were dropped.
    converged
        True if every agent detected convergence (each in its own component).
    diameter
        Largest diameter (hops) the graph had during the run.
    components
        Number of connected components at the start.
    routes
        Each agent's route at the end.
    converged_round
        Per agent, the first round from which it stayed converged (None: never).
    """

    rounds: int
    messages: int
    bytes: int
    lost: int
    converged: bool
    diameter: int
    components: int
    routes: list[list[int]]
    converged_round: list[int | None] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The counters as JSON-able data."""
        return {
            "rounds": self.rounds,
            "messages": self.messages,
            "bytes": self.bytes,
            "lost": self.lost,
            "converged": self.converged,
            "diameter": self.diameter,
            "components": self.components,
        }


def run_agents(
    agents: Sequence[Agent],
    network: Network,
    *,
    max_rounds: int = 1000,
    start_round: int = 0,
    time_s: Callable[[int], float] | None = None,
    should_stop: Callable[[], bool] | None = None,
    on_round: Callable[[int], None] | None = None,
) -> RunReport:
    """Run ``agents`` until all have converged or ``max_rounds`` have passed.

    Parameters
    ----------
    agents
        One per robot, in the network's robot order.
    network
        Who hears whom.
    max_rounds
        Most rounds to run.
    start_round
        Index of the first round (online runs continue their count).
    time_s
        Time (s) of a round, for scheduled partitions (default:
        ``round * network.spec.round_s``).
    should_stop
        Called after each round; True ends the run early (a time limit).
    on_round
        Called after each round with its index (a progress bar).
    """
    if len(agents) != network.num_robots:
        raise ValueError(f"{len(agents)} agents for {network.num_robots} robots")
    clock = time_s or (lambda r: r * network.spec.round_s)
    msgs0, bytes0, lost0 = network.num_messages, network.num_bytes, network.num_lost
    network.max_diameter = 0
    num_components = len(components(network.adjacency(clock(start_round))))
    first: list[int | None] = [None] * len(agents)
    rounds = 0
    done = False
    for r in range(start_round, start_round + max_rounds):
        inbox = network.deliver(r)
        outbox = [a.step(r, inbox[i]) for i, a in enumerate(agents)]
        network.send(r, clock(r), outbox)
        rounds += 1
        flags = [a.converged for a in agents]
        for i, f in enumerate(flags):
            if not f:
                first[i] = None
            elif first[i] is None:
                first[i] = r
        if on_round is not None:
            on_round(r)
        if all(flags):
            done = True
            break
        if should_stop is not None and should_stop():
            break
    return RunReport(
        rounds=rounds,
        messages=network.num_messages - msgs0,
        bytes=network.num_bytes - bytes0,
        lost=network.num_lost - lost0,
        converged=done,
        diameter=network.max_diameter,
        components=num_components,
        routes=[list(a.route) for a in agents],
        converged_round=first,
    )


def _serve(conn: Any, agent: Any) -> None:
    """The loop of an agent's own process: a step per request, until told to stop."""
    while True:
        request = conn.recv()
        if request[0] == "step":
            out = agent.step(request[1], request[2])
            conn.send((out, agent.converged))
        elif request[0] == "route":
            conn.send(list(agent.route))
        else:
            conn.close()
            return


class AgentProcess:
    """An agent in a process of its own; the runner talks to it through a pipe only.

    Parameters
    ----------
    agent
        The agent (copied into the new process; this process keeps no handle on its state).
    method
        ``multiprocessing`` start method: ``"spawn"`` (a fresh interpreter,
        the agent pickled over) or ``"fork"`` (a copy of this process, faster).
    """

    def __init__(self, agent: Any, method: str = "spawn") -> None:
        ctx: Any = mp.get_context(method)
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, agent), daemon=True)
        self._proc.start()
        child.close()
        self._converged = False

    @property
    def pid(self) -> int | None:
        """The agent's process id."""
        pid: int | None = self._proc.pid
        return pid

    def step(self, round_index: int, inbox: Sequence[Message]) -> list[Message]:
        """Send the inbox to the process and wait for its outbox."""
        self._conn.send(("step", round_index, list(inbox)))
        out, self._converged = self._conn.recv()
        return list(out)

    @property
    def converged(self) -> bool:
        """The flag the process reported after its last step."""
        return self._converged

    @property
    def route(self) -> list[int]:
        """Ask the process for its route."""
        self._conn.send(("route",))
        return list(self._conn.recv())

    def close(self) -> None:
        """Stop the process."""
        with contextlib.suppress(BrokenPipeError, OSError):
            self._conn.send(("stop",))
        self._proc.join(timeout=10)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout=5)


__all__ = ["Agent", "AgentProcess", "RunReport", "run_agents"]
