"""Tests of the executors: the same rows in-process, on a process pool and on Dask; failures."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import DyingGreedy, RaisingGreedy, read_csv, run_cli, write_instances

from mrta.bench import BenchConfig, run_sweep
from mrta.bench.records import RUNTIME_COLUMNS
from mrta.solvers import SOLVERS

distributed = pytest.importorskip("distributed")


def strip(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without the runtime columns."""
    return [{k: v for k, v in r.items() if k not in RUNTIME_COLUMNS} for r in rows]


@pytest.mark.slow
def test_dask_local_gives_the_same_rows_as_one_worker(tmp_path: Path) -> None:
    """A folder x 3 solvers x 2 seeds: --dask local (2 processes) gives the rows of --workers 1."""
    write_instances(tmp_path / "set", [3, 4, 5, 3, 4, 5])
    argv = ["bench", "run", str(tmp_path / "set"), "--solvers", "aco-paper,greedy,milp"]
    argv += ["--seeds", "0-1", "--param", "aco-paper.iterations=20"]
    outs = {}
    for name, executor in [
        ("one", ["--workers", "1"]),
        ("dask", ["--dask", "local", "--workers", "2"]),
    ]:
        outs[name] = tmp_path / name
        assert run_cli([*argv, *executor, "--out", str(outs[name])]) == 0
    one = strip(read_csv(outs["one"] / "results.csv"))
    assert len(one) == 6 * 3 * 2
    assert strip(read_csv(outs["dask"] / "results.csv")) == one
    summary = (outs["dask"] / "summary.md").read_text(encoding="utf-8")
    assert "--dask local" in summary and "Dask LocalCluster of 2 worker" in summary


def test_a_raising_solver_on_a_dask_cluster_gives_one_error_row(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a cluster at an address (threads here), the raising solve is one error row."""
    monkeypatch.setitem(SOLVERS, "raising", RaisingGreedy)
    write_instances(tmp_path, [3, 4, 5])
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        res = run_sweep(
            BenchConfig(
                sources=[str(tmp_path)],
                solvers=["raising", "greedy"],
                dask=cluster.scheduler_address,
            )
        )
    assert [(r.solver, r.size, r.status) for r in res.rows] == [
        ("raising", 3, "feasible"),
        ("greedy", 3, "feasible"),
        ("raising", 4, "error"),
        ("greedy", 4, "feasible"),
        ("raising", 5, "feasible"),
        ("greedy", 5, "feasible"),
    ]
    assert res.rows[2].error == "RuntimeError: boom on 4 tasks"


@pytest.mark.slow
def test_a_dying_worker_process_gives_one_error_row_on_the_pool(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A solve that kills its pool process is one error row; the other solves all finish."""
    monkeypatch.setitem(SOLVERS, "dying", DyingGreedy)
    write_instances(tmp_path, [3, 4, 5, 3])
    res = run_sweep(BenchConfig(sources=[str(tmp_path)], solvers=["dying", "greedy"], workers=2))
    bad = [r for r in res.rows if r.status == "error"]
    assert [(r.solver, r.size) for r in bad] == [("dying", 4)]
    assert "worker process died" in bad[0].error
    assert sum(r.status == "feasible" for r in res.rows) == 7


@pytest.mark.slow
def test_a_dying_worker_process_gives_one_error_row_on_dask(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On --dask local, the task that kills its worker ends as KilledWorker: one error row.

    Dask runs such a task again on other workers and gives up after
    ``allowed-failures`` deaths (3 by default; 0 here, to keep the test short).
    """
    import dask

    monkeypatch.setitem(SOLVERS, "dying", DyingGreedy)
    # 6 solves, more than twice the workers: the scheduler queues them and gives each
    # worker one at a time, so the dying solve is alone on its worker.
    write_instances(tmp_path, [3, 4, 5])
    config = BenchConfig(
        sources=[str(tmp_path)], solvers=["dying", "greedy"], workers=2, dask="local"
    )
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        res = run_sweep(config)
    assert [(r.solver, r.size, r.status) for r in res.rows] == [
        ("dying", 3, "feasible"),
        ("greedy", 3, "feasible"),
        ("dying", 4, "error"),
        ("greedy", 4, "feasible"),
        ("dying", 5, "feasible"),
        ("greedy", 5, "feasible"),
    ]
    assert res.rows[2].error.startswith("KilledWorker")
