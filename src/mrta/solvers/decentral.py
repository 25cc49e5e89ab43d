"""Decentralised solvers: ``cbba``, ``auction`` and ``cbba-aco`` as registry entries.

Each robot runs its own agent (:mod:`mrta.agents`) on its own rows of the
cost matrices; the agents talk only through a
:class:`~mrta.comm.Network` (the default hears everyone; ``mrta solve
--comm range=6,loss=0.1`` limits it). The solver collects the robots'
routes when the agents have converged and reports the price of the
protocol in :attr:`SolverOutput.decentral`: rounds, messages, bytes,
``converged``, ``conflicts`` (tasks claimed by more than one robot at the
end) and the graph's ``diameter``.

A robot that hears no one plans alone, so two parts of a split network may
both claim a task. The plan must do each task once, so such a task is kept
by the claimant that reaches its pickup first and dropped from the others;
a task that nobody claimed (its robots were all out of reach) is inserted
where it costs least. Both are listed under ``resolved``: the protocol did
not settle them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from mrta.agents.routing import RobotModel
from mrta.comm import FULL, Network
from mrta.costs import CostMatrices
from mrta.errors import InputError
from mrta.objectives import CostEvaluator
from mrta.solvers.base import (
    ALL_OBJECTIVES,
    Budget,
    SolverOutput,
    check_positive,
    default_evaluator,
)


@dataclass(frozen=True)
class DecentralParams:
    """Parameters of ``cbba`` and ``auction``.

    Parameters
    ----------
    max_rounds
        Most rounds of messages before the run is cut short (``converged`` is then false).
    reorder
        Each robot re-orders its final route with its own route search.
    """

    max_rounds: int = 2000
    reorder: bool = True

    def __post_init__(self) -> None:
        check_positive("max_rounds", self.max_rounds)
        if int(self.max_rounds) != self.max_rounds:
            raise InputError(f"parameter 'max_rounds' must be an integer, got {self.max_rounds}")


@dataclass(frozen=True)
class HybridParams:
    """Parameters of ``cbba-aco``.

    Parameters
    ----------
    max_rounds
        Most rounds of messages.
    colony_iterations
        Iterations of each robot's colony over its own route, and of the
        two-robot colony of an exchange between neighbours.
    exchange_timeout
        Rounds a robot waits for the answer to an exchange offer (at least
        the round trip, ``2 * delay + 3``, on a network with a delay).
    """

    max_rounds: int = 2000
    colony_iterations: int = 80
    exchange_timeout: int = 3

    def __post_init__(self) -> None:
        for name in ("max_rounds", "colony_iterations", "exchange_timeout"):
            check_positive(name, getattr(self, name))
            if int(getattr(self, name)) != getattr(self, name):
                raise InputError(
                    f"parameter {name!r} must be an integer, got {getattr(self, name)}"
                )


def full_network(num_robots: int) -> Network:
    """The default network of ``num_robots``: everyone hears everyone at once."""
    return Network(FULL, [f"r{i}" for i in range(num_robots)], np.zeros((num_robots, 2)))


def resolve_claims(
    evaluator: CostEvaluator, routes: list[list[int]]
) -> tuple[list[list[int]], list[dict[str, Any]], int]:
    """One claimant per task: ``(routes, what was resolved, number of conflicts)``.

    A task on several routes stays on the one that reaches its pickup first;
    a task on none is inserted where it raises the objective least.
    """
    m = evaluator.costs.num_tasks
    arrive = _arrivals(evaluator, routes)
    claim: dict[int, list[int]] = {}
    for i, r in enumerate(routes):
        for j in r:
            claim.setdefault(j, []).append(i)
    resolved: list[dict[str, Any]] = []
    conflicts = 0
    out = [list(r) for r in routes]
    for j in sorted(claim):
        who = claim[j]
        if len(who) < 2:
            continue
        conflicts += 1
        keep = min(who, key=lambda i: (arrive[i][j], i))
        for i in who:
            if i != keep:
                out[i].remove(j)
        resolved.append({"task": j, "claimed_by": who, "kept_by": keep})
    for j in range(m):
        if j in claim:
            continue
        best: tuple[float, int, int] | None = None
        for i in range(evaluator.costs.num_robots):
            if not evaluator.allowed[i, j]:
                continue
            model = RobotModel.of(evaluator, i)
            bid, pos, _ = model.best_insertion(out[i], j)
            if math.isfinite(bid) and (best is None or bid < best[0]):
                best = (bid, i, pos)
        if best is None:
            raise InputError(f"task {j} cannot be done by any robot")
        out[best[1]].insert(best[2], j)
        resolved.append({"task": j, "claimed_by": [], "kept_by": best[1]})
    return out, resolved, conflicts


def _arrivals(evaluator: CostEvaluator, routes: list[list[int]]) -> list[dict[int, float]]:
    """Per robot, its planned arrival time at each pickup of its own route."""
    out = []
    for i, r in enumerate(routes):
        model = RobotModel.of(evaluator, i)
        t = model.ready
        prev = -1
        times = {}
        for j in r:
            t += float(model.S[j] if prev < 0 else model.T[prev, j]) / model.speed
            times[j] = t
            t += float(model.task_time[j])
            prev = j
        out.append(times)
    return out


def run_decentral(
    make_agent: Callable[[RobotModel, int, int], Any],
    costs: CostMatrices,
    evaluator: CostEvaluator | None,
    budget: Budget,
    max_rounds: int,
    network: Network | None,
) -> SolverOutput:
    """Build one agent per robot, run them over ``network``, assemble the plan."""
    from mrta.agents.runner import run_agents

    evaluator = default_evaluator(costs, evaluator)
    n = costs.num_robots
    if network is None:
        network = full_network(n)
    if network.num_robots != n:
        raise InputError(f"the network has {network.num_robots} robots, the problem {n}")
    patience = network.spec.delay + 3  # agents know their link's latency bound
    agents = [make_agent(RobotModel.of(evaluator, i), n, patience) for i in range(n)]
    # (cbba-aco derives its exchange timeout from the same bound: patience = delay + 3)
    report = run_agents(
        agents,
        network,
        max_rounds=max_rounds,
        should_stop=budget.exhausted,
        on_round=lambda r: _report_progress(budget, evaluator, agents, r),
    )
    routes, resolved, conflicts = resolve_claims(evaluator, report.routes)
    block = report.to_dict()
    block["conflicts"] = conflicts
    block["resolved"] = resolved
    status = (
        "feasible" if report.converged else ("interrupted" if budget.exhausted() else "feasible")
    )
    if budget.exhausted() and not report.converged:
        status = "time_limit"
    return SolverOutput(
        routes=routes,
        cost=evaluator.value(routes),
        num_iterations=report.rounds,
        history=[],
        status=status,
        decentral=block,
    )


def _report_progress(budget: Budget, evaluator: CostEvaluator, agents: list[Any], r: int) -> None:
    """Every 10 rounds, the objective of the routes the robots hold now (claims may overlap)."""
    if r % 10 == 0:
        budget.report(r + 1, evaluator.value([a.current_route() for a in agents]))


AgentFactory = Callable[[RobotModel, int, int], Any]


class _DecentralSolver:
    """What the decentralised solvers share: ``solve`` runs one agent per robot over a network."""

    objectives: ClassVar[frozenset[str]] = ALL_OBJECTIVES
    is_decentral: ClassVar[bool] = True

    def agent_factory(self, params: Any, seed: int) -> AgentFactory:
        """``(model, robot index, patience) -> agent`` for ``params`` and ``seed``."""
        raise NotImplementedError

    def solve(
        self,
        costs: CostMatrices,
        params: Any,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator | None = None,
        initial: list[list[int]] | None = None,
        network: Network | None = None,
    ) -> SolverOutput:
        """Run the protocol over ``network`` (default: everyone hears everyone)."""
        return run_decentral(
            self.agent_factory(params, seed), costs, evaluator, budget, params.max_rounds, network
        )


class CBBA(_DecentralSolver):
    """Consensus-based bundle algorithm: one agent per robot, messages only."""

    name: ClassVar[str] = "cbba"
    Params: ClassVar[type[DecentralParams]] = DecentralParams
    is_stochastic: ClassVar[bool] = False

    def agent_factory(self, params: DecentralParams, seed: int) -> AgentFactory:
        """CBBA agents."""
        from mrta.agents.cbba import CBBAAgent

        return lambda model, n, p: CBBAAgent(model, n, reorder=params.reorder, patience=p)


class Auction(_DecentralSolver):
    """Sequential single-item auctions: each round the lowest insertion bid wins one task."""

    name: ClassVar[str] = "auction"
    Params: ClassVar[type[DecentralParams]] = DecentralParams
    is_stochastic: ClassVar[bool] = False

    def agent_factory(self, params: DecentralParams, seed: int) -> AgentFactory:
        """Auction agents."""
        from mrta.agents.auction import AuctionAgent

        # delay + 2: the least Quiescence allows; parts that closed epochs apart merge
        return lambda model, n, p: AuctionAgent(model, n, reorder=params.reorder, patience=p - 1)


class CBBAACO(_DecentralSolver):
    """CBBA on assignments, each robot's bids and order from its own colony, neighbour exchanges."""

    name: ClassVar[str] = "cbba-aco"
    Params: ClassVar[type[HybridParams]] = HybridParams
    is_stochastic: ClassVar[bool] = True

    def __init__(self) -> None:
        from mrta.solvers.aco import warm_up

        warm_up()

    def agent_factory(self, params: HybridParams, seed: int) -> AgentFactory:
        """Hybrid agents, each with its own colony."""
        from mrta.agents.hybrid import HybridAgent

        return lambda model, n, p: HybridAgent(
            model,
            n,
            patience=p,
            seed=seed,
            colony_iterations=params.colony_iterations,
            exchange_timeout=max(params.exchange_timeout, 2 * p - 3),
        )


__all__ = [
    "CBBA",
    "CBBAACO",
    "Auction",
    "DecentralParams",
    "HybridParams",
    "full_network",
    "resolve_claims",
    "run_decentral",
]
