"""Tests of ``mrta bench lilim``: scoring against the best known, tables, CSV and the gap plot."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
from helpers import run_mrta as run

from mrta.bench.lilim import (
    find_instances,
    instance_class,
    read_bks,
    run_bench,
    summary_table,
)
from mrta.errors import InputError
from mrta.lilim import LiLimData

DATA = Path(__file__).parent.parent / "data" / "lilim"


@pytest.mark.parametrize(
    ("name", "cls"),
    [
        ("lc101", "lc1"),
        ("lrc208", "lrc2"),
        ("lr101_5", "lr1"),
        ("LR1_2_3", "lr1"),
        ("lc2_4_10", "lc2"),
        ("x", "x"),
    ],
)
def test_instance_class(name: str, cls: str) -> None:
    """Classes of the 100-customer names and of the larger sets' names."""
    assert instance_class(name) == cls


def _folder(tmp_path: Path) -> Path:
    folder = tmp_path / "set"
    folder.mkdir()
    shutil.copy(DATA / "lr101_5.txt", folder)
    # the optimum of lr101_5 (milp: 5 vehicles, 345.20); a bks 1 % below it to test the gap
    (folder / "bks.csv").write_text("instance,vehicles,distance\nlr101_5,5,341.78\n")
    return folder


def test_run_bench_scores_every_solver(tmp_path: Path) -> None:
    """Each solver's routes are checked and scored; failures are rows with their reason."""
    folder = _folder(tmp_path)

    def one_per_vehicle(data: LiLimData, limit: float, seed: int) -> list[list[int]]:
        return [[p, d] for p, d in data.pairs]

    def wrong(data: LiLimData, limit: float, seed: int) -> list[list[int]]:
        return [[d, p] for p, d in data.pairs]

    def fails(data: LiLimData, limit: float, seed: int) -> list[list[int]]:
        raise InputError("cannot")

    solvers = {"single": one_per_vehicle, "wrong": wrong, "fails": fails}
    rows = run_bench(
        find_instances(folder), solvers, 1.0, read_bks(folder / "bks.csv"), out=tmp_path / "o",
        progress=False,
    )  # fmt: skip
    by = {r.solver: r for r in rows}
    assert by["single"].feasible and by["single"].vehicles == 5
    assert by["single"].gap_pct == pytest.approx(100 * (345.2013 - 341.78) / 341.78, abs=1e-3)
    assert not by["wrong"].feasible and "comes before its pickup" in by["wrong"].note
    assert by["fails"].vehicles is None and by["fails"].note == "cannot"
    assert (tmp_path / "o" / "solutions" / "lr101_5.single.sol").is_file()
    table = summary_table(rows, list(solvers))
    assert "| single | lr1 | 1 | 1 | 1 | 1.00 % | 0 |" in table


@pytest.mark.slow
def test_cli_writes_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """mrta bench lilim with milp: results.csv, summary.md, the plot, the checker's numbers."""
    folder, out = _folder(tmp_path), tmp_path / "out"
    code, stdout, err = run(
        ["bench", "lilim", str(folder), "--solvers", "milp", "--time-limit", "30", "--out",
         str(out)],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert rows[0]["solver"] == "milp" and rows[0]["feasible"] == "True"
    assert rows[0]["vehicles"] == "5" and float(rows[0]["distance"]) == pytest.approx(345.2013)
    assert "| milp | lr1 |" in stdout
    assert (out / "gap_by_class.png").stat().st_size > 5000
    assert "load average" in (out / "summary.md").read_text()


def test_bad_inputs(tmp_path: Path) -> None:
    """A missing folder, an empty one, a bad bks.csv: one line each."""
    with pytest.raises(InputError, match="does not exist"):
        find_instances(tmp_path / "nope")
    with pytest.raises(InputError, match="no Li & Lim instance files"):
        find_instances(tmp_path)
    bad = tmp_path / "bks.csv"
    bad.write_text("instance,vehicles\nlc101,10\n")
    with pytest.raises(InputError, match="columns instance,vehicles,distance"):
        read_bks(bad)
    bad.write_text("instance,vehicles,distance\nlc101,ten,3\n")
    with pytest.raises(InputError, match="line 2"):
        read_bks(bad)
