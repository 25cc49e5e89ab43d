"""cbba-aco: CBBA, then each robot's colony and exchanges between neighbours."""

from __future__ import annotations

from mrta.agents.hybrid import HybridAgent
from mrta.agents.routing import RobotModel
from mrta.agents.runner import run_agents
from mrta.comm import Network
from mrta.costs import euclidean_costs
from mrta.generate import paper_scenario
from mrta.objectives import CostEvaluator


def _run(spec: str, m: int, seed: int = 0) -> tuple[list[HybridAgent], CostEvaluator, bool]:
    problem = paper_scenario(m, seed=seed)
    ev = CostEvaluator(euclidean_costs(problem))
    agents = [
        HybridAgent(RobotModel.of(ev, i), 3, seed=1, colony_iterations=40, patience=4)
        for i in range(3)
    ]
    report = run_agents(agents, Network(spec, ["r0", "r1", "r2"], problem.starts()))
    return agents, ev, report.converged


def test_exchanges_improve_on_cbba_and_keep_every_task_once() -> None:
    """After CBBA, pair exchanges lower the plan's value; each task stays on one robot."""
    from mrta.agents.cbba import CBBAAgent

    problem = paper_scenario(10, seed=6)
    ev = CostEvaluator(euclidean_costs(problem))
    plain = [CBBAAgent(RobotModel.of(ev, i), 3) for i in range(3)]
    run_agents(plain, Network(None, ["r0", "r1", "r2"], problem.starts()))
    agents, ev, converged = _run("full", 10, seed=6)
    assert converged
    routes = [a.route for a in agents]
    assert sorted(j for r in routes for j in r) == list(range(10))
    assert all(a.exchanging for a in agents)
    assert ev.value(routes) <= ev.value([a.route for a in plain]) + 1e-9
    assert all(a.z == agents[0].z and a.ver == agents[0].ver for a in agents)


def test_lossy_line_graph_converges_without_conflicts() -> None:
    """On the line r1 - r0 - r2 with 30 % loss, the records still agree at the end."""
    agents, _, converged = _run("range=6,loss=0.3,seed=2", 12, seed=3)
    assert converged
    claimed = sorted(j for a in agents for j in a.route)
    assert claimed == list(range(12))
