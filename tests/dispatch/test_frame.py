"""Route times, objective values and cheapest insertion of a frame."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.costs import CostMatrices
from mrta.dispatch.frame import Frame, parse_weights
from mrta.errors import InputError


def _frame(rng: np.random.Generator, n: int, m: int, weights: dict[str, float]) -> Frame:
    pts = rng.random((n + 2 * m, 2)) * 10
    s, p, d = pts[:n], pts[n : n + m], pts[n + m :]
    costs = CostMatrices(
        np.linalg.norm(s[:, None] - p[None], axis=2),
        np.linalg.norm(d[:, None] - p[None], axis=2),
        np.linalg.norm(p - d, axis=1),
    )
    return Frame(
        now=100.0,
        robot_ids=tuple(f"r{i}" for i in range(n)),
        task_ids=tuple(f"t{j}" for j in range(m)),
        costs=costs,
        speed=rng.uniform(0.2, 1.0, n),
        ready=rng.uniform(0, 20, n),
        service=rng.uniform(0, 5, m),
        allowed=rng.random((n, m)) < 0.8,
        weights=weights,
    )


def test_route_times_by_hand() -> None:
    """ready + S/v, + service + L/v, + T/v for the next one."""
    costs = CostMatrices(
        np.array([[2.0, 4.0]]), np.array([[0.0, 6.0], [1.0, 0.0]]), np.array([3.0, 5.0])
    )
    f = Frame(
        0.0,
        ("r",),
        ("a", "b"),
        costs,
        np.array([0.5]),
        np.array([10.0]),
        np.array([1.0, 2.0]),
        np.ones((1, 2), bool),
        {"delivery": 1.0},
    )
    assert f.route_times(0, [0, 1]) == [(14.0, 21.0), (33.0, 45.0)]
    assert f.value([[0, 1]]) == (pytest.approx(21 + 45), 2 + 3 + 6 + 5)


@pytest.mark.parametrize(
    "weights",
    [{"delivery": 1.0}, {"distance": 1.0}, {"makespan": 1.0}, {"distance": 1.0, "makespan": 0.5}],
)
def test_insertion_is_the_cheapest_by_brute_force(weights: dict[str, float]) -> None:
    """The chosen insertion has the least objective increase over every allowed spot."""
    rng = np.random.default_rng(7)
    for _ in range(30):
        f = _frame(rng, 3, 7, weights)
        routes: list[list[int]] = [[], [], []]
        for j in range(6):
            spot = f.insertion(routes, j)
            if spot is not None:
                routes[spot[0]].insert(spot[1], j)
        spot = f.insertion(routes, 6)
        best = None
        for i in range(3):
            if not f.allowed[i, 6]:
                continue
            for k in range(len(routes[i]) + 1):
                trial = [list(r) for r in routes]
                trial[i].insert(k, 6)
                best = f.value(trial) if best is None else min(best, f.value(trial))
        if best is None:
            assert spot is None
            continue
        assert spot is not None
        trial = [list(r) for r in routes]
        trial[spot[0]].insert(spot[1], 6)
        assert f.value(trial)[0] == pytest.approx(best[0], rel=1e-9, abs=1e-9)


def test_parse_weights() -> None:
    """Names and weighted sums are read; anything else is an InputError."""
    assert parse_weights("delivery") == {"delivery": 1.0}
    assert parse_weights("distance=1, makespan=0.5") == {"distance": 1.0, "makespan": 0.5}
    for bad in ("speed", "distance=x", "distance=-1", "distance=1,distance=2"):
        with pytest.raises(InputError):
            parse_weights(bad)
