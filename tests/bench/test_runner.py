"""Tests of the sweep (:func:`mrta.bench.run_sweep`, `mrta bench run`): resume, crash safety."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from helpers import DistanceOnlyGreedy, RaisingGreedy, read_csv, run_cli, write_instances

import mrta
from mrta.bench import BenchConfig, read_results_csv, run_paper_bench, run_sweep
from mrta.bench.records import RUNTIME_COLUMNS, row_key
from mrta.errors import InputError, MrtaWarning
from mrta.solvers import SOLVERS


def strip(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without the runtime columns (the only ones that may differ between runs)."""
    return [{k: v for k, v in r.items() if k not in RUNTIME_COLUMNS} for r in rows]


def test_bench_run_is_the_cross_product_of_instances_solvers_objectives_and_seeds(
    tmp_path: Path, capsys: Any
) -> None:
    """A folder x 2 solvers x 3 objectives x 2 seeds: every solve once, with all its columns."""
    write_instances(tmp_path / "set", [3, 4, 3])
    out = tmp_path / "out"
    argv = ["bench", "run", str(tmp_path / "set"), "--solvers", "greedy,aco-paper"]
    argv += ["--objectives", "distance,makespan,delivery", "--seeds", "0-1", "--workers", "1"]
    assert run_cli([*argv, "--out", str(out)]) == 0
    rows = read_results_csv(out / "results.csv")
    assert len(rows) == 3 * 2 * 3 * 2
    assert len({row_key(r) for r in rows}) == len(rows)
    assert {r.objective for r in rows} == {"distance", "makespan", "delivery"}
    for r in rows:
        assert r.status == "feasible" and r.solver_seed == r.seed and r.instance_seed is None
        assert r.mean_delivery_time_s > 0 and r.makespan_s > 0 and r.total_distance_m > 0
    for r in rows:  # each objective is what its solver minimised
        expected = {
            "distance": r.total_distance_m,
            "makespan": r.makespan_s,
            "delivery": r.mean_delivery_time_s * r.size,
        }[r.objective]
        assert r.objective_value == pytest.approx(expected)
    summary = (out / "summary.md").read_text(encoding="utf-8")
    for objective in ("distance", "makespan", "delivery"):
        assert f"## Objective: {objective}" in summary
    assert "mrta bench run " + str(tmp_path / "set") in summary
    assert (out / "makespan_boxplot_4_tasks.png").is_file()
    assert "bench run" in capsys.readouterr().err  # the progress bar


def test_a_time_objective_beats_distance_on_its_own_measure(tmp_path: Path) -> None:
    """greedy minimising makespan finishes earlier than greedy minimising distance (in sum)."""
    write_instances(tmp_path, [8, 8, 8])
    res = run_sweep(
        BenchConfig(
            sources=[str(tmp_path)], solvers=["greedy"], objectives=["distance", "makespan"]
        )
    )
    by = {o: [r.makespan_s for r in res.rows if r.objective == o] for o in res.objectives}
    assert sum(by["makespan"]) < sum(by["distance"])


def test_paper_preset_is_bench_run_on_paper_instances(tmp_path: Path) -> None:
    """``bench paper --seed 3`` and ``bench run paper:3,4x2 --seeds 3`` give the same rows."""
    a, b = tmp_path / "a", tmp_path / "b"
    common = ["--solvers", "greedy,aco-paper", "--workers", "1"]
    assert run_cli(["bench", "paper", "--sizes", "3,4", "--runs", "2", "--seed", "3", *common,
                    "--out", str(a)]) == 0  # fmt: skip
    assert run_cli(["bench", "run", "paper:3,4x2", "--seeds", "3", *common, "--out", str(b)]) == 0
    assert strip(read_csv(a / "results.csv")) == strip(read_csv(b / "results.csv"))


def test_milp_in_the_sweep_gives_gaps_per_instance_and_objective(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With milp every row gets a gap to milp's bound for its objective; pairs a solver
    cannot minimise are left out with a warning."""
    monkeypatch.setitem(SOLVERS, "distance-only", DistanceOnlyGreedy)
    write_instances(tmp_path, [4, 5])
    config = BenchConfig(
        sources=[str(tmp_path)],
        solvers=["greedy", "milp", "distance-only"],
        objectives=["distance", "makespan"],
    )
    with pytest.warns(MrtaWarning, match="'distance-only' cannot minimise objective 'makespan'"):
        res = run_sweep(config)
    assert {(r.solver, r.objective) for r in res.rows} == {
        ("greedy", "distance"),
        ("milp", "distance"),
        ("distance-only", "distance"),
        ("greedy", "makespan"),
        ("milp", "makespan"),
    }
    for r in res.rows:
        assert r.gap_to_bound_pct is not None and r.gap_to_bound_pct >= 0
        if r.solver == "milp":
            assert r.gap_to_bound_pct == pytest.approx(0.0, abs=1e-6)


def test_a_raising_solver_gives_one_error_row_and_the_sweep_goes_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A solver that raises on the one 4-task instance: one error row, every other row fine."""
    monkeypatch.setitem(SOLVERS, "raising", RaisingGreedy)
    write_instances(tmp_path / "set", [3, 4, 5])
    res = run_sweep(
        BenchConfig(sources=[str(tmp_path / "set")], solvers=["raising", "greedy"]),
        tmp_path / "out",
    )
    errors = [r for r in res.rows if r.status == "error"]
    assert [(r.solver, r.size) for r in errors] == [("raising", 4)]
    assert errors[0].error == "RuntimeError: boom on 4 tasks"
    assert sum(r.status == "feasible" for r in res.rows) == 5
    assert "1 solves ended with an error" in (tmp_path / "out" / "summary.md").read_text()


def test_resume_runs_only_the_missing_solves(tmp_path: Path) -> None:
    """Resuming with one more seed runs only the new seed's solves; rows match a fresh run."""
    write_instances(tmp_path / "set", [3, 4])
    out = tmp_path / "out"

    def config(seeds: list[int]) -> BenchConfig:
        return BenchConfig(sources=[str(tmp_path / "set")], solvers=["greedy"], seeds=seeds)

    run_sweep(config([0]), out)
    res = run_sweep(config([0, 1]), out, resume=True)
    assert res.num_resumed == 2 and len(res.rows) == 4
    fresh = run_sweep(config([0, 1]), tmp_path / "fresh")
    assert strip(read_csv(out / "results.csv")) == strip(
        read_csv(tmp_path / "fresh" / "results.csv")
    )
    assert [row_key(r) for r in res.rows] == [row_key(r) for r in fresh.rows]
    fewer = run_sweep(config([1]), out, resume=True)  # seed 0 is not asked for: kept, after
    assert fewer.num_resumed == 2 and [r.seed for r in fewer.rows] == [1, 1, 0, 0]


def test_an_existing_results_file_is_not_overwritten_without_asking(tmp_path: Path) -> None:
    """Without --resume or --overwrite a sweep refuses a folder holding solves; nothing changes."""
    argv = ["bench", "paper", "--sizes", "3", "--runs", "1", "--solvers", "greedy", "--workers"]
    argv += ["1", "--out", str(tmp_path)]
    assert run_cli(argv) == 0
    before = (tmp_path / "results.csv").read_text()
    assert run_cli(argv) == 2
    assert (tmp_path / "results.csv").read_text() == before
    assert run_cli([*argv, "--overwrite"]) == 0
    assert run_cli([*argv, "--resume"]) == 0
    assert strip(read_csv(tmp_path / "results.csv")) == strip(read_csv_text(before))


def read_csv_text(text: str) -> list[dict[str, str]]:
    """Rows of CSV text as dicts of strings."""
    import csv
    import io

    return list(csv.DictReader(io.StringIO(text)))


def test_resume_with_other_settings_is_refused(tmp_path: Path) -> None:
    """A results file made with another time limit cannot be resumed into."""
    config = BenchConfig(sources=["paper:3x1"], solvers=["greedy"])
    run_sweep(config, tmp_path)
    other = BenchConfig(sources=["paper:3x1"], solvers=["greedy"], time_limit=5.0)
    with pytest.raises(InputError, match="--resume with another time limit"):
        run_sweep(other, tmp_path, resume=True)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["paper:3x"], "paper:SIZESxRUNS with integers"),
        (["nowhere.json"], "instance file or folder 'nowhere.json' does not exist"),
        (["paper:3x1", "--seeds", "3-1"], "ranges A-B with A <= B"),
        (["paper:3x1", "--seeds", "0,0"], "seeds repeat"),
        (["paper:3x1", "--objectives", "speed"], "unknown objective 'speed'"),
        (["paper:3x1", "--dask", "tcp://127.0.0.1:1", "--workers", "2"], "own workers"),
        (["paper:3x1", "paper:3x1"], "are the same robots and tasks"),
    ],
)
def test_bad_sweep_options_exit_2_with_one_line(
    tmp_path: Path, capsys: Any, argv: list[str], message: str
) -> None:
    """Bad instances, seeds or executors: exit 2, one line naming the problem, nothing written."""
    out = tmp_path / "o"
    assert run_cli(["bench", "run", *argv, "--solvers", "greedy", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mrta: error:") and message in err[0]
    assert not (out / "results.csv").exists()


def test_sweep_killed_with_sigkill_then_resumed_has_every_solve_exactly_once(
    tmp_path: Path,
) -> None:
    """SIGKILL half-way keeps the finished solves; --resume adds the rest, none twice."""
    write_instances(tmp_path / "set", [5, 6, 5, 6, 5, 6])
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "mrta", "bench", "run", str(tmp_path / "set"), "--solvers"]
    argv += ["aco-paper", "--param", "aco-paper.iterations=1000", "--seeds", "0-3"]
    argv += ["--workers", "1", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(Path(mrta.__file__).parents[1])}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    csv_path = out / "results.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if csv_path.exists() and csv_path.read_text().count("\n") >= 1 + 8:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = read_results_csv(csv_path)
    assert 8 <= len(kept) < 24  # killed half-way: the finished solves are all there
    assert run_cli([*argv[3:], "--resume"]) == 0
    rows = read_results_csv(csv_path)
    keys = [row_key(r) for r in rows]
    assert len(keys) == len(set(keys)) == 6 * 2 * 2
    assert {row_key(r) for r in kept} <= set(keys)
    fresh = run_sweep(
        BenchConfig(
            sources=[str(tmp_path / "set")],
            solvers=["aco-paper"],
            seeds=[0, 1, 2, 3],
            params={"aco-paper": {"iterations": 1000}},
        )
    )
    assert [row_key(r) for r in fresh.rows] == keys
    assert [r.total_distance_m for r in fresh.rows] == [r.total_distance_m for r in rows]


def test_a_line_cut_short_by_a_crash_is_dropped_on_resume(tmp_path: Path) -> None:
    """A partial last line (the write a crash interrupted) is not read as a solve; it is rerun."""
    run_paper_bench(sizes=[3], runs=2, solvers=["greedy"], out_dir=tmp_path)
    csv_path = tmp_path / "results.csv"
    text = csv_path.read_text()
    lines = text.splitlines(keepends=True)
    csv_path.write_text("".join(lines[:-1]) + lines[-1][:20])  # the last solve half-written
    res = run_paper_bench(sizes=[3], runs=2, solvers=["greedy"], out_dir=tmp_path, resume=True)
    assert res.num_resumed == 1
    assert strip(read_csv(csv_path)) == strip(read_csv_text(text))
