"""Smoke and error tests of the ``mrta`` command line (run in-process)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import run_mrta as run
from test_problem import BAD_FILES

from mrta.problem import read_instance


def test_generate_solve_evaluate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """generate -> solve --out --plot -> evaluate works end to end."""
    inst, plan, png = tmp_path / "i.json", tmp_path / "p.json", tmp_path / "r.png"
    code, out, _ = run(
        ["generate", "--scenario", "paper", "--tasks", "6", "--seed", "3", "--out", str(inst)],
        capsys,
    )
    assert code == 0 and "3 robots, 6 tasks" in out
    code, out, err = run(
        [
            "solve",
            str(inst),
            "--solver",
            "aco-paper",
            "--seed",
            "2",
            "--param",
            "ants=10",
            "--param",
            "iterations=20",
            "--out",
            str(plan),
            "--plot",
            str(png),
        ],
        capsys,
    )
    assert code == 0, err
    assert "robot" in out and "total" in out and "distance (m)" in out
    data = json.loads(plan.read_text())
    assert data["solver"] == "aco-paper" and data["seed"] == 2
    assert data["params"]["ants"] == 10
    assert png.stat().st_size > 10_000
    code, out, _ = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 0
    assert f"{data['total_distance']:.2f}" in out


def test_generate_fleet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The fleet scenario writes speeds, skills and service times that read back the same."""
    out_file = tmp_path / "f.json"
    argv = [
        "generate",
        "--scenario",
        "fleet",
        "--tasks",
        "9",
        "--seed",
        "2",
        "--out",
        str(out_file),
    ]
    code, _, _ = run(argv, capsys)
    assert code == 0
    from mrta.generate import fleet_scenario

    assert read_instance(out_file) == fleet_scenario(4, 9, 2)
    code, _, err = run(["generate", "--scenario", "fleet", "--map", "default"], capsys)
    assert code == 2 and "--map applies to --scenario paper only" in err


def test_generate_random(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The random scenario honours robots, tasks and area."""
    out_file = tmp_path / "r.json"
    code, _, _ = run(
        [
            "generate",
            "--scenario",
            "random",
            "--robots",
            "4",
            "--tasks",
            "7",
            "--width",
            "30",
            "--height",
            "5",
            "--seed",
            "1",
            "--out",
            str(out_file),
        ],
        capsys,
    )
    assert code == 0
    p = read_instance(out_file)
    assert (p.num_robots, p.num_tasks) == (4, 7)
    assert max(t.pickup[0] for t in p.tasks) <= 30 and max(t.pickup[1] for t in p.tasks) <= 5


def test_demo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """mrta demo prints a table and writes the picture."""
    png = tmp_path / "demo.png"
    code, out, _ = run(["demo", "--plot", str(png)], capsys)
    assert code == 0
    assert "10 tasks" in out and "total" in out
    assert png.exists()


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_instance_exit_2(data_dir: Path, name: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Each bad instance gives exit 2 and one error line naming the defect."""
    code, _, err = run(["solve", str(data_dir / "bad" / name)], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrta: error: ")
    assert "Traceback" not in err
    for words in BAD_FILES[name]:
        assert words in lines[0]


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--param", "antz=3"], "unknown parameter 'antz'; valid parameters: ants=30"),
        (["--param", "ants=lots"], "'ants': 'lots' is not a valid int"),
        (["--param", "ants"], "NAME=VALUE"),
        (["--param", "rho=2"], "'rho' must lie in (0, 1), got 2.0; valid parameters: ants=30"),
        (["--seed", "-1"], "must be >= 0"),
        (["--time-limit", "1e400"], "must be a finite number"),
        (["--param", "ants=3", "--param", "ants=4"], "--param 'ants' is given twice"),
        (["--plot", "routes.xyz"], "unknown picture format 'xyz'"),
        (["--out", "/nonexistent-dir/p.json"], "does not exist"),
        (["--time-limit", "-1"], "must be a positive number"),
        (["--solver", "nope"], "invalid choice: 'nope'"),
        (["--seed", "x"], "'x' is not an integer"),
    ],
)
def test_bad_options_exit_2(
    data_dir: Path, extra: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad options and parameters give exit 2 with a clear message."""
    solver = [] if "--solver" in extra else ["--solver", "aco-paper"]
    code, _, err = run(["solve", str(data_dir / "good" / "paper5.json"), *solver, *extra], capsys)
    assert code == 2
    assert words in err
    assert "Traceback" not in err


def test_missing_instance_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A missing file is exit 2, naming the file."""
    code, _, err = run(["solve", str(tmp_path / "absent.json")], capsys)
    assert code == 2 and "absent.json" in err


def test_unknown_key_is_a_warning(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown top-level key warns on stderr and the solve still runs."""
    f = tmp_path / "i.json"
    f.write_text(
        json.dumps({"robots": [{"id": "r0", "start": [0, 0]}], "tasks": [], "comment": "x"})
    )
    code, _, err = run(["solve", str(f), "--solver", "aco-paper"], capsys)
    assert code == 0
    assert "mrta: warning:" in err and "'comment'" in err


def test_evaluate_rejects_bad_plan(
    tmp_path: Path, data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A plan that misses a task or names an unknown robot is exit 2."""
    inst = data_dir / "good" / "paper5.json"
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps({"routes": {"r0": ["t0", "t1"], "r9": ["t2", "t3", "t4"]}}))
    code, _, err = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 2 and "unknown robot 'r9'" in err
    plan.write_text(json.dumps({"routes": {"r0": ["t0", "t1"]}}))
    code, _, err = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 2 and "misses task(s) 't2', 't3', 't4'" in err
    plan.write_text("{oops")
    code, _, err = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 2 and "plan" in err and "not valid JSON" in err


def test_zero_tasks(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An instance without tasks gives an empty plan of distance 0."""
    code, out, _ = run(
        ["solve", str(data_dir / "good" / "no_tasks.json"), "--solver", "aco-paper"], capsys
    )
    assert code == 0 and "0.00" in out


def test_evaluate_refuses_another_instance_and_warns_on_a_wrong_total(
    tmp_path: Path, data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A plan of another instance is an error (as in simulate, export); a wrong total warns."""
    inst = data_dir / "good" / "paper5.json"
    plan = tmp_path / "p.json"
    routes = {"r0": ["t0", "t1", "t2", "t3", "t4"]}
    plan.write_text(json.dumps({"instance": "other", "routes": routes, "total_distance": 1.0}))
    code, _, err = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 2
    assert "made for instance 'other', not 'paper5'" in err
    plan.write_text(json.dumps({"instance": "paper5", "routes": routes, "total_distance": 1.0}))
    code, _, err = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 0
    assert "the plan file says total distance 1.0" in err


def test_plan_json_has_gap(
    tmp_path: Path, data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A proven-optimal MILP plan file carries lower bound and gap 0."""
    plan = tmp_path / "p.json"
    code, _, _ = run(
        ["solve", str(data_dir / "good" / "paper5.json"), "--solver", "milp", "--out", str(plan)],
        capsys,
    )
    assert code == 0
    data = json.loads(plan.read_text())
    assert data["status"] == "optimal" and data["gap"] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(
    ("limit", "age", "left"),
    [(20.0, 1.0, 18.0), (20.0, 5.0, 16.0), (0.1, 0.3, 0.08)],
    ids=["start-up-counted-and-kept", "at-most-a-tenth-each", "tiny-limit"],
)
def test_command_budget_counts_the_start_up_and_keeps_as_much_for_the_end(
    limit: float, age: float, left: float
) -> None:
    """The start-up so far is counted and kept again at the end, each <= 10 % of the limit."""
    import time

    from mrta.cli import command_budget

    budget = command_budget(limit, time.perf_counter() - age)
    assert budget.time_limit == limit
    assert left - 0.01 < budget.remaining() <= left
    in_process = command_budget(limit, None)  # mrta called from Python: from now, no reserve
    assert in_process.reserve == 0.0 and limit - 0.01 < in_process.remaining() <= limit
    assert command_budget(None, time.perf_counter() - age).remaining() == float("inf")


def test_solve_and_pareto_take_the_process_start(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``main(started=...)`` reaches the budget of ``solve`` and ``pareto``."""
    import mrta.cli

    seen: list[float | None] = []
    real = mrta.cli.command_budget

    def spy(limit: float | None, started: float | None, *rest: object) -> object:
        seen.append(started)
        return real(limit, started, *rest)  # type: ignore[arg-type]

    monkeypatch.setattr(mrta.cli, "command_budget", spy)
    paper5 = str(Path(__file__).parent / "data" / "good" / "paper5.json")
    assert mrta.cli.main(["solve", paper5, "--time-limit", "1"], started=12.5) == 0
    assert mrta.cli.main(["pareto", paper5, "--time-limit", "5", "--points", "2"]) == 0
    assert seen == [12.5, None]
    capsys.readouterr()


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["makespan", "delivery"])
def test_solve_lilim_for_a_time_objective_writes_a_plan_evaluate_accepts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], objective: str
) -> None:
    """mrta solve lc101.txt --objective makespan|delivery plans the full model; evaluate agrees."""
    inst = Path(__file__).parent / "data" / "lilim" / "lc101.txt"
    plan = tmp_path / "p.json"
    argv = ["solve", str(inst), "--objective", objective, "--time-limit", "5", "--out", str(plan)]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    data = json.loads(plan.read_text())
    assert data["objective"]["name"] == objective
    code, out, err = run(["evaluate", str(inst), str(plan)], capsys)
    assert code == 0, err
    assert "plan is valid" in out
    assert f"{objective} {data['objective']['value']:.2f}" in out


def test_fewest_robots_on_a_capacity_one_instance(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--objective robots,distance`` on today's model: one robot does all 5 tasks (no
    window or shift bounds it), and the plan keeps today's format (task routes, no stops)."""
    inst, plan = tmp_path / "i.json", tmp_path / "p.json"
    run(["generate", "--scenario", "paper", "--tasks", "5", "--seed", "1", "--out", str(inst)],
        capsys)  # fmt: skip
    args = ["solve", str(inst), "--objective", "robots,distance", "--seed", "0", "--out"]
    code, _, err = run([*args, str(plan), "--param", "iterations=20"], capsys)
    assert code == 0, err
    data = json.loads(plan.read_text())
    assert sorted(len(r) for r in data["routes"].values()) == [0, 0, 5]
    assert "stops" not in json.dumps(data)
    code, out, _ = run(["evaluate", str(inst), str(plan), "--objective", "robots,distance"], capsys)
    assert code == 0 and "robots" in out
