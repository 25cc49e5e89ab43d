"""Tests of the benchmark records: ``results.csv`` and its append-only journal."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mrta.bench.records import (
    BenchRow,
    ResultsLog,
    instance_hash,
    params_text,
    read_results_csv,
    row_key,
    write_results_csv,
)
from mrta.errors import InputError
from mrta.generate import paper_scenario


def row(run: int, solver: str = "greedy", **kw: object) -> BenchRow:
    """A finished solve on instance ``run``."""
    return BenchRow(5, run, solver, f"i{run}", None, 0, 10.0 + run, 45.0, 30.0, 0.01, "feasible",
                    instance_hash=f"h{run}", **kw)  # type: ignore[arg-type]  # fmt: skip


def test_each_append_is_on_disk_at_once(tmp_path: Path) -> None:
    """After every append the file reads back with all rows so far, before any close."""
    path = tmp_path / "results.csv"
    log = ResultsLog(path, resume=False)
    for k in range(3):
        log.append(row(k, error="two\nlines" if k == 1 else ""))
        assert [r.run for r in read_results_csv(path)] == list(range(k + 1))
    log.close()
    assert read_results_csv(path)[1].error == "two lines"  # one record per text line


def test_a_new_extra_column_rewrites_the_file_with_a_wider_header(tmp_path: Path) -> None:
    """A row with a column the header lacks: the earlier rows get an empty cell there."""
    path = tmp_path / "results.csv"
    with ResultsLog(path, resume=False) as log:
        log.append(row(0))
        log.append(row(1, extra={"sim_time_s": 12.5}))
        log.append(row(2, extra={"sim_time_s": 13.0}))
    rows = read_results_csv(path)
    assert [r.extra for r in rows] == [{}, {"sim_time_s": 12.5}, {"sim_time_s": 13.0}]


def test_resume_keeps_the_rows_and_drops_a_cut_line(tmp_path: Path) -> None:
    """Reopened with resume, the finished rows stay and a half-written last line is gone."""
    path = tmp_path / "results.csv"
    write_results_csv([row(0), row(1)], path)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write("5,2,greedy,i2,,0,12.0")  # the crash came mid-line
    with ResultsLog(path, resume=True) as log:
        assert [r.run for r in log.rows] == [0, 1]
        log.append(row(2))
    assert [r.run for r in read_results_csv(path)] == [0, 1, 2]
    assert ResultsLog(path, resume=False).rows == []  # not resuming: a new file
    assert read_results_csv(path) == []


def test_round_trip_keeps_every_column(tmp_path: Path) -> None:
    """write then read gives the same rows, None and nan included."""
    rows = [row(0, lower_bound=9.5, gap_to_bound_pct=5.2, params="ants=3"), row(1, seed=4)]
    write_results_csv(rows, tmp_path / "r.csv")
    back = read_results_csv(tmp_path / "r.csv")
    assert back == rows
    assert math.isnan(back[0].mean_delivery_time_s) and back[0].instance_seed is None


def test_a_results_file_of_an_older_version_reads_with_defaults(tmp_path: Path) -> None:
    """A CSV without the sweep columns reads as distance, seed 0, objective value = distance."""
    path = tmp_path / "old.csv"
    path.write_text(
        "size,run,solver,instance,instance_seed,solver_seed,total_distance_m,travel_time_s,"
        "makespan_s,runtime_s,status,num_iterations,lower_bound,gap_to_opt_pct,error\n"
        "5,0,aco,x,1,2,40.0,181.8,90.0,0.1,feasible,10,,,\n",
        encoding="utf-8",
    )
    (r,) = read_results_csv(path)
    assert (r.objective, r.seed, r.objective_value, r.metric) == ("distance", 0, 40.0, "euclidean")
    path.write_text("size,run\n5,0\n", encoding="utf-8")
    with pytest.raises(InputError, match="missing column"):
        read_results_csv(path)


def test_keys_tell_solves_apart() -> None:
    """The resume key: instance content (not name), solver, objective, seed and parameters."""
    a = paper_scenario(4, 1)
    assert (
        instance_hash(a)
        == instance_hash(paper_scenario(4, 1))
        != instance_hash(paper_scenario(4, 2))
    )
    assert params_text({"iterations": 7, "ants": 3}) == "ants=3;iterations=7"
    keys = {row_key(row(0)), row_key(row(0, seed=1)), row_key(row(0, objective="makespan"))}
    keys |= {row_key(row(0, params="ants=3")), row_key(row(0, "aco"))}
    assert len(keys) == 5
