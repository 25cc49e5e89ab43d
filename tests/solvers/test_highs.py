"""Tests of the HiGHS set-up both MILP models share."""

from __future__ import annotations

import pytest

from mrta.errors import InputError
from mrta.solvers import milp, milp_fleet
from mrta.solvers.highs import MILPParams, new_highs


def test_both_models_read_the_same_parameters() -> None:
    """``milp`` and ``milp_fleet`` take the one ``MILPParams`` of this module."""
    assert milp.MILP.Params is MILPParams
    assert milp_fleet.MILPParams is MILPParams


@pytest.mark.parametrize(
    ("field", "value"), [("enumerate_max_tasks", 17), ("threads", 1.5), ("mip_rel_gap", -1.0)]
)
def test_bad_parameters_name_the_field(field: str, value: float) -> None:
    """A value out of range or of the wrong kind is refused with the field's name."""
    with pytest.raises(InputError, match=field):
        MILPParams(**{field: value})  # type: ignore[arg-type]


def test_new_highs_prints_nothing(capfd: pytest.CaptureFixture[str]) -> None:
    """HiGHS' banner never reaches stdout, which may carry JSON."""
    h = new_highs()
    h.setOptionValue("output_flag", False)
    new_highs()
    assert capfd.readouterr().out == ""
