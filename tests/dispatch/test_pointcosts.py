"""The dispatcher's cached cost matrices agree with the static ones."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.costs import euclidean_costs
from mrta.dispatch.pointcosts import GeodesicCosts, PointCosts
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
    """On the warehouse map the fields give geodesic_costs' matrices (both march from pickups)."""
    space = default_map().inflate()
    problem = paper_scenario(30, seed=1, grid=space)
    store = GeodesicCosts(space)
    for k in range(20):  # fill and empty the store so that it grows and reuses slots
        store.add(f"x{k}", problem.tasks[k].pickup, problem.tasks[k].dropoff)
    for k in range(20):
        store.remove(f"x{k}")
    c = _store(problem, store)
    ref = geodesic_costs(problem, space)
    assert pytest.approx(ref.S, rel=1e-9) == c.S
    assert pytest.approx(ref.T, rel=1e-9) == c.T
    assert pytest.approx(ref.L, rel=1e-9) == c.L
