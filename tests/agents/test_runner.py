"""Rounds over a network, and agents in processes of their own."""

from __future__ import annotations

import os

import pytest

from mrta.agents.cbba import CBBAAgent
from mrta.agents.routing import RobotModel
from mrta.agents.runner import AgentProcess, run_agents
from mrta.comm import Network
from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario
from mrta.objectives import CostEvaluator


def _agents(m: int = 8) -> tuple[list[CBBAAgent], Network]:
    problem = paper_scenario(m, seed=3)
    ev = CostEvaluator(euclidean_costs(problem))
    agents = [CBBAAgent(RobotModel.of(ev, i), 3) for i in range(3)]
    return agents, Network("range=6", ["r0", "r1", "r2"], problem.starts())


def test_report_counts_rounds_messages_and_diameter() -> None:
    """A line of 3: 4 directed messages a round, diameter 2, converged."""
    agents, net = _agents()
    report = run_agents(agents, net)
    assert report.converged and report.diameter == 2 and report.components == 1
    assert report.messages == 4 * report.rounds
    assert report.bytes == net.num_bytes > 0
    assert all(r is not None for r in report.converged_round)
    assert sorted(j for r in report.routes for j in r) == list(range(8))


def test_max_rounds_cuts_a_run_short() -> None:
    """Stopped after one round, the run has not converged."""
    agents, net = _agents()
    report = run_agents(agents, net, max_rounds=1)
    assert report.rounds == 1 and not report.converged


@pytest.mark.parametrize("method", ["fork", pytest.param("spawn", marks=pytest.mark.slow)])
def test_agents_in_their_own_processes_reach_the_same_plan(method: str) -> None:
    """Each agent in its own process (pipes only) ends where in-process agents end."""
    agents, net = _agents()
    expected = run_agents(agents, net).routes
    agents, net = _agents()
    procs = [AgentProcess(a, method) for a in agents]
    try:
        pids = {p.pid for p in procs}
        assert len(pids) == 3 and os.getpid() not in pids
        report = run_agents(procs, net)
    finally:
        for p in procs:
            p.close()
    assert report.converged
    assert report.routes == expected
    with pytest.raises(ValueError, match="2 agents for 3 robots"):
        run_agents(procs[:2], net)
