"""CBBA: each rule of the consensus table, the known pitfalls, and whole runs."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mrta.agents.cbba import LEAVE, RESET, UPDATE, CBBAAgent, decide, outbids
from mrta.agents.routing import RobotModel
from mrta.agents.runner import run_agents
from mrta.comm import Network
from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import paper_scenario, random_scenario
from mrta.objectives import CostEvaluator

RECV, K, M, N = 1, 2, 3, 4  # receiver, sender, a third and a fourth agent
OLD, NEW = 3, 7


def stamps(
    k_on_m: int | None = None,
    i_on_m: int | None = None,
    k_on_n: int | None = None,
    i_on_n: int | None = None,
) -> tuple[list[int | None], list[int | None]]:
    """Timestamp vectors (5 agents) of sender and receiver for agents m and n."""
    s_k: list[int | None] = [None, None, 9, k_on_m, k_on_n]
    s_i: list[int | None] = [None, 9, 8, i_on_m, i_on_n]
    return s_k, s_i


# (sender's winner, receiver's winner, sender's bid, receiver's bid, stamps, action)
TABLE = [
    # sender k thinks k wins
    (K, RECV, 2.0, 5.0, stamps(), UPDATE),
    (K, RECV, 6.0, 5.0, stamps(), LEAVE),
    (K, K, 6.0, 5.0, stamps(), UPDATE),
    (K, M, 6.0, 5.0, stamps(NEW, OLD), UPDATE),
    (K, M, 2.0, 5.0, stamps(OLD, NEW), UPDATE),
    (K, M, 6.0, 5.0, stamps(OLD, NEW), LEAVE),
    (K, None, 6.0, None, stamps(), UPDATE),
    # k thinks i wins
    (RECV, RECV, 5.0, 5.0, stamps(), LEAVE),
    (RECV, K, 5.0, 6.0, stamps(), RESET),
    (RECV, M, 5.0, 6.0, stamps(NEW, OLD), RESET),
    (RECV, M, 5.0, 6.0, stamps(OLD, NEW), LEAVE),
    (RECV, None, 5.0, None, stamps(), LEAVE),
    # k thinks a third agent m wins
    (M, RECV, 2.0, 5.0, stamps(NEW, OLD), UPDATE),
    (M, RECV, 6.0, 5.0, stamps(NEW, OLD), LEAVE),
    (M, RECV, 2.0, 5.0, stamps(OLD, NEW), LEAVE),
    (M, K, 2.0, 5.0, stamps(NEW, OLD), UPDATE),
    (M, K, 2.0, 5.0, stamps(OLD, NEW), RESET),
    (M, M, 2.0, 2.0, stamps(NEW, OLD), UPDATE),
    (M, M, 2.0, 2.0, stamps(OLD, NEW), LEAVE),
    (M, N, 6.0, 5.0, stamps(NEW, OLD, NEW, OLD), UPDATE),
    (M, N, 2.0, 5.0, stamps(NEW, OLD, OLD, NEW), UPDATE),
    (M, N, 6.0, 5.0, stamps(OLD, NEW, NEW, OLD), RESET),
    (M, N, 6.0, 5.0, stamps(NEW, OLD, OLD, NEW), LEAVE),
    (M, None, 2.0, None, stamps(NEW, OLD), UPDATE),
    (M, None, 2.0, None, stamps(OLD, NEW), LEAVE),
    # k knows no winner
    (None, RECV, None, 5.0, stamps(), LEAVE),
    (None, K, None, 5.0, stamps(), UPDATE),
    (None, M, None, 5.0, stamps(NEW, OLD), UPDATE),
    (None, M, None, 5.0, stamps(OLD, NEW), LEAVE),
    (None, None, None, None, stamps(), LEAVE),
]


@pytest.mark.parametrize(("z_k", "z_i", "y_k", "y_i", "s", "action"), TABLE)
def test_each_rule_of_the_consensus_table(
    z_k: int | None,
    z_i: int | None,
    y_k: float | None,
    y_i: float | None,
    s: tuple[list[int | None], list[int | None]],
    action: str,
) -> None:
    """Every cell of Table 1 (Choi et al. 2009) gives its action on its own."""
    assert decide(RECV, K, z_k, y_k, z_i, y_i, s[0], s[1]) == action


def test_robot_zero_is_a_winner_not_no_winner() -> None:
    """Robot 0 winning differs from no winner (the '0 means none' trap)."""
    s_k, s_i = [5, 5, None], [4, 5, None]
    # receiver 1 believes robot 0 wins; sender 0 says it wins: update, not 'no winner'
    assert decide(1, 0, 0, 3.0, None, None, s_k, s_i) == UPDATE
    # sender 0 says no one wins while receiver believes 0: update to no winner
    assert decide(1, 0, None, None, 0, 3.0, s_k, s_i) == UPDATE
    assert outbids(3.0, 0, None, None) and not outbids(None, None, 3.0, 0)


def test_equal_bids_go_to_the_lower_index() -> None:
    """Ties are broken by robot index, in both directions."""
    assert outbids(2.0, 0, 2.0, 1) and not outbids(2.0, 1, 2.0, 0)
    assert outbids(2.0, 1, 2.0 + 1e-12, 0) is False  # within tolerance: a tie


def _model(problem_seed: int = 0, m: int = 6, n: int = 3) -> tuple[CostEvaluator, list[RobotModel]]:
    problem = random_scenario(n, m, 10.0, 15.0, problem_seed)
    ev = CostEvaluator(euclidean_costs(problem))
    return ev, [RobotModel.of(ev, i) for i in range(n)]


def test_agents_start_with_no_winner_anywhere() -> None:
    """A fresh agent believes no one wins anything, itself included."""
    _, models = _model()
    agent = CBBAAgent(models[0], 3)
    assert agent.z == [None] * 6 and agent.y == [None] * 6 and agent.bundle == []


def test_timestamps_are_merged_after_the_rules() -> None:
    """The rule sees the receiver's old stamp on m: fresher news of m from k wins."""
    _, models = _model(m=1, n=3)
    agent = CBBAAgent(models[0], 3)
    agent.z, agent.y, agent.s = [2], [1.0], [0, None, 3]
    # sender 1 claims the task with a worse bid but heard from robot 2 later (round 7)
    msg = {"type": "cbba", "from": 1, "z": [1], "y": [5.0], "s": [None, 8, 7], "acks": []}
    agent.receive(msg)
    assert agent.z == [1] and agent.y == [5.0]
    assert agent.s == [0, 8, 7]


def test_release_drops_everything_after_the_first_outbid_task() -> None:
    """Outbid on the 2nd bundle task: it and later ones leave; later ones are reset."""
    _, models = _model(m=4)
    agent = CBBAAgent(models[0], 3)
    agent.bundle = [3, 1, 0, 2]
    agent.path = [0, 1, 2, 3]
    agent.z = [0, 2, 0, 0]
    agent.y = [4.0, 1.0, 5.0, 3.0]
    agent.release()
    assert agent.bundle == [3]
    assert agent.path == [3]
    assert agent.z == [None, 2, None, 0] and agent.y == [None, 1.0, None, 3.0]


def test_path_is_the_insertion_order_not_the_bundle_order() -> None:
    """The path keeps each task where its insertion was cheapest."""
    # one robot at 0; tasks on a line: the far one is cheapest last but bid first? no:
    # tasks 0 (at 10 m) and 1 (at 1 m): 1 is added first, 0 after it; then 2 (at 5 m)
    # is inserted between them, which bundle order (1, 0, 2) would put last.
    pts = [10.0, 1.0, 5.0]
    S = np.array([pts])
    T = np.array([[abs(a - b) for b in pts] for a in pts])
    ev = CostEvaluator(CostMatrices(S, T, np.zeros(3)))
    agent = CBBAAgent(RobotModel.of(ev, 0), 1, reorder=False)
    agent.step(0, [])
    assert agent.bundle == [1, 2, 0] or agent.bundle[0] == 1
    assert agent.path == [1, 2, 0]


def test_bids_never_fall_as_the_bundle_grows() -> None:
    """Warped bids are non-decreasing along the bundle (the convergence condition)."""
    for objective in ("distance", "makespan", "delivery"):
        problem = paper_scenario(10, seed=2)
        ev = CostEvaluator(euclidean_costs(problem), objective)
        agent = CBBAAgent(RobotModel.of(ev, 0), 3)
        agent.step(0, [])
        bids = [agent.y[j] for j in agent.bundle]
        assert len(bids) == 10
        assert all(a <= b for a, b in itertools.pairwise(bids))  # type: ignore[operator]


def _brute_force(ev: CostEvaluator) -> float:
    """The optimum of a tiny instance by trying every assignment and order."""
    n, m = ev.costs.num_robots, ev.costs.num_tasks
    best = math.inf
    for perm in itertools.permutations(range(m)):
        for cuts in itertools.product(range(n), repeat=m):
            routes: list[list[int]] = [[] for _ in range(n)]
            for j, r in zip(perm, cuts, strict=True):
                routes[r].append(j)
            best = min(best, ev.value(routes))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_full_network_plan_is_valid_and_near_brute_force(seed: int) -> None:
    """Full network: every task claimed once, never below the optimum, within 30 % of it."""
    problem = random_scenario(2, 5, 10.0, 15.0, seed)
    ev = CostEvaluator(euclidean_costs(problem))
    agents = [CBBAAgent(RobotModel.of(ev, i), 2) for i in range(2)]
    report = run_agents(agents, Network(None, ["a", "b"], problem.starts()))
    assert report.converged
    routes = [a.route for a in agents]
    assert sorted(j for r in routes for j in r) == list(range(5))
    assert agents[0].z == agents[1].z
    best = _brute_force(ev)
    assert best - 1e-9 <= ev.value(routes) <= 1.3 * best


def test_no_convergence_while_tables_differ_on_a_multi_hop_graph() -> None:
    """On a 4-robot line with delays, no agent declares convergence before all agree."""
    problem = random_scenario(4, 8, 10.0, 15.0, 5)
    ev = CostEvaluator(euclidean_costs(problem))
    agents = [CBBAAgent(RobotModel.of(ev, i), 4, patience=4) for i in range(4)]
    line = [(0.0, 0.0), (5.0, 0.0), (10.0, 0.0), (15.0, 0.0)]
    net = Network("range=5.5,delay=1", ["a", "b", "c", "d"], line)
    for r in range(200):
        inbox = net.deliver(r)
        out = [a.step(r, inbox[i]) for i, a in enumerate(agents)]
        net.send(r, float(r), out)
        tables = {(tuple(a.z), tuple(a.y)) for a in agents}
        for a in agents:
            if a.converged:
                assert len(tables) == 1, f"agent {a.me} converged in round {r} before agreement"
        if all(a.converged for a in agents):
            break
    assert all(a.converged for a in agents)
    claimed = sorted(j for a in agents for j in a.bundle)
    assert claimed == list(range(8))
