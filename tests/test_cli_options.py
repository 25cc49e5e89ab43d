"""Tests of the options and output checks that several ``mrta`` subcommands share."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from mrta.cli_options import add_map_options, add_objective_option, check_output, free_space
from mrta.errors import InputError, MrtaError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    add_map_options(p, "for the test")
    add_objective_option(p, default="delivery")
    return p


def test_map_options_default_to_no_map() -> None:
    """Without ``--map`` there is no free space, and the objective keeps its default."""
    args = _parser().parse_args([])
    assert free_space(args) is None
    assert args.objective.name == "delivery"


def test_map_options_load_the_named_map() -> None:
    """``--map default --robot-radius 0.2`` gives the embedded map inflated by 0.2 m."""
    args = _parser().parse_args(["--map", "default", "--robot-radius", "0.2"])
    space = free_space(args)
    assert space is not None
    assert space.inflation == pytest.approx(0.2)


def test_a_radius_without_a_map_is_refused() -> None:
    """``--robot-radius`` alone is an error naming both options."""
    args = _parser().parse_args(["--robot-radius", "0.2"])
    with pytest.raises(InputError, match="--robot-radius and --safety-margin need --map"):
        free_space(args)


def test_objective_option_parses_weights() -> None:
    """``--objective distance=1,makespan=0.5`` becomes a weighted objective."""
    args = _parser().parse_args(["--objective", "distance=1,makespan=0.5"])
    assert dict(args.objective.weights) == {"distance": 1.0, "makespan": 0.5}


def test_check_output_refuses_a_plot_that_is_no_picture(tmp_path: Path) -> None:
    """``--plot x.txt`` names the option and the format; ``--out x.txt`` is fine."""
    with pytest.raises(InputError, match=r"--plot .*unknown picture format 'txt'"):
        check_output(str(tmp_path / "x.txt"), "--plot")
    check_output(str(tmp_path / "x.txt"), "--out")
    check_output(None, "--plot")


def test_check_output_refuses_a_folder(tmp_path: Path) -> None:
    """An output path that is a folder is refused before any work."""
    with pytest.raises(MrtaError, match="--out"):
        check_output(str(tmp_path), "--out")
