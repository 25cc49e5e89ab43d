"""cbba, auction and cbba-aco as solvers: objectives, networks, the decentral block."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrta.comm import CommSpec, Partition
from mrta.errors import InputError
from mrta.generate import paper_scenario
from mrta.problem import Problem, Robot, Task, problem_to_dict
from mrta.result import solve
from tests.helpers import run_cli

DECENTRAL = ["cbba", "auction", "cbba-aco"]
QUICK = {"cbba-aco": {"colony_iterations": 30}}
KEYS = {"rounds", "messages", "bytes", "converged", "conflicts", "diameter"}


@pytest.mark.parametrize("name", DECENTRAL)
def test_full_network_block(name: str) -> None:
    """Full network: converged, no conflicts, diameter 1, messages counted."""
    result = solve(paper_scenario(8, seed=1), name, params=QUICK.get(name))
    block = result.decentral
    assert block is not None and set(block) >= KEYS
    assert block["converged"] and block["conflicts"] == 0 and block["diameter"] == 1
    assert block["messages"] > 0 and block["bytes"] > block["messages"]
    assert "rounds" in result.summary()


@pytest.mark.parametrize("name", DECENTRAL)
@pytest.mark.parametrize("objective", ["makespan", "delivery"])
def test_time_objectives_are_honoured(name: str, objective: str) -> None:
    """Planned for a time objective, the plan scores no worse on it than the distance plan."""
    problem = paper_scenario(10, seed=3)
    by_time = solve(problem, name, objective=objective, params=QUICK.get(name))
    by_dist = solve(problem, name, params=QUICK.get(name))
    score = "makespan" if objective == "makespan" else "total_delivery_time"
    assert getattr(by_time.evaluation, score) <= getattr(by_dist.evaluation, score) + 1e-6
    assert by_time.decentral is not None and by_time.decentral["converged"]


@pytest.mark.parametrize("name", DECENTRAL)
def test_skills_speeds_and_service_times(name: str) -> None:
    """Only a robot with the skill takes the heavy task; services and speeds are priced."""
    robots = (
        Robot("r0", (0, 0), speed=0.5, skills=("lift",)),
        Robot("r1", (5, 0), speed=1.0),
    )
    tasks = tuple(
        Task(f"t{k}", (k, 1.0), (k, 3.0), skills=("lift",) if k == 2 else (), pickup_service=2.0)
        for k in range(5)
    )
    result = solve(Problem(robots, tasks), name, objective="makespan", params=QUICK.get(name))
    assert "t2" in result.plan.route("r0")
    assert result.evaluation.makespan > 0


@pytest.mark.parametrize("name", DECENTRAL)
def test_line_graph_with_loss_converges_within_the_round_bound(name: str) -> None:
    """20 tasks, D = 2, loss 0.3: converged, no conflicts, within 20 D + D + 2 rounds."""
    result = solve(
        paper_scenario(20, seed=4), name, comm="range=6,loss=0.3,seed=1", params=QUICK.get(name)
    )
    block = result.decentral
    assert block is not None
    assert block["diameter"] == 2 and block["converged"] and block["conflicts"] == 0
    assert block["rounds"] <= 20 * 2 + 2 + 2


def test_auction_parts_that_closed_epochs_apart_merge_to_one_table() -> None:
    """An end of the line unheard for the first rounds auctions alone; the tables then merge."""
    # on this seed r0 loses its first messages and the two parts each give out all 20 tasks
    result = solve(paper_scenario(20, seed=25), "auction", comm="range=6,loss=0.3,seed=25")
    block = result.decentral
    assert block is not None
    assert block["converged"] and block["conflicts"] == 0
    assert sorted(t for r in result.plan.routes.values() for t in r) == sorted(
        t.id for t in paper_scenario(20, seed=25).tasks
    )


@pytest.mark.parametrize("name", DECENTRAL)
def test_robot_out_of_everyones_range_plans_alone(name: str) -> None:
    """r1 hears no one: it claims tasks on its own; the overlaps are reported and resolved."""
    problem = paper_scenario(6, seed=2)
    result = solve(problem, name, comm="range=4.5", params=QUICK.get(name))
    block = result.decentral
    assert block is not None and block["components"] == 2
    assert block["conflicts"] > 0 and len(block["resolved"]) == block["conflicts"]
    assert all("r1" in e["claimed_by"] for e in block["resolved"])
    done = sorted(t for r in result.plan.routes.values() for t in r)
    assert done == sorted(t.id for t in problem.tasks)


def test_partition_splits_then_heals() -> None:
    """A partition over the first rounds only: the run still ends agreed."""
    part = Partition(0, 3, (("r0",), ("r1", "r2")))
    result = solve(paper_scenario(8, seed=5), "cbba", comm=CommSpec(partitions=(part,)))
    assert result.decentral is not None
    assert result.decentral["converged"] and result.decentral["conflicts"] == 0


def test_comm_is_refused_for_a_central_solver() -> None:
    """A network given to a central solver is an error naming the decentralised ones."""
    with pytest.raises(InputError, match=r"decentralised solvers \(cbba, auction, cbba-aco\)"):
        solve(paper_scenario(3, seed=0), "greedy", comm="range=5")


def test_cli_comm_and_instance_partitions(tmp_path: Path) -> None:
    """`mrta solve --comm` writes the decentral block; the instance's partitions apply."""
    data = problem_to_dict(paper_scenario(6, seed=1))
    data["partitions"] = [{"from": 0, "to": 1e9, "groups": [["r1"], ["r0", "r2"]]}]
    inst = tmp_path / "inst.json"
    inst.write_text(json.dumps(data))
    out = tmp_path / "plan.json"
    assert (
        run_cli(["solve", str(inst), "--solver", "cbba", "--comm", "loss=0.1", "--out", str(out)])
        == 0
    )
    block = json.loads(out.read_text())["decentral"]
    assert block["components"] == 2 and block["conflicts"] > 0
    assert run_cli(["solve", str(inst), "--solver", "aco", "--comm", "range=5"]) == 2
    assert run_cli(["solve", str(inst), "--solver", "cbba", "--comm", "loss=2"]) == 2
