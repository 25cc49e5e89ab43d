"""Tests of ``mrta bench paper`` and :func:`mrta.bench.run_paper_bench`."""

from __future__ import annotations

import statistics
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import pytest
from helpers import fmt_mean_std as fmt
from helpers import read_csv, run_cli, table_cells
from PIL import Image

from mrta.bench import (
    BenchRow,
    instance_seed,
    read_results_csv,
    run_paper_bench,
    solver_seed,
    with_gaps,
)
from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError
from mrta.plan import Plan
from mrta.problem import Problem
from mrta.solvers import SOLVERS, Budget, SolverOutput

#: Solvers of the tiny CLI runs: the paper's ACO plus any baseline registered so far.
TINY_SOLVERS = [s for s in ("aco-paper", "pso", "milp", "greedy", "aco") if s in SOLVERS]


def tiny(out: Path, *extra: str) -> list[str]:
    """The tiny setting of the issue: sizes 3, runs 2."""
    return [
        "bench",
        "paper",
        "--sizes",
        "3",
        "--runs",
        "2",
        "--solvers",
        ",".join(TINY_SOLVERS),
        "--workers",
        "1",
        "--out",
        str(out),
        *extra,
    ]


@pytest.mark.slow
def test_tiny_bench_writes_csv_summary_and_plots(tmp_path: Path, capsys: Any) -> None:
    """Sizes 3, runs 2: CSV, summary and one PNG per size, and the tables match the CSV."""
    out = tmp_path / "bench"
    assert run_cli(tiny(out, "--sizes", "3,4")) == 0
    printed = capsys.readouterr()
    rows = read_csv(out / "results.csv")
    assert len(rows) == 2 * 2 * len(TINY_SOLVERS)
    for png in ("distance_boxplot_3_tasks.png", "distance_boxplot_4_tasks.png"):
        with Image.open(out / png) as img:
            assert img.format == "PNG" and img.size[0] > 100
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "mrta bench paper --sizes 3,4 --runs 2" in summary
    assert "bench paper" in printed.err  # the progress bar
    for text in (printed.out, summary):
        cells = table_cells(text)
        assert set(cells) == {(s, n) for s in ("3", "4") for n in TINY_SOLVERS}
        for (size, solver), cell in cells.items():
            mine = [r for r in rows if r["size"] == size and r["solver"] == solver]
            assert len(mine) == 2
            assert cell["Distance (m)"] == fmt([float(r["total_distance_m"]) for r in mine])
            assert cell["Travel time (s)"] == fmt([float(r["travel_time_s"]) for r in mine])
            assert cell["Makespan (s)"] == fmt([float(r["makespan_s"]) for r in mine])
            runtime = statistics.mean(float(r["runtime_s"]) for r in mine)
            assert cell["Runtime (s)"] == f"{runtime:.4f}"
            assert cell["Runs"] == "2"


def test_csv_records_seeds_and_consistent_times(tmp_path: Path) -> None:
    """Every row names its seeds; travel time = distance / 0.22 m/s, makespan <= it."""
    assert run_cli(tiny(tmp_path)) == 0
    for r in read_csv(tmp_path / "results.csv"):
        size, run = int(r["size"]), int(r["run"])
        assert int(r["instance_seed"]) == instance_seed(0, size, run)
        assert int(r["solver_seed"]) == solver_seed(0, size, run)
        assert r["instance"] == f"paper-3-s{r['instance_seed']}"
        dist, total_t = float(r["total_distance_m"]), float(r["travel_time_s"])
        assert total_t == pytest.approx(dist / 0.22)
        assert 0 < float(r["makespan_s"]) <= total_t + 1e-9


def test_same_seed_same_results(tmp_path: Path) -> None:
    """The same seed reproduces every column but runtime; another seed changes the instances."""

    def strip(path: Path) -> list[dict[str, str]]:
        return [{k: v for k, v in r.items() if k != "runtime_s"} for r in read_csv(path)]

    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert run_cli(tiny(a, "--seed", "7")) == 0
    assert run_cli(tiny(b, "--seed", "7")) == 0
    assert run_cli(tiny(c, "--seed", "8")) == 0
    assert strip(a / "results.csv") == strip(b / "results.csv")
    seeds_a = {r["instance_seed"] for r in strip(a / "results.csv")}
    seeds_c = {r["instance_seed"] for r in strip(c / "results.csv")}
    assert seeds_a.isdisjoint(seeds_c)


def test_two_workers_give_the_same_rows_as_one(tmp_path: Path) -> None:
    """Parallel processes change nothing but the runtimes."""
    kw: dict[str, Any] = {"sizes": [3, 4], "runs": 2, "solvers": ["aco-paper"], "seed": 3}
    one = run_paper_bench(workers=1, **kw)
    two = run_paper_bench(workers=2, **kw)
    assert [(r.size, r.run, r.solver) for r in two.rows] == [
        (3, 0, "aco-paper"),
        (3, 1, "aco-paper"),
        (4, 0, "aco-paper"),
        (4, 1, "aco-paper"),
    ]
    assert [r.total_distance_m for r in one.rows] == [r.total_distance_m for r in two.rows]


def sim_time(problem: Problem, plan: Plan) -> Mapping[str, float]:
    """A stand-in simulator hook: 10 s dwell per task plus straight driving."""
    from mrta.plan import evaluate

    ev = evaluate(problem, plan)
    return {"sim_time_s": ev.total_time + 10.0 * problem.num_tasks}


def test_evaluate_run_hook_adds_a_column(tmp_path: Path) -> None:
    """An evaluate_run hook's values land in the CSV and as a mean ± std table column."""
    res = run_paper_bench(
        sizes=[3], runs=2, solvers=["aco-paper"], out_dir=tmp_path, evaluate_run=sim_time
    )
    rows = read_csv(tmp_path / "results.csv")
    values = [float(r["sim_time_s"]) for r in rows]
    assert values == pytest.approx([float(r["travel_time_s"]) + 30.0 for r in rows])
    cells = table_cells(res.table())
    assert cells[("3", "aco-paper")]["Sim time (s)"] == fmt(values)  # the simulator's column
    assert "evaluate_run hook" in res.command


def extra_columns_hook(problem: Problem, plan: Plan) -> Mapping[str, float]:
    """A hook with a column of its own and one of the simulator's hidden ones."""
    return {"tasks_x2": 2.0 * problem.num_tasks, "sim_waiting_s": 1.0}


def test_custom_hook_columns_keep_their_names() -> None:
    """A custom column shows under its own name; the simulator's waiting column is not shown."""
    res = run_paper_bench(sizes=[3], runs=2, solvers=["aco-paper"], evaluate_run=extra_columns_hook)
    cells = table_cells(res.table())[("3", "aco-paper")]
    assert cells["tasks_x2"] == "6.00 ± 0.00"
    assert "sim_waiting_s" not in cells and all(r.extra["sim_waiting_s"] == 1.0 for r in res.rows)


def test_results_csv_round_trip(tmp_path: Path) -> None:
    """read_results_csv gives back the rows that were written."""
    res = run_paper_bench(sizes=[3], runs=2, solvers=["aco-paper"], out_dir=tmp_path)
    assert read_results_csv(tmp_path / "results.csv") == res.rows
    assert not (tmp_path / "gap_to_optimum.png").exists()  # no milp, no known gap


def test_gap_is_measured_against_the_proven_optimum() -> None:
    """with_gaps: 100 (d - opt) / opt where milp proved optimality, empty elsewhere."""

    def row(run: int, solver: str, dist: float, status: str = "feasible") -> BenchRow:
        return BenchRow(5, run, solver, "x", 1, 2, dist, dist / 0.22, 1.0, 0.1, status)

    rows = with_gaps(
        [
            row(0, "milp", 40.0, "optimal"),
            row(0, "aco-paper", 44.0),
            row(1, "milp", 50.0, "time_limit"),
            row(1, "aco-paper", 52.0),
        ]
    )
    assert [r.gap_to_opt_pct for r in rows] == [0.0, pytest.approx(10.0), None, None]


@pytest.mark.skipif("milp" not in SOLVERS, reason="milp solver not merged yet")
def test_milp_gap_column(tmp_path: Path) -> None:
    """With milp in the run: its gap is 0, no heuristic beats it, and the gap plot is drawn."""
    res = run_paper_bench(sizes=[4], runs=2, solvers=["aco-paper", "milp"], out_dir=tmp_path)
    assert (tmp_path / "gap_to_optimum.png").is_file()
    milp = [r for r in res.rows if r.solver == "milp"]
    assert all(r.status == "optimal" and r.gap_to_opt_pct == 0.0 for r in milp)
    for r in res.rows:
        assert r.gap_to_opt_pct is not None and r.gap_to_opt_pct >= 0.0
        assert r.gap_to_bound_pct == pytest.approx(r.gap_to_opt_pct)  # the bound is the optimum
    assert table_cells(res.table())[("4", "milp")]["Gap to bound (%)"] == "0.00"


@dataclass(frozen=True)
class _NoParams:
    """A solver without parameters."""


class _FailingSolver:
    """A registered solver that never finds a plan (as a MILP timing out empty)."""

    name: ClassVar[str] = "failing"
    Params: ClassVar[type[Any]] = _NoParams
    is_stochastic: ClassVar[bool] = False
    objectives: ClassVar[frozenset[str]] = frozenset({"distance"})

    def solve(
        self,
        costs: CostMatrices,
        params: Any,
        seed: int,
        budget: Budget,
        evaluator: Any = None,
        initial: Any = None,
    ) -> SolverOutput:
        """Always give up."""
        raise NoSolutionError("no plan within the time limit")


def test_any_registered_solver_and_failures_are_recorded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    """A solver registered later is accepted; its failed runs are rows with status error."""
    monkeypatch.setitem(SOLVERS, "failing", _FailingSolver)
    argv = ["bench", "paper", "--sizes", "3", "--runs", "2", "--solvers", "aco-paper,failing"]
    assert run_cli([*argv, "--workers", "1", "--out", str(tmp_path)]) == 0
    rows = read_csv(tmp_path / "results.csv")
    failed = [r for r in rows if r["solver"] == "failing"]
    assert [r["status"] for r in failed] == ["error", "error"]
    assert failed[0]["error"] == "no plan within the time limit"
    assert failed[0]["total_distance_m"] == ""
    cells = table_cells(capsys.readouterr().out)
    assert cells[("3", "failing")]["Runs"] == "0 (2 failed)"
    assert cells[("3", "aco-paper")]["p vs best"] == "best"


def test_param_and_time_limit_reach_the_solver(tmp_path: Path) -> None:
    """--param SOLVER.NAME=VALUE sets the solver's parameter (iterations show in the CSV)."""
    assert (
        run_cli(tiny(tmp_path, "--solvers", "aco-paper", "--param", "aco-paper.iterations=7")) == 0
    )
    rows = read_csv(tmp_path / "results.csv")
    assert {r["num_iterations"] for r in rows} == {"7"}
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert "--param aco-paper.iterations=7" in summary


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--sizes", "0"], "sizes must be >= 1"),
        (["--sizes", "3,x"], "expected comma-separated integers"),
        (["--sizes", "3,3"], "sizes repeat"),
        (["--runs", "0"], "must be >= 1"),
        (["--solvers", "aco-paper,nope"], "unknown solver 'nope'; choose from "),
        (["--solvers", "aco-paper,aco-paper"], "solvers repeat"),
        (["--workers", "0"], "must be >= 1"),
        (["--seed", "-1"], "must be >= 0"),
        (["--time-limit", "0"], "must be a positive number"),
        (["--param", "iterations=3"], "--param expects SOLVER.NAME=VALUE"),
        (["--param", "aco-paper.nope=3"], "unknown parameter 'nope'"),
        (["--param", "aco-paper.ants=0"], "parameter 'ants' must be > 0"),
        (["--param", "other.ants=3"], "solver 'other', which is not benchmarked"),
    ],
)
def test_bad_options_exit_2_with_one_line(
    tmp_path: Path, capsys: Any, options: list[str], message: str
) -> None:
    """Bad options: exit code 2, one 'mrta: error:' line naming the problem, nothing written."""
    argv = ["bench", "paper", "--solvers", "aco-paper", "--out", str(tmp_path / "o"), *options]
    assert run_cli(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mrta: error:")
    assert message in err[0]
    assert not (tmp_path / "o").exists()
