"""Tests of the cost matrices."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError
from mrta.problem import Problem


def test_euclidean_entries(paper5: Problem) -> None:
    """S, T and L hold the distances the design names."""
    c = euclidean_costs(paper5)
    assert c.S.shape == (3, 5) and c.T.shape == (5, 5) and c.L.shape == (5,)
    r1, t2, t3 = paper5.robots[1], paper5.tasks[2], paper5.tasks[3]
    assert c.S[1, 3] == pytest.approx(math.dist(r1.start, t3.pickup))
    assert c.T[2, 3] == pytest.approx(math.dist(t2.dropoff, t3.pickup))
    assert c.L[2] == pytest.approx(math.dist(t2.pickup, t2.dropoff))


def test_matrices_are_read_only(paper5: Problem) -> None:
    """Cost matrices cannot be changed in place."""
    c = euclidean_costs(paper5)
    with pytest.raises(ValueError):
        c.S[0, 0] = 1.0


@pytest.mark.parametrize(
    ("S", "T", "L", "words"),
    [
        (np.zeros((0, 2)), np.zeros((2, 2)), np.zeros(2), "n >= 1"),
        (np.zeros((1, 2)), np.zeros((3, 3)), np.zeros(2), "T must have shape"),
        (np.zeros((1, 2)), np.zeros((2, 2)), np.zeros(3), "L must have shape"),
        (np.full((1, 2), np.nan), np.zeros((2, 2)), np.zeros(2), "NaN"),
        (-np.ones((1, 2)), np.zeros((2, 2)), np.zeros(2), "non-negative"),
    ],
)
def test_bad_matrices(S: np.ndarray, T: np.ndarray, L: np.ndarray, words: str) -> None:
    """Malformed matrices are rejected with a message naming the problem."""
    with pytest.raises(InputError, match=words):
        CostMatrices(S, T, L)


def test_infinite_entries_allowed() -> None:
    """An impossible move is an infinite cost, and routes using it cost inf."""
    c = CostMatrices(np.array([[1.0, np.inf]]), np.array([[0.0, 2.0], [np.inf, 0.0]]), np.ones(2))
    assert c.total_cost([[0, 1]]) == 1 + 1 + 2 + 1
    assert math.isinf(c.total_cost([[1, 0]]))


def test_infinite_loaded_leg_rejected() -> None:
    """A task whose drop-off cannot be reached from its pickup is rejected up front."""
    with pytest.raises(InputError, match=r"L\[1\] is infinite"):
        CostMatrices(np.ones((1, 2)), np.ones((2, 2)), np.array([1.0, np.inf]))


def test_large_instances_get_a_float32_t_and_float64_sums() -> None:
    """Above FLOAT32_ABOVE_TASKS tasks T is float32; route costs still sum in float64."""
    from mrta.costs import FLOAT32_ABOVE_TASKS
    from mrta.generate import random_scenario

    small = euclidean_costs(random_scenario(2, FLOAT32_ABOVE_TASKS, 100, 100, 0))
    assert small.T.dtype == np.float64
    p = random_scenario(2, FLOAT32_ABOVE_TASKS + 1, 1000, 1000, 0)
    c = euclidean_costs(p)
    assert c.T.dtype == np.float32 and c.S.dtype == np.float64 and not c.T.flags.writeable
    exact = euclidean_costs(p, dtype=np.float64)
    route = list(range(p.num_tasks))
    # float32 entries are within 6e-8 relative of float64 ones; so is a long sum of them
    assert c.route_cost(0, route) == pytest.approx(exact.route_cost(0, route), rel=1e-7)
    assert np.allclose(c.T, exact.T, rtol=1e-7, atol=0)


def test_float32_t_is_kept_and_checked() -> None:
    """A float32 T given to CostMatrices stays float32; NaN in it is still rejected."""
    T = np.ones((2, 2), dtype=np.float32)
    assert CostMatrices(np.ones((1, 2)), T, np.ones(2)).T.dtype == np.float32
    T = np.ones((2, 2), dtype=np.float32)
    T[0, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        CostMatrices(np.ones((1, 2)), T, np.ones(2))


def test_pairwise_distances_match_numpy_bit_for_bit() -> None:
    """The compiled kernel gives exactly numpy's norm (geodesic relies on it)."""
    from mrta.costs import pairwise_distances

    rng = np.random.default_rng(0)
    a, b = rng.random((7, 2)) * 100, rng.random((9, 2)) * 100
    assert np.array_equal(pairwise_distances(a, b), np.linalg.norm(a[:, None] - b[None], axis=2))


def test_numpy_and_kernel_distances_agree_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    """Small matrices (numpy, no kernel to compile) equal the compiled kernel's, bit for bit."""
    import mrta.costs as mc

    rng = np.random.default_rng(5)
    a, b = rng.random((40, 2)) * 100, rng.random((30, 2)) * 100
    small = mc.pairwise_distances(a, b)
    monkeypatch.setattr(mc, "NUMPY_MAX_ENTRIES", 0)
    assert np.array_equal(small, mc.pairwise_distances(a, b))
    bad = np.array([[1.0, np.nan], [0.0, 2.0]])
    assert mc._has_bad(bad) and not mc._has_bad(np.abs(small))


def test_capacity_one_stops_drive_today_s_routes_at_today_s_cost(paper5: Problem) -> None:
    """The stop matrix built from S, T, L gives every capacity-1 route its distance and
    times, and closes every leg that would carry two items."""
    from mrta.costs import capacity_one_stops
    from mrta.objectives import evaluator_for

    costs = euclidean_costs(paper5)
    D = capacity_one_stops(costs)
    m, n = paper5.num_tasks, paper5.num_robots
    assert D.shape == (2 * m + 2 * n,) * 2
    assert np.isinf(D[:m, :m]).all() and np.isinf(D[m : 2 * m, m : 2 * m]).all()
    ev = evaluator_for(paper5, costs, "delivery")
    routes = [[0, 3], [1], [4, 2]]
    stops = [[x for j in r for x in (j, m + j)] for r in routes]
    assert ev.stop_value(stops) == pytest.approx(ev.value(routes), rel=1e-12)
    euclid = evaluator_for(paper5, euclidean_costs(paper5, stops=True), "delivery")
    assert euclid.stop_value(stops) == pytest.approx(ev.value(routes), rel=1e-12)


def test_capacity_one_stops_memory_is_checked(
    paper5: Problem, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The stop matrix built from S, T, L is refused before it is built, like the full model's."""
    from mrta.costs import capacity_one_stops

    costs = euclidean_costs(paper5)
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "1e-7")
    with pytest.raises(InputError, match="the stop matrix of 5 tasks x 3 robots"):
        capacity_one_stops(costs)
