"""Tests of the giant-tour local search: every move is valid and priced exactly."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from mrta.costs import CostMatrices, euclidean_costs
from mrta.generate import random_scenario
from mrta.solvers import local_search as ls

MakeCosts = Callable[..., CostMatrices]


def _state(costs: CostMatrices, seed: int) -> tuple[ls.TourState, np.ndarray, np.ndarray]:
    C, _ = ls.giant_costs(costs)
    m, n = costs.num_tasks, costs.num_robots
    cand_out, cand_in = ls.candidate_lists(C, m, 5)
    st = ls.TourState(C, m)
    rng = np.random.default_rng(seed)
    cuts = np.sort(rng.integers(0, m + 1, n - 1))
    counts = np.diff(np.concatenate(([0], cuts, [m])))
    st.set_order(rng.permutation(m).astype(np.int64), counts.astype(np.int64))
    return st, cand_out, cand_in


def _check_valid(st: ls.TourState) -> None:
    """Tour is a permutation starting at a depot and every bookkeeping array agrees."""
    N, m = len(st.tour), st.m
    assert sorted(st.tour.tolist()) == list(range(N))
    assert st.tour[0] >= m
    assert np.array_equal(st.pos[st.tour], np.arange(N))
    fresh = ls.TourState(st.C, m)
    fresh.set_tour(st.tour)
    assert np.array_equal(fresh.route, st.route)
    assert np.allclose(fresh.F, st.F) and np.allclose(fresh.R, st.R)
    assert np.array_equal(fresh.A, st.A)


def _random_move(st: ls.TourState, rng: np.random.Generator) -> tuple[int, tuple[int, ...]]:
    m, N = st.m, len(st.tour)
    kind = int(rng.integers(1, 6))
    u, v, w = (int(x) for x in rng.integers(0, N, 3))
    if kind == ls.MOVE_RELOCATE:
        return kind, (int(rng.integers(0, m)), int(rng.integers(1, 4)), w, int(rng.integers(0, 2)))
    if kind == ls.MOVE_SWAP:
        return kind, (int(rng.integers(0, m)), int(rng.integers(0, m)))
    if kind == ls.MOVE_OR3:
        return kind, (u, v, w)
    return kind, (u, v)


def _delta(st: ls.TourState, kind: int, a: tuple[int, ...]) -> float:
    C, m = st.C, st.m
    if kind == ls.MOVE_RELOCATE:
        return float(ls.delta_relocate(C, m, st.tour, st.pos, st.A, a[0], a[1], a[2], bool(a[3])))
    if kind == ls.MOVE_SWAP:
        return float(ls.delta_swap(C, m, st.tour, st.pos, st.A, a[0], a[1]))
    if kind == ls.MOVE_TWO_OPT_STAR:
        return float(ls.delta_two_opt_star(C, m, st.tour, st.pos, st.A, st.route, a[0], a[1]))
    if kind == ls.MOVE_OR3:
        return float(ls.delta_or3(C, m, st.tour, st.pos, st.A, a[0], a[1], a[2]))
    return float(ls.delta_reverse(C, m, st.tour, st.pos, st.route, st.F, st.R, st.A, a[0], a[1]))


def _apply(st: ls.TourState, kind: int, a: tuple[int, ...]) -> None:
    args = (st.C, st.m, st.tour, st.pos, st.route, st.F, st.R, st.A)
    if kind == ls.MOVE_RELOCATE:
        ls.apply_relocate(*args, a[0], a[1], a[2], bool(a[3]))
    elif kind == ls.MOVE_SWAP:
        ls.apply_swap(*args, a[0], a[1])
    elif kind == ls.MOVE_TWO_OPT_STAR:
        ls.apply_two_opt_star(*args, a[0], a[1])
    elif kind == ls.MOVE_OR3:
        ls.apply_or3(*args, a[0], a[1], a[2])
    else:
        ls.apply_reverse(*args, a[0], a[1])


@pytest.mark.parametrize("seed", range(6))
def test_every_move_keeps_plan_valid_and_delta_is_exact(make_costs: MakeCosts, seed: int) -> None:
    """Random valid moves of all five kinds: valid tour after, delta == recomputed change."""
    costs = make_costs(3 + seed % 2, 9 + seed, seed)
    st, _, _ = _state(costs, seed)
    rng = np.random.default_rng(100 + seed)
    applied = {k: 0 for k in range(1, 6)}
    for _ in range(3000):
        kind, a = _random_move(st, rng)
        d = _delta(st, kind, a)
        if not np.isfinite(d):
            continue
        before = costs.total_cost(st.routes())
        _apply(st, kind, a)
        _check_valid(st)
        after = costs.total_cost(st.routes())
        assert after - before == pytest.approx(d, abs=1e-9)
        applied[kind] += 1
    assert all(count > 20 for count in applied.values()), applied


def test_relocate_to_an_idle_robot_and_reversed() -> None:
    """A string moves, reversed, to the start of an empty route, priced with S and reversed T."""
    S = np.array([[0.0, 5.0, 5.0], [9.0, 1.0, 7.0]])
    T = np.array([[0.0, 1.0, 4.0], [2.0, 0.0, 1.0], [1.0, 3.0, 0.0]])
    costs = CostMatrices(S, T, np.zeros(3))
    C, _ = ls.giant_costs(costs)
    st = ls.TourState(C, 3)
    st.set_routes([[0, 1, 2], []])
    # string (1, 2) reversed to just after robot 1's depot (node 4): 0 | 2 1
    d = ls.delta_relocate(C, 3, st.tour, st.pos, st.A, 1, 2, 4, True)
    ls.apply_relocate(C, 3, st.tour, st.pos, st.route, st.F, st.R, st.A, 1, 2, 4, True)
    assert st.routes() == [[0], [2, 1]]
    assert d == pytest.approx((0 + 7 + 3) - (0 + 1 + 1))


def test_local_search_claims_its_true_gain_and_never_worsens(make_costs: MakeCosts) -> None:
    """The delta local search reports equals the recomputed change and is <= 0."""
    for seed in range(5):
        costs = make_costs(4, 30, seed)
        st, cand_out, cand_in = _state(costs, seed)
        before = st.cost()
        st.push(np.arange(len(st.tour)))
        delta, moves, done = ls.local_search(
            st.C, st.m, cand_out, cand_in, 8, st.tour, st.pos, st.route, st.F, st.R, st.A,
            st.queue, st.inq, st.qs, 10**9,
        )  # fmt: skip
        assert done == 1 and moves > 0
        assert delta < 0
        assert st.cost() - before == pytest.approx(delta, abs=1e-7)
        _check_valid(st)


def test_capped_local_search_resumes_and_keeps_count(make_costs: MakeCosts) -> None:
    """Calls capped at a few evaluations resume from the queue; their deltas add up exactly."""
    costs = make_costs(3, 40, 7)
    st, cand_out, cand_in = _state(costs, 7)
    st.push(np.arange(len(st.tour)))
    calls = 0
    total = 0.0
    before = st.cost()
    while True:
        delta, _, done = ls.local_search(
            st.C, st.m, cand_out, cand_in, 8, st.tour, st.pos, st.route, st.F, st.R, st.A,
            st.queue, st.inq, st.qs, 50,
        )  # fmt: skip
        total += delta
        calls += 1
        if done:
            break
    assert calls > 5
    assert st.cost() - before == pytest.approx(total, abs=1e-7)
    _check_valid(st)


def test_local_search_removes_and_never_adds_impossible_moves(make_costs: MakeCosts) -> None:
    """Starting from a tour with infinite arcs, the search ends with none when one exists."""
    costs = make_costs(3, 25, 3, inf_fraction=0.3)
    st, cand_out, cand_in = _state(costs, 3)
    st.push(np.arange(len(st.tour)))
    ls.local_search(
        st.C, st.m, cand_out, cand_in, 8, st.tour, st.pos, st.route, st.F, st.R, st.A,
        st.queue, st.inq, st.qs, 10**9,
    )  # fmt: skip
    assert np.isfinite(costs.total_cost(st.routes()))


def test_giant_costs_big_exceeds_every_finite_plan() -> None:
    """Impossible moves cost more than any plan made of possible ones."""
    costs = euclidean_costs(random_scenario(3, 12, 10, 10, 0))
    S = np.array(costs.S)
    S[0, 0] = np.inf
    costs = CostMatrices(S, costs.T, costs.L)
    C, big = ls.giant_costs(costs)
    D = ls.dense_arcs(C)
    assert D[12, 0] == big == ls.arc(C, 12, 0)
    worst = costs.S[np.isfinite(costs.S)].max() + costs.T.max() * 12
    assert big > worst
    assert np.all(D[:, 12:] == 0.0)
    assert all(D[u, v] == ls.arc(C, u, v) for u in range(15) for v in range(15))


def test_candidate_lists_are_cheapest_first() -> None:
    """cand_out[u] are the k cheapest tasks after u; cand_in[v] the k cheapest nodes before v."""
    costs = euclidean_costs(random_scenario(2, 15, 10, 10, 1))
    C, _ = ls.giant_costs(costs)
    out, inn = ls.candidate_lists(C, 15, 4)
    C = ls.dense_arcs(C)
    for u in range(17):
        row = C[u, :15].copy()
        if u < 15:
            row[u] = np.inf
        assert np.allclose(C[u, out[u]], np.sort(row)[:4])
    for v in range(15):
        col = C[:, v].copy()
        col[v] = np.inf
        assert np.allclose(C[inn[v], v], np.sort(col)[:4])


def test_ruin_recreate_returns_a_valid_tour(make_costs: MakeCosts) -> None:
    """After removing and re-inserting tasks, every node is in the tour exactly once."""
    costs = make_costs(3, 30, 5)
    st, cand_out, cand_in = _state(costs, 5)
    T = np.asarray(costs.T)
    near = np.argsort(np.minimum(T, T.T) + np.diag(np.full(30, np.inf)), axis=1)[:, :10]
    rng = np.random.default_rng(0)
    out = np.empty_like(st.tour)
    removed = np.empty(8, dtype=np.int64)
    for _ in range(50):
        nrem = ls.ruin_recreate(
            st.C, 30, st.tour, near.astype(np.int64), cand_out, cand_in, 8, 3,
            rng.random(40), out, removed,
        )  # fmt: skip
        assert 1 <= nrem <= 8
        assert sorted(out.tolist()) == list(range(33))
        assert out[0] == 30
        st.set_tour(out)


def test_near_lists_are_the_nearest_by_the_shorter_direction() -> None:
    """near_lists(T, k) = the k smallest of min(T[j, k], T[k, j]), diagonal left out."""
    rng = np.random.default_rng(4)
    T = rng.random((150, 150))  # over two 64-wide tiles
    got = ls.near_lists(T, 6)
    sym = np.minimum(T, T.T) + np.diag(np.full(150, np.inf))
    assert np.array_equal(got, np.argsort(sym, axis=1, kind="stable")[:, :6])


def test_candidate_lists_of_float32_matrices_match_float64() -> None:
    """Candidate lists read from a float32 T (large instances) agree with float64 ones."""
    p = random_scenario(3, 200, 100, 100, 2)
    c64 = euclidean_costs(p, dtype=np.float64)
    c32 = euclidean_costs(p, dtype=np.float32)
    a = ls.candidate_lists(ls.giant_costs(c64)[0], 200, 8)
    b = ls.candidate_lists(ls.giant_costs(c32)[0], 200, 8)
    # near-ties may swap order after rounding; the chosen sets agree almost everywhere
    same = np.mean([set(x) == set(y) for x, y in zip(a[0], b[0], strict=True)])
    assert same > 0.98
    assert b[1].shape == (203, 8) and b[1][:200].max() < 203


def test_large_instance_arcs_read_in_place_agree_with_the_dense_matrix(
    make_costs: MakeCosts, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Above DENSE_MAX_BYTES arcs come from S and T: same candidates, same exact deltas."""
    costs = make_costs(4, 70, 11, inf_fraction=0.1)
    dense, big = ls.giant_costs(costs)
    monkeypatch.setattr(ls, "DENSE_MAX_BYTES", 0)
    C, big2 = ls.giant_costs(costs)
    assert isinstance(C, tuple) and big2 == big and C[0] is costs.T
    assert np.array_equal(ls.dense_arcs(C), dense)
    for a, b in zip(ls.candidate_lists(C, 70, 6), ls.candidate_lists(dense, 70, 6), strict=True):
        assert np.array_equal(a, b)
    st, _, _ = _state(costs, 2)
    assert isinstance(st.C, tuple)
    rng = np.random.default_rng(5)
    for _ in range(1500):
        kind, a = _random_move(st, rng)
        d = _delta(st, kind, a)
        if not np.isfinite(d):
            continue
        before = st.cost()
        _apply(st, kind, a)
        _check_valid(st)
        assert st.cost() - before == pytest.approx(d, abs=1e-6)
