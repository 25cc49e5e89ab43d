"""Tests of what both ``aco`` colonies share: ``ACOParams`` and an ant's construction."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.costs import euclidean_costs
from mrta.errors import InputError
from mrta.generate import random_scenario
from mrta.solvers import aco, aco_timed
from mrta.solvers.aco_ants import ACOParams, construct
from mrta.solvers.base import Budget


def test_both_colonies_read_the_same_parameters() -> None:
    """``aco`` and ``aco_timed`` take the one ``ACOParams`` of this module."""
    assert aco.ACO.Params is ACOParams
    assert aco_timed.ACOParams is ACOParams


@pytest.mark.parametrize(("field", "value"), [("ants", 2.5), ("focus", -1), ("q0", 1.5)])
def test_bad_parameters_name_the_field(field: str, value: float) -> None:
    """A non-integer count or a value out of range is refused with the field's name."""
    with pytest.raises(InputError, match=field):
        ACOParams(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("q0", [0.0, 1.0])
def test_every_ant_builds_a_plan_with_every_task_once(q0: float) -> None:
    """Sampled (q0 0) and greedy (q0 1) ants each order every task exactly once."""
    costs = euclidean_costs(random_scenario(3, 30, 100, 100, 2))
    col = aco._Colony(costs, ACOParams(), 0, Budget(None))
    m, n, ants = col.m, col.n, 4
    u = np.random.default_rng(1).random((ants, m, 3))
    order = np.empty((ants, m), dtype=np.int64)
    counts = np.empty((ants, n), dtype=np.int64)
    no_best = np.full(n + m, -1, dtype=np.int64)
    construct(
        col.C, m, n, col.cand, col.eta, col.tau_assign, col.tau_seq, col.tau_rest,
        2.0, q0, no_best, 1.0, u, order, counts,
    )  # fmt: skip
    for a in range(ants):
        assert sorted(order[a]) == list(range(m))
        assert counts[a].sum() == m and counts[a].min() >= 0
