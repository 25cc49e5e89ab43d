"""``mrta bench paper``: option parsing and its one-line errors."""

from __future__ import annotations

import pytest

from mrta.bench.cli import default_workers, parse_solver_params
from mrta.cli import build_parser, main
from mrta.errors import InputError


def test_solver_params_are_grouped_by_solver() -> None:
    """``SOLVER.NAME=VALUE`` items become one dict per solver, values stripped."""
    assert parse_solver_params(["pso.iterations=50", "pso.w = 0.7", "aco.ants=4"]) == {
        "pso": {"iterations": "50", "w": "0.7"},
        "aco": {"ants": "4"},
    }


@pytest.mark.parametrize(
    "items, message",
    [
        (["iterations=5"], "expects SOLVER.NAME=VALUE"),
        (["pso.iterations"], "expects SOLVER.NAME=VALUE"),
        (["pso.w=1", "pso.w=2"], "'pso.w' is given twice"),
    ],
)
def test_bad_solver_params(items: list[str], message: str) -> None:
    """Malformed or repeated items are InputErrors."""
    with pytest.raises(InputError, match=message):
        parse_solver_params(items)


def test_defaults_of_the_parser() -> None:
    """Without options: the paper's sizes and runs, the registered default solvers."""
    args = build_parser().parse_args(["bench", "paper"])
    assert (args.sizes, args.runs, args.seed) == ([5, 10, 20], 10, 0)
    assert args.workers is None and args.dask is None  # the sweep uses default_workers()
    assert default_workers() >= 1
    assert args.simulate is None and args.map is None


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--sizes", "5,0"], "sizes must be >= 1, got 0"),
        (["--sizes", "5,5"], "sizes repeat in '5,5'"),
        (["--sizes", "five"], "expected comma-separated integers"),
        (["--solvers", "aco,nope"], "unknown solver 'nope'; choose from aco"),
        (["--solvers", "aco,aco"], "solvers repeat"),
        (["--runs", "0"], "must be >= 1"),
    ],
)
def test_bad_options_are_one_line_usage_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each bad option exits 2 with one ``mrta: error:`` line naming it."""
    with pytest.raises(SystemExit) as info:
        main(["bench", "paper", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("mrta: error: ") and message in err and err.count("\n") == 1
