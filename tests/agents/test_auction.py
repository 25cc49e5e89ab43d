"""Sequential single-item auctions over a network."""

from __future__ import annotations

import pytest

from mrta.agents.auction import AuctionAgent
from mrta.agents.routing import RobotModel
from mrta.agents.runner import run_agents
from mrta.comm import Network
from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario
from mrta.objectives import CostEvaluator


def _run(spec: str, m: int = 8, seed: int = 2) -> tuple[list[AuctionAgent], CostEvaluator, bool]:
    problem = paper_scenario(m, seed=seed)
    ev = CostEvaluator(euclidean_costs(problem))
    agents = [AuctionAgent(RobotModel.of(ev, i), 3, reorder=False) for i in range(3)]
    report = run_agents(agents, Network(spec, ["r0", "r1", "r2"], problem.starts()))
    return agents, ev, report.converged


def _central_auction(ev: CostEvaluator) -> list[list[int]]:
    """The same auction run by one planner: each epoch, every robot that makes some task's
    lowest insertion bid wins the cheapest such task."""
    models = [RobotModel.of(ev, i) for i in range(ev.costs.num_robots)]
    paths: list[list[int]] = [[] for _ in models]
    left = set(range(ev.costs.num_tasks))
    while left:
        best = {
            j: min((mdl.best_insertion(paths[i], j)[0], i) for i, mdl in enumerate(models))
            for j in sorted(left)
        }
        awards: dict[int, tuple[float, int]] = {}
        for j, (bid, i) in best.items():
            if i not in awards or bid < awards[i][0]:
                awards[i] = (bid, j)
        for i, (_, j) in awards.items():
            paths[i].insert(models[i].best_insertion(paths[i], j)[1], j)
            left.remove(j)
    return paths


@pytest.mark.parametrize("spec", [None, "range=6,loss=0.3,seed=1", "range=6,delay=2"])
def test_auction_matches_the_central_auction_on_a_connected_graph(spec: str | None) -> None:
    """Connected, lossy or late: every agent agrees and the plan is the central auction's."""
    agents, ev, converged = _run(spec or "full")
    assert converged
    assert all(a.owner == agents[0].owner for a in agents)
    assert [a.route for a in agents] == _central_auction(ev)


def test_a_robot_out_of_range_auctions_alone() -> None:
    """r1 hears no one: it wins every task in its own auction; the others share theirs."""
    agents, _, converged = _run("range=4.5")
    assert converged
    assert sorted(agents[1].route) == list(range(8))
    assert sorted(agents[0].route + agents[2].route) == list(range(8))
