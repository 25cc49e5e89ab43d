"""Tests of the sweep settings: instance sources, seeds, objectives and their checks."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import DistanceOnlyGreedy

from mrta.bench.config import (
    BenchConfig,
    PaperSource,
    instance_files,
    parse_seeds,
    parse_source,
    supports,
)
from mrta.errors import InputError
from mrta.solvers import SOLVERS


def test_sources_and_seeds_parse() -> None:
    """paper:SIZESxRUNS, runs defaulting to 10; seed ranges and lists."""
    assert parse_source("paper:5,10,20x4") == PaperSource((5, 10, 20), 4)
    assert parse_source("paper:7") == PaperSource((7,), 10)
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("3, 1,8-9") == (3, 1, 8, 9)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("paper:", "with integers"),
        ("paper:5x0", "runs must be an integer >= 1"),
        ("paper:5,5x2", "sizes repeat"),
        ("paper:0x2", "sizes must be integers >= 1"),
    ],
)
def test_bad_paper_sources_are_named(text: str, message: str) -> None:
    """A malformed paper: source raises an InputError naming the defect."""
    with pytest.raises(InputError, match=message):
        parse_source(text)


def test_a_folder_gives_its_json_files_by_name(tmp_path: Path) -> None:
    """Every *.json of a folder, sorted; an empty folder is an error."""
    for name in ("b.json", "a.json", "notes.txt"):
        (tmp_path / name).write_text("{}")
    assert [p.name for p in instance_files(tmp_path)] == ["a.json", "b.json"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="holds no instance files"):
        instance_files(tmp_path / "empty")


def test_objectives_are_named_canonically_and_pairs_checked(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Objective text becomes its canonical name; a distance-only solver is flagged for makespan."""
    monkeypatch.setitem(SOLVERS, "distance-only", DistanceOnlyGreedy)
    cfg = BenchConfig(solvers=["greedy", "distance-only"], objectives=["distance", "makespan=2"])
    assert cfg.objectives == ("distance", "makespan")
    assert cfg.unsupported() == [("distance-only", "makespan")]
    assert supports("greedy", "distance=1,makespan=0.5") and supports("milp", "delivery")
    assert not supports("distance-only", "delivery")
    with pytest.raises(InputError, match="objectives repeat"):
        BenchConfig(objectives=["distance", "distance=3"])
    with pytest.raises(InputError, match="unknown"):
        BenchConfig(objectives=["speed"])


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"seeds": []}, "need at least one seed"),
        ({"seeds": [1, 1]}, "seeds repeat"),
        ({"seeds": [-1]}, "seed must be an integer >= 0"),
        ({"sources": []}, "no instances given"),
        ({"workers": 0}, "workers must be an integer >= 1"),
        ({"dask": ""}, "dask must be a scheduler address"),
        ({"solvers": ["nope"]}, "unknown solver 'nope'"),
        ({"robot_radius": 0.1}, "need --map"),
    ],
)
def test_bad_settings_raise_one_line(kw: dict[str, object], message: str) -> None:
    """Every bad setting is an InputError naming it."""
    with pytest.raises(InputError, match=message):
        BenchConfig(**kw)  # type: ignore[arg-type]
