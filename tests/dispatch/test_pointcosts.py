"""The dispatcher's cached cost matrices agree with the static ones."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.costs import euclidean_costs
from mrta.dispatch.pointcosts import PointCosts, geodesic_metric
from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import default_map


def _store(problem, store: PointCosts):  # type: ignore[no-untyped-def]
    ids = [t.id for t in problem.tasks]
    for t in problem.tasks:
        store.add(t.id, t.pickup, t.dropoff)
    return store.matrices(store.from_points(problem.starts(), ids), ids)


def test_euclidean_matches_static_costs() -> None:
    """Tasks added one by one (with removals between) give euclidean_costs' matrices."""
    problem = paper_scenario(40, seed=2)
    store = PointCosts()
    store.add("gone", (1.0, 1.0), (2.0, 2.0))
    store.remove("gone")
    c = _store(problem, store)
    ref = euclidean_costs(problem)
    assert np.allclose(c.S, ref.S) and np.allclose(c.L, ref.L)
    off = ~np.eye(problem.num_tasks, dtype=bool)
    assert np.allclose(c.T[off], ref.T[off])


def test_geodesic_matches_static_costs() -> None:
    """On the warehouse map the store gives geodesic_costs' matrices.

    The store marches from whichever end of a pair it meets first, geodesic_costs
    always from the pickup; fast marching is symmetric to within its error (< 0.5 %).
    """
    space = default_map().inflate()
    problem = paper_scenario(8, seed=1, grid=space)
    c = _store(problem, PointCosts(geodesic_metric(space), "geodesic", space.check_point))
    ref = geodesic_costs(problem, space)
    assert pytest.approx(ref.S, rel=5e-3) == c.S
    assert pytest.approx(ref.T, rel=5e-3) == c.T
    assert pytest.approx(ref.L, rel=5e-3) == c.L
