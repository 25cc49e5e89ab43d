"""Tests of the route-search engine over stops (segments, moves, the ALNS, the solvers' entry)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, NoSolutionError
from mrta.generate import paper_scenario
from mrta.objectives import evaluator_for
from mrta.problem import Problem, Robot, Task
from mrta.result import solve
from mrta.solvers import Budget
from mrta.solvers import engine as en
from mrta.solvers.engine import Engine, EngineParams, StopData, route_segment, search

LILIM = Path(__file__).parents[1] / "data" / "lilim"


def _simulate(data: StopData, robot: int, stops: list[int]) -> tuple[float, float, float, float]:
    """``(distance, lateness, peak load, finish)``: drive a route as early as the windows allow."""
    m, n = data.num_tasks, data.num_robots
    nodes = [2 * m + robot, *stops, 2 * m + n + robot]
    t = data.earliest[nodes[0]]
    late = dist = load = peak = 0.0
    for a, b in itertools.pairwise(nodes):
        d = data.dist[a, b]
        dist += d
        t = max(t + d / data.speed[robot], data.earliest[b])
        late += max(0.0, t - data.latest[b])
        t += data.service[b]
        load += data.demand[b]
        peak = max(peak, load)
    return dist, late, peak, t


def _random_data(seed: int, m: int = 8, n: int = 3, tight: bool = True) -> StopData:
    rng = np.random.default_rng(seed)
    starts = rng.uniform(0, 10, (n, 2))
    pickups = rng.uniform(0, 10, (m, 2))
    dropoffs = rng.uniform(0, 10, (m, 2))
    e = rng.uniform(0, 40, m) if tight else np.zeros(m)
    pw = np.c_[e, e + (rng.uniform(10, 40, m) if tight else np.inf)]
    dw = np.c_[e + 5, e + (rng.uniform(30, 80, m) if tight else np.inf)]
    ends = [tuple(starts[i]) if i % 2 == 0 else None for i in range(n)]
    return StopData.from_points(
        starts,
        pickups,
        dropoffs,
        ends,
        demand=rng.integers(1, 4, m).astype(float),
        capacity=np.full(n, 4.0),
        pickup_window=pw,
        dropoff_window=dw,
        pickup_service=rng.uniform(0, 2, m),
        dropoff_service=rng.uniform(0, 2, m),
        shift=np.tile([0.0, 150.0], (n, 1)),
        speed=rng.uniform(0.8, 1.5, n),
    )


def _check_plan(data: StopData, routes: list[list[int]]) -> float:
    """Assert ``routes`` is a complete feasible plan; return its distance."""
    m = data.num_tasks
    seen = sorted(x for r in routes for x in r)
    assert seen == list(range(2 * m)), "every stop exactly once"
    total = 0.0
    for i, r in enumerate(routes):
        for j in (x for x in r if x < m):
            assert r.index(j) < r.index(m + j), "pickup before its drop-off"
            assert data.allowed[i, j]
        dist, late, peak, _ = _simulate(data, i, r)
        assert late <= 1e-6, f"route {i} is late by {late}"
        assert peak <= data.capacity[i] + 1e-9, f"route {i} is overloaded"
        total += dist if r else 0.0
    return total


# -- segments ------------------------------------------------------------------


def test_segment_time_warp_is_the_least_lateness_over_start_times() -> None:
    """Concatenated segments give the time warp of the best start time (brute force)."""
    rng = np.random.default_rng(1)
    for _ in range(120):
        k = int(rng.integers(1, 7))
        D = rng.uniform(0, 10, (k, k))
        e = rng.uniform(0, 30, k)
        lt = e + rng.uniform(0, 15, k)
        s = rng.uniform(0, 3, k)
        q = rng.integers(-3, 4, k).astype(float)
        seg = route_segment(np.arange(k), 1.0, D, e, lt, s, q)
        best = math.inf
        for t0 in [*np.linspace(e[0], lt[0], 80), seg[2], seg[3]]:
            t = max(t0, e[0])
            warp = 0.0
            for a in range(k):
                if a:
                    t = max(t + D[a - 1, a], e[a])
                    if t > lt[a]:
                        warp += t - lt[a]
                        t = lt[a]
                t += s[a]
            best = min(best, warp)
        assert seg[1] == pytest.approx(best, abs=1e-6)
        prefix = np.concatenate([[0.0], np.cumsum(q)])
        assert seg[6] == pytest.approx(prefix.max())
        assert seg[5] == pytest.approx(q.sum())
        assert seg[4] == pytest.approx(sum(D[a, a + 1] for a in range(k - 1)))


def test_segment_of_a_feasible_route_gives_its_earliest_finish() -> None:
    """Without time warp, E + D is the finish of driving as early as possible."""
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(400):
        k = int(rng.integers(2, 7))
        D = rng.uniform(0, 5, (k, k))
        e = np.sort(rng.uniform(0, 40, k))
        lt = e + rng.uniform(5, 30, k)
        s = rng.uniform(0, 2, k)
        q = np.zeros(k)
        seg = route_segment(np.arange(k), 1.0, D, e, lt, s, q)
        if seg[1] > 0:
            continue
        t = e[0]
        for a in range(k):
            if a:
                t = max(t + D[a - 1, a], e[a])
            t += s[a]
        assert seg[2] + seg[0] == pytest.approx(t)
        checked += 1
    assert checked > 50


def test_route_state_matches_simulation() -> None:
    """The engine's whole-route segments agree with driving the route stop by stop."""
    data = _random_data(3)
    eng = Engine(data, 0)
    state = eng.empty_state()
    assert eng.insert_all(state, list(range(data.num_tasks))) == []
    _, nlen, F, _ = state
    for r, stops in enumerate(eng.routes_of(state)):
        dist, late, peak, _ = _simulate(data, r, stops)
        assert F[r, nlen[r] + 1, 4] == pytest.approx(dist)
        assert late == 0 and F[r, nlen[r] + 1, 1] <= en.EPS
        assert F[r, nlen[r] + 1, 6] == pytest.approx(peak)


# -- moves ---------------------------------------------------------------------


def _brute_best_insert(data: StopData, r: int, stops: list[int], p: int) -> float:
    m = data.num_tasks
    base = _simulate(data, r, stops)[0] if stops else 0.0
    best = math.inf
    for i in range(len(stops) + 1):
        for j in range(i, len(stops) + 1):
            new = [*stops[:i], p, *stops[i:j], m + p, *stops[j:]]
            dist, late, peak, _ = _simulate(data, r, new)
            if late <= 1e-9 and peak <= data.capacity[r] + 1e-9:
                best = min(best, dist - base)
    return best


def test_pair_insertion_delta_is_the_full_reevaluation() -> None:
    """The cheapest pair insertion found by segments equals trying every position pair."""
    compared = 0
    for seed in range(6):
        data = _random_data(seed, m=9, n=2)
        eng = Engine(data, seed)
        state = eng.empty_state()
        left = eng.insert_all(state, list(range(6)))
        routes = eng.routes_of(state)
        seq, nlen, F, B = state
        work = np.empty((6, en.SEG))
        for p in [*range(6, 9), *left]:
            for r in range(data.num_robots):
                c, _, _ = en._best_insert(
                    p, r, data.num_tasks, seq, nlen, F, B, *eng.arrays, data.capacity,
                    np.inf, work, data.dist, np.array([1.0, 0, 0, 0, 0]), 0.0, 0.0,
                )  # fmt: skip
                want = _brute_best_insert(data, r, routes[r], p)
                if math.isinf(want):
                    assert math.isinf(c)
                else:
                    assert c == pytest.approx(want, abs=1e-9)
                    compared += 1
    assert compared > 10


@pytest.mark.parametrize("seed", range(4))
def test_local_search_moves_keep_feasibility_and_save_what_they_claim(seed: int) -> None:
    """Relocation, exchange and stop relocation lower the distance by exactly what they report."""
    data = _random_data(seed + 10, m=10, n=3, tight=False)
    eng = Engine(data, seed)
    state = eng.empty_state()
    assert eng.insert_all(state, list(range(data.num_tasks)), k_regret=3) == []
    before = _check_plan(data, eng.routes_of(state))
    saved = eng.local_search(state)
    after = _check_plan(data, eng.routes_of(state))
    assert saved >= 0
    assert before - after == pytest.approx(saved, abs=1e-7)


# -- the search ----------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_search_returns_feasible_complete_plans(seed: int) -> None:
    """On random instances with windows, loads, ends and speeds, the plan is feasible and whole."""
    data = _random_data(seed, m=10, n=4)
    res = search(data, 30.0, seed, max_iterations=150)
    if res.unassigned:  # windows too tight for some task: it fits no robot alone either
        for p in res.unassigned:
            assert (
                all(math.isinf(_brute_best_insert(data, r, [], p)) for r in range(data.num_robots))
                or res.num_robots == data.num_robots
            )
        return
    dist = _check_plan(data, res.routes)
    assert dist == pytest.approx(res.distance)
    assert res.num_robots == sum(1 for r in res.routes if r)


def test_search_is_deterministic_for_a_seed() -> None:
    """Same seed and iteration cap, same plan."""
    data = _random_data(7, m=10, n=3, tight=False)
    a = search(data, 30.0, 4, max_iterations=100)
    b = search(data, 30.0, 4, max_iterations=100)
    assert a.routes == b.routes


def test_fleet_minimisation_empties_a_route() -> None:
    """Four tasks that fit one robot's capacity end up on one robot under the robots objective."""
    data = StopData.from_points(
        [[0, 0]] * 3,
        [[1, 0], [2, 0], [3, 0], [4, 0]],
        [[1, 1], [2, 1], [3, 1], [4, 1]],
        [(0.0, 0.0)] * 3,
        capacity=[4.0, 4.0, 4.0],
    )
    spread = search(data, 30.0, 0, minimise_robots=False, fixed_cost=0.0, max_iterations=50)
    one = search(data, 30.0, 0, minimise_robots=True, max_iterations=50)
    assert one.num_robots == 1
    assert spread.distance <= one.distance + 1e-9
    _check_plan(data, one.routes)


def test_fixed_cost_per_robot_prefers_fewer_robots() -> None:
    """A large fixed cost per robot makes the search use one robot."""
    data = StopData.from_points(
        [[0, 0], [10, 0]],
        [[1, 0], [9, 0]],
        [[1, 1], [9, 1]],
        [(0.0, 0.0), (10.0, 0.0)],
        capacity=[2.0, 2.0],
    )
    cheap = search(data, 30.0, 0, minimise_robots=False, max_iterations=30)
    dear = search(data, 30.0, 0, minimise_robots=False, fixed_cost=1000.0, max_iterations=30)
    assert cheap.num_robots == 2
    assert dear.num_robots == 1


def test_colony_deposits_pheromone_on_the_best_plan() -> None:
    """After a deposit, the best plan's arcs carry pheromone and price lower than other arcs."""
    data = _random_data(5, m=6, n=2, tight=False)
    eng = Engine(data, 0, EngineParams(colony=True))
    state = eng.empty_state()
    eng.insert_all(state, list(range(6)))
    eng.deposit(state)
    seq, nlen, _, _ = state
    r = int(np.argmax(nlen))
    a, b = seq[r, 0], seq[r, 1]
    assert eng.tau_s[a, b] == pytest.approx(0.1)
    assert eng.W[a, b] == pytest.approx(data.dist[a, b] * (1 - 0.3 * 0.1))
    res = search(data, 30.0, 0, params=EngineParams(colony=True), max_iterations=60)
    _check_plan(data, res.routes)


def test_engine_params_are_checked() -> None:
    """Out-of-range knobs raise ValueError naming the knob."""
    with pytest.raises(ValueError, match="fleet_fraction"):
        EngineParams(fleet_fraction=2.0)
    with pytest.raises(ValueError, match="fleet_far_failures"):
        EngineParams(fleet_far_failures=0)
    with pytest.raises(ValueError, match="fleet_close"):
        EngineParams(fleet_close=1.5)
    with pytest.raises(ValueError, match="pheromone_weight"):
        EngineParams(pheromone_weight=1.0)
    with pytest.raises(ValueError, match="makespan_q_max"):
        EngineParams(makespan_q_max=0)


def _line_of_routes(weights: tuple[float, float, float, float]) -> tuple[Engine, en.State]:
    """Three robots on a line, capacity 1: route 0 short, route 1 long and latest, route 2 mid."""
    starts = [[0.0, 0.0], [0.0, 10.0], [0.0, 20.0]]
    xs = [1, 2, 1, 2, 3, 4, 5, 6, 1, 2, 3]
    ys = [0, 0, 10, 10, 10, 10, 10, 10, 20, 20, 20]
    pickups = [[x, y] for x, y in zip(xs, ys, strict=True)]
    data = StopData.from_points(starts, pickups, [[x + 0.5, y] for x, y in pickups])
    m = data.num_tasks
    eng = Engine(data, 0, weights=weights)
    groups = [[0, 1], [2, 3, 4, 5, 6, 7], [8, 9, 10]]
    state = eng.state_from_routes([[x for j in g for x in (j, m + j)] for g in groups])
    return eng, state


def _late_ruin(eng: Engine, state: en.State, k: int, seed: int) -> tuple[list[int], np.ndarray]:
    """Run removal operator 4 for ``k`` requests on a copy of ``state``: (removed, route_of)."""
    st = tuple(a.copy() for a in state)
    route_of, pos_of = eng._index(st)  # type: ignore[arg-type]
    bank = np.zeros(eng.m, np.int64)
    nb = en._ruin(
        4, k, en.rng_state(seed), bank, 0, eng.m, st[0], st[1], st[2], st[3],
        route_of, pos_of, *eng.arrays, eng.near, np.zeros(eng.n, np.bool_), eng.obj,
    )  # fmt: skip
    return [int(x) for x in bank[:nb]], route_of


@pytest.mark.parametrize("k", [1, 3, 8])
def test_late_removal_takes_requests_of_the_latest_route(k: int) -> None:
    """Removal operator 4 under a makespan term: half of its k requests (rounded up) come
    from the latest route, the rest are related ones; all k leave their routes."""
    eng, state = _line_of_routes((0.0, 1.0, 0.0, 0.0))
    assert en._top2(state[1], state[2])[1] == 1  # route 1 finishes last
    late = {2, 3, 4, 5, 6, 7}
    for seed in range(10):
        removed, route_of = _late_ruin(eng, state, k, seed)
        assert len(set(removed)) == k
        assert len(set(removed) & late) >= (k + 1) // 2, f"seed {seed}: {removed}"
        assert all(route_of[j] < 0 for j in removed)


def test_late_removal_is_only_for_a_makespan_term() -> None:
    """The engine switches the latest route's removal on for a makespan term only, and a
    smaller ruin size comes with it."""
    cases = {
        "makespan": ((0.0, 1.0, 0.0, 0.0), True),
        "distance=1,makespan=2": ((1.0, 2.0, 0.0, 0.0), True),
        "delivery": ((0.0, 0.0, 1.0, 0.0), False),
        "distance": ((1.0, 0.0, 0.0, 0.0), False),
    }
    for name, (weights, on) in cases.items():
        eng, _ = _line_of_routes(weights)
        assert eng.late_removal == on, name
        assert eng.ruin_cap == (eng.params.makespan_q_max if on else eng.params.q_max), name


# -- the solvers on the full model ------------------------------------------------


def _full_problem() -> Problem:
    robots = tuple(
        Robot(f"r{i}", (0.0, 0.0), speed=1.0, capacity=3.0, end=(0.0, 0.0), shift=(0.0, 200.0))
        for i in range(3)
    )
    rng = np.random.default_rng(0)
    tasks = []
    for j in range(8):
        p = tuple(rng.uniform(0, 20, 2))
        d = tuple(rng.uniform(0, 20, 2))
        e = float(rng.uniform(0, 60))
        tasks.append(
            Task(
                f"t{j}", p, d, demand=1.0 + j % 2, pickup_window=(e, e + 40.0),
                dropoff_window=(e, e + 100.0), pickup_service=2.0,
            )
        )  # fmt: skip
    return Problem(robots, tuple(tasks), "full")


@pytest.mark.parametrize("solver", ["greedy", "aco"])
def test_solvers_plan_the_full_model(solver: str) -> None:
    """greedy and aco return feasible plans of stops that evaluate without violations."""
    prob = _full_problem()
    res = solve(prob, solver, seed=1, objective="robots,distance", params=_small(solver))
    assert res.evaluation.violations == ()
    assert res.evaluation.num_robots_used >= 1
    stops = [res.plan.stops(r.id) for r in prob.robots]
    assert sorted(t for s in stops for t, is_p in s if is_p) == sorted(t.id for t in prob.tasks)


def _small(solver: str) -> dict[str, int]:
    return {"iterations": 40, "ants": 4} if solver == "aco" else {}


def test_aco_uses_fewer_robots_than_greedy_when_it_can() -> None:
    """The lexicographic robots objective: aco uses no more robots than greedy."""
    prob = _full_problem()
    g = solve(prob, "greedy", objective="robots,distance")
    a = solve(prob, "aco", seed=0, objective="robots,distance", params=_small("aco"))
    assert a.evaluation.num_robots_used <= g.evaluation.num_robots_used


def test_full_model_refuses_levels_it_does_not_rank() -> None:
    """Two time terms as levels (makespan, then delivery) are refused with one line naming them."""
    with pytest.raises(InputError, match="not makespan,delivery"):
        solve(_full_problem(), "aco", objective="makespan,delivery", params=_small("aco"))


# -- time objectives on the full model ---------------------------------------------


def _completions(data: StopData, robot: int, stops: list[int]) -> tuple[float, float]:
    """``(finish, delivery)``: drive as early as the windows allow; the drop-offs' completions."""
    m, n = data.num_tasks, data.num_robots
    nodes = [2 * m + robot, *stops, 2 * m + n + robot]
    t = data.earliest[nodes[0]]
    delivery = 0.0
    for a, b in itertools.pairwise(nodes):
        t = max(t + data.dist[a, b] / data.speed[robot], data.earliest[b]) + data.service[b]
        if m <= b < 2 * m:
            delivery += t
    return t, delivery


@pytest.mark.parametrize("tight", [True, False])
def test_route_segments_give_the_exact_finish_and_delivery(tight: bool) -> None:
    """A route's whole segment holds its earliest finish (E + D) and its drop-offs' completions."""
    for seed in range(4):
        data = _random_data(seed, m=9, n=3, tight=tight)
        eng = Engine(data, seed, weights=(1.0, 0.0, 1.0, 0.0))
        state = eng.empty_state()
        eng.insert_all(state, list(range(data.num_tasks)), k_regret=2)
        _, nlen, F, _ = state
        for r, stops in enumerate(eng.routes_of(state)):
            finish, delivery = _completions(data, r, stops)
            seg = F[r, nlen[r] + 1]
            assert seg[en._E] + seg[en._D] == pytest.approx(finish)
            assert seg[en._SUMC] == pytest.approx(delivery)
            assert seg[en._NDROP] == len(stops) // 2


def test_time_insertion_price_is_exact_without_waiting() -> None:
    """Without windows a pair's delivery price by segments equals re-driving the route."""
    data = _random_data(5, m=9, n=2, tight=False)
    eng = Engine(data, 0, weights=(0.0, 0.0, 1.0, 0.0))
    state = eng.empty_state()
    eng.insert_all(state, list(range(6)))
    routes = eng.routes_of(state)
    seq, nlen, F, B = state
    work = np.empty((6, en.SEG))
    m = data.num_tasks
    for p in range(6, 9):
        for r in range(data.num_robots):
            c, i, j = en._best_insert(
                p, r, m, seq, nlen, F, B, *eng.arrays, data.capacity, np.inf, work,
                data.dist, eng.obj, 0.0, 0.0,
            )  # fmt: skip
            stops = routes[r]
            new = [*stops[:i], p, *stops[i:j], m + p, *stops[j:]]
            old_d = _completions(data, r, stops)[1] if stops else 0.0
            d_new = _simulate(data, r, new)[0] - (_simulate(data, r, stops)[0] if stops else 0.0)
            want = _completions(data, r, new)[1] - old_d + en.DISTANCE_TIE * d_new
            assert c == pytest.approx(want, rel=1e-9, abs=1e-9)


def _pdp(seed: int, num_tasks: int = 6) -> Problem:
    """A small full-model problem: windows, loads, one robot with an end, service times."""
    rng = np.random.default_rng(seed)
    robots = (
        Robot("r0", tuple(rng.uniform(0, 10, 2)), speed=1.0, capacity=3.0, end=(5.0, 5.0),
              shift=(0.0, 120.0)),
        Robot("r1", tuple(rng.uniform(0, 10, 2)), speed=1.5, capacity=2.0, ready=3.0),
    )  # fmt: skip
    tasks = []
    for j in range(num_tasks):
        e = float(rng.uniform(0, 30))
        tasks.append(
            Task(
                f"t{j}", tuple(rng.uniform(0, 10, 2)), tuple(rng.uniform(0, 10, 2)),
                demand=float(rng.integers(1, 3)), pickup_service=1.0, dropoff_service=0.5,
                pickup_window=(e, e + 30.0), dropoff_window=(0.0, e + 70.0),
            )
        )  # fmt: skip
    return Problem(robots, tuple(tasks), f"pdp-{seed}")


#: 400 iterations of the search (4 tasks: each one rebuilds the whole plan).
_TIME_ITERATIONS = {"iterations": 100, "ants": 4}

TIME_OBJECTIVES = [
    "makespan",
    "delivery",
    "distance=1,delivery=0.2",
    "makespan=1,distance=0.1,robots=5",
    "robots,makespan",
    "delivery,distance",
]


def _brute_force_key(prob: Problem, objective: str) -> tuple[float, ...]:
    """The best feasible key over every assignment and stop order (4 tasks, 2 robots)."""
    ev = evaluator_for(prob, euclidean_costs(prob, stops=True), objective)
    n, m = prob.num_robots, prob.num_tasks
    best: tuple[float, ...] | None = None
    for assign in itertools.product(range(n), repeat=m):
        options = []
        for i in range(n):
            tasks = [j for j in range(m) if assign[j] == i]
            nodes = [*tasks, *(m + j for j in tasks)]
            orders = [
                list(o)
                for o in itertools.permutations(nodes)
                if all(o.index(j) < o.index(m + j) for j in tasks)
            ]
            options.append([o for o in orders if ev.stop_route(i, o).is_feasible])
        for combo in itertools.product(*options):
            key = ev.stop_key(list(combo))
            if best is None or ev.better(key, best):
                best = key
    assert best is not None
    return best


@pytest.mark.parametrize("objective", TIME_OBJECTIVES)
def test_aco_reaches_the_optimum_of_time_objectives(objective: str) -> None:
    """aco on the full model's time objectives: the brute-force optimum of 4 tasks, 3 instances."""
    for seed in range(3):
        prob = _pdp(seed, num_tasks=4)
        want = _brute_force_key(prob, objective)
        res = solve(prob, "aco", seed=seed, objective=objective, params=_TIME_ITERATIONS)
        assert res.evaluation.violations == ()
        got = (*res.evaluation.objective_levels, res.evaluation.total_distance)
        assert got[:-1] == pytest.approx(want[:-1], rel=1e-9), f"seed {seed}"


@pytest.mark.slow
@pytest.mark.parametrize("objective", TIME_OBJECTIVES)
def test_aco_reaches_the_milp_optimum_of_time_objectives(objective: str) -> None:
    """aco on the full model's time objectives: milp's proven optimum on 4 and 5 tasks."""
    for seed, num_tasks in ((0, 4), (1, 5)):
        prob = _pdp(seed, num_tasks)
        opt = solve(prob, "milp", objective=objective, time_limit=30)
        if opt.status != "optimal":
            continue  # milp's proof did not finish in time (robots=5 terms at 5 tasks)
        res = solve(prob, "aco", seed=seed, objective=objective, params=_TIME_ITERATIONS)
        assert res.evaluation.violations == ()
        got, want = res.evaluation.objective_levels, opt.evaluation.objective_levels
        assert got == pytest.approx(want, rel=1e-6), f"seed {seed}"


@pytest.mark.parametrize("objective", ["makespan", "delivery"])
def test_plan_value_is_the_evaluators(objective: str) -> None:
    """The value aco and greedy report is the evaluator's value of their stops."""
    prob = _pdp(7, num_tasks=8)
    costs = euclidean_costs(prob, stops=True)
    ev = evaluator_for(prob, costs, objective)
    for solver in ("aco", "greedy"):
        res = solve(prob, solver, seed=0, objective=objective, params=_small(solver))
        stops = [
            [(t if is_p else t + prob.num_tasks) for t, is_p in _stop_indices(prob, res, r.id)]
            for r in prob.robots
        ]
        assert res.value == pytest.approx(ev.stop_value(stops), rel=1e-12)
        assert res.evaluation.violations == ()


def _stop_indices(prob: Problem, res: object, robot: str) -> list[tuple[int, bool]]:
    index = {t.id: j for j, t in enumerate(prob.tasks)}
    return [(index[t], is_p) for t, is_p in res.plan.stops(robot)]  # type: ignore[attr-defined]


def test_impossible_task_raises_no_solution() -> None:
    """A drop-off window that closes before it can be reached: NoSolutionError."""
    robots = (Robot("r0", (0.0, 0.0), speed=1.0, capacity=2.0, end=(0.0, 0.0)),)
    tasks = (Task("t0", (10.0, 0.0), (20.0, 0.0), dropoff_window=(0.0, 5.0)),)
    with pytest.raises(NoSolutionError, match="fit no robot"):
        solve(Problem(robots, tasks), "greedy")


@pytest.mark.slow
def test_lilim_lc101_reaches_the_best_known() -> None:
    """Li & Lim lc101 (53 pairs, 25 vehicles): the best-known 10 vehicles and 828.94 in 10 s."""
    from mrta.lilim import read_lilim

    prob = read_lilim(LILIM / "lc101.txt")
    res = solve(prob, "aco", seed=0, objective="robots,distance", time_limit=10.0)
    assert res.evaluation.violations == ()
    assert res.evaluation.num_robots_used == 10
    assert res.evaluation.total_distance == pytest.approx(828.94, abs=0.01)


@pytest.mark.parametrize("seed", range(3))
def test_engine_on_todays_model_reaches_the_brute_force_optimum(
    seed: int, brute_force: Callable[[CostMatrices], float]
) -> None:
    """Capacity 1 and open routes (today's model) on the engine: the exact optimum of 7 tasks."""
    prob = paper_scenario(7, seed=seed)
    costs = euclidean_costs(prob, stops=True)
    ev = evaluator_for(prob, costs)
    res = search(en.stop_data(ev), 30.0, seed, minimise_robots=False, max_iterations=300)
    assert res.unassigned == []
    for stops in res.routes:  # one item at a time: each drop-off right after its pickup
        assert all(stops[k + 1] == stops[k] + prob.num_tasks for k in range(0, len(stops), 2))
    assert res.distance == pytest.approx(brute_force(costs), rel=1e-9)


@pytest.mark.parametrize("objective", ["distance", "makespan", "delivery", "distance=1,makespan=2"])
def test_capacity_one_paths_and_the_engine_agree_with_the_milp_optimum(objective: str) -> None:
    """Today's model: aco's capacity-1 paths (the giant-tour colony for distance, the timed
    search otherwise) and the engine on the problem's Euclidean stop matrix and on the one
    built from S, T, L all end at milp's optimum, in today's plan format (no stops)."""
    for seed in range(2):
        prob = paper_scenario(6, seed=seed)
        want = solve(prob, "milp", objective=objective).evaluation.objective_value
        got = solve(prob, "aco", seed=seed, objective=objective)
        assert got.plan.stop_routes == {}
        assert got.evaluation.objective_value == pytest.approx(want, rel=1e-6), f"aco, seed {seed}"
        for stops in (True, False):
            ev = evaluator_for(prob, euclidean_costs(prob, stops=stops), objective)
            out = en.solve_full("aco", ev, seed, Budget(None), max_iterations=400)
            assert out.stops is None
            assert ev.value(out.routes) == pytest.approx(want, rel=1e-6), f"engine {stops}, {seed}"
            assert out.cost == pytest.approx(ev.value(out.routes), rel=1e-9)


def test_fleet_has_no_load_bound_when_drop_offs_free_the_load() -> None:
    """Four tasks of a full load each still fit one robot in turn: the fleet bound is 1, not 4."""
    data = StopData.from_points(
        [[0, 0]] * 4,
        [[1, 0], [2, 0], [3, 0], [4, 0]],
        [[1, 1], [2, 1], [3, 1], [4, 1]],
        [(0.0, 0.0)] * 4,
        capacity=[1.0] * 4,
    )
    assert en._fleet_lower_bound(data) == 1
    res = search(data, 30.0, 0, minimise_robots=True, max_iterations=50)
    assert res.num_robots == 1
    _check_plan(data, res.routes)


def _two_clusters(per_cluster: int) -> StopData:
    """Two robots; ``per_cluster`` pickups at x = 10 and as many at x = -10, all due at t 10-14.

    No robot reaches both clusters inside the windows, so the fleet cannot shrink below 2.
    """
    xs = [10.0] * per_cluster + [-10.0] * per_cluster
    ys = [float(k) for k in range(per_cluster)] * 2
    return StopData.from_points(
        [[0, 0]] * 2,
        [[x, y] for x, y in zip(xs, ys, strict=True)],
        [[x + np.sign(x), y] for x, y in zip(xs, ys, strict=True)],
        [(0.0, 0.0)] * 2,
        capacity=[10.0, 10.0],
        pickup_window=[[10.0, 14.0]] * (2 * per_cluster),
    )


def test_fleet_stage_gives_up_after_attempts_that_never_came_close() -> None:
    """Routes of three requests that fit nowhere else: fleet_far_failures attempts end the stage.

    The stage used to retry until its share of the time (here 90 %) was spent.
    """
    data = _two_clusters(3)
    prm = EngineParams(fleet_fraction=0.9, fleet_patience=0.02, fleet_far_failures=2)
    res = search(data, 1.0, 0, params=prm)
    assert res.num_robots == 2
    assert [a[1:] for a in res.fleet_attempts] == [(1, 3, 3)] * 2
    assert res.fleet_seconds < 0.5
    _check_plan(data, res.routes)


def test_fleet_stage_retries_attempts_that_came_close() -> None:
    """One request left over is close: the stage tries again until its share of the time is up."""
    data = _two_clusters(1)
    prm = EngineParams(fleet_fraction=0.3, fleet_patience=0.02)
    res = search(data, 1.0, 0, params=prm)
    assert res.num_robots == 2
    assert len(res.fleet_attempts) >= 3
    assert {a[1:] for a in res.fleet_attempts} == {(1, 1, 1)}
    assert res.fleet_seconds >= 0.3


# -- tail exchange (2-opt*) ----------------------------------------------------------


def _crossing() -> tuple[Problem, list[list[int]]]:
    """Two robots whose routes cross: each serves a task near its start, then the other's cluster.

    Swapping the two-task tails uncrosses them; no single pair's relocation
    or exchange, stop move or whole-route swap improves the crossing plan.
    """
    robots = (Robot("a", (0.0, 0.0), speed=1.0), Robot("b", (0.0, 10.0), speed=1.0))
    xy = [((1, 0), (2, 0)), ((1, 10), (2, 10)), ((20, 10), (21, 10)), ((22, 10), (23, 10)),
          ((20, 0), (21, 0)), ((22, 0), (23, 0))]  # fmt: skip
    tasks = tuple(Task(f"t{j}", p, d) for j, (p, d) in enumerate(xy))
    m = len(tasks)
    start = [[0, m, 2, m + 2, 3, m + 3], [1, m + 1, 4, m + 4, 5, m + 5]]
    return Problem(robots, tasks, "crossing"), start


def _capacity_one_optima(prob: Problem) -> dict[str, float]:
    """Least distance, makespan and delivery over every capacity-1 plan (brute force)."""
    m = prob.num_tasks
    pts = [np.array(r.start) for r in prob.robots]
    best = {"distance": math.inf, "makespan": math.inf, "delivery": math.inf}
    for perm in itertools.permutations(range(m)):
        for k in range(m + 1):
            dist = mk = dl = 0.0
            for i, part in enumerate((perm[:k], perm[k:])):
                t, at = 0.0, pts[i]
                for j in part:  # speed 1: time = distance
                    p, d = np.array(prob.tasks[j].pickup), np.array(prob.tasks[j].dropoff)
                    t += float(np.hypot(*(p - at)) + np.hypot(*(d - p)))
                    dl += t
                    at = d
                dist += t
                mk = max(mk, t)
            for name, v in (("distance", dist), ("makespan", mk), ("delivery", dl)):
                best[name] = min(best[name], v)
    return best


def test_only_the_tail_exchange_uncrosses_two_routes() -> None:
    """On the crossing plan every other move saves nothing; the tail pass uncrosses it."""
    prob, start = _crossing()
    ev = evaluator_for(prob, euclidean_costs(prob, stops=True))
    data = en.stop_data(ev)
    eng = Engine(data, 0)
    m, n = data.num_tasks, data.num_robots
    state = eng.state_from_routes(start)
    seq, nlen, F, B = state
    route_of, pos_of = eng._index(state)
    ch = np.zeros(n, np.bool_)
    order = np.arange(m)
    common = (m, seq, nlen, F, B, route_of, pos_of, *eng.arrays)
    cap, allowed, rclass = eng.rest
    assert en._relocate_pass(order, n, *common, cap, allowed, rclass, ch, eng.obj) == 0.0
    assert en._exchange_pass(order, eng.near, 12, *common, cap, allowed, ch, eng.obj) == 0.0
    assert en._stop_relocate_pass(*common, cap, ch, eng.obj) == 0.0
    assert en._route_swap_pass(*common, cap, allowed, rclass, ch, eng.obj) == 0.0
    assert eng.routes_of(state) == start
    tcls = en._tail_classes(m, n, *eng.arrays[:4], eng.inv_speed, allowed)
    before = ev.stop_value(start)
    saved = en._tail_pass(n, *common, cap, rclass, tcls, ch, eng.obj)
    routes = eng.routes_of(state)
    _check_plan(data, routes)
    assert saved > 1.0
    assert saved == pytest.approx(before - ev.stop_value(routes), rel=1e-12)


@pytest.mark.parametrize("objective", ["distance", "makespan", "delivery"])
def test_local_search_with_tails_reaches_the_brute_force_optimum(objective: str) -> None:
    """From the crossing plan the local search ends at the optimum, valued as the evaluator does."""
    prob, start = _crossing()
    ev = evaluator_for(prob, euclidean_costs(prob, stops=True), objective)
    data = en.stop_data(ev)
    _, weights = en.objective_weights(ev)
    eng = Engine(data, 0, weights=weights)
    state = eng.state_from_routes(start)
    saved = eng.local_search(state)
    routes = eng.routes_of(state)
    _check_plan(data, routes)
    assert ev.stop_value(routes) == pytest.approx(_capacity_one_optima(prob)[objective], rel=1e-9)
    tie = 0.0 if objective == "distance" else en.DISTANCE_TIE * eng.distance(state)
    assert eng.value(state) * eng.scale == pytest.approx(ev.stop_value(routes) + tie, rel=1e-12)
    assert saved == pytest.approx(eng.value(eng.state_from_routes(start)) - eng.value(state))


def _depot_data(seed: int, m: int = 10, n: int = 3) -> StopData:
    """Li & Lim-like: one depot for every robot (start and end), windows, loads, one speed."""
    rng = np.random.default_rng(seed)
    depot = rng.uniform(0, 10, 2)
    e = rng.uniform(0, 40, m)
    return StopData.from_points(
        np.tile(depot, (n, 1)),
        rng.uniform(0, 10, (m, 2)),
        rng.uniform(0, 10, (m, 2)),
        [tuple(depot)] * n,
        demand=rng.integers(1, 4, m).astype(float),
        capacity=np.full(n, 5.0),
        pickup_window=np.c_[e, e + rng.uniform(10, 60, m)],
        dropoff_window=np.c_[e, e + rng.uniform(30, 120, m)],
        pickup_service=rng.uniform(0, 2, m),
        dropoff_service=rng.uniform(0, 2, m),
        shift=np.tile([0.0, 200.0], (n, 1)),
    )


def _pass_saves_what_it_claims(
    data: StopData, seed: int, weights: tuple[float, ...], run: Callable[[Engine, en.State], float]
) -> float | None:
    """Greedy plan of ``data``, then ``run(eng, state)`` (one pass kernel on it): the plan
    stays feasible and the pass saved exactly what it returns. None if greedy left a task."""
    eng = Engine(data, seed, weights=weights)
    state = eng.empty_state()
    if eng.insert_all(state, list(range(data.num_tasks)), k_regret=1):
        return None
    before = eng.value(state)
    saved = run(eng, state)
    routes = eng.routes_of(state)
    _check_plan(data, routes)
    fresh = eng.state_from_routes(routes)  # the value of routes built from scratch
    assert saved == pytest.approx(before - eng.value(fresh), abs=1e-9)
    assert eng.value(state) == pytest.approx(eng.value(fresh), abs=1e-9)
    return saved


def _tail_pass(eng: Engine, state: en.State) -> float:
    seq, nlen, F, B = state
    route_of, pos_of = eng._index(state)
    cap, allowed, rclass = eng.rest
    m, n = eng.m, eng.n
    tcls = en._tail_classes(m, n, *eng.arrays[:4], eng.inv_speed, allowed)
    assert len(set(tcls)) == 1
    return float(
        en._tail_pass(
            n, m, seq, nlen, F, B, route_of, pos_of, *eng.arrays, cap, rclass, tcls,
            np.zeros(n, np.bool_), eng.obj,
        )
    )  # fmt: skip


def _block_pass(eng: Engine, state: en.State) -> float:
    seq, nlen, F, B = state
    route_of, pos_of = eng._index(state)
    cap, allowed, rclass = eng.rest
    return float(
        en._block_pass(
            eng.n, eng.m, seq, nlen, F, B, route_of, pos_of, *eng.arrays, cap, allowed, rclass,
            np.zeros(eng.n, np.bool_), eng.obj,
        )
    )  # fmt: skip


@pytest.mark.parametrize("weights", [(1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 2, 0.5, 3)])
def test_tail_pass_keeps_plans_feasible_and_saves_what_it_claims(
    weights: tuple[float, ...],
) -> None:
    """On loads and windows the tail pass applies feasible moves that save exactly what it says."""
    saved = [_pass_saves_what_it_claims(_depot_data(s), s, weights, _tail_pass) for s in range(12)]
    assert sum(1 for x in saved if x is not None and x > 0) >= 3


@pytest.mark.parametrize("weights", [(1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 2, 0.5, 3)])
def test_block_pass_keeps_plans_feasible_and_saves_what_it_claims(
    weights: tuple[float, ...],
) -> None:
    """Blocks of 2-3 requests move to feasible places and save exactly what the pass says."""
    moved = 0
    for seed in range(24):
        if seed % 2:  # loads and windows
            data = _depot_data(seed, m=12)
        else:  # one item at a time, open routes
            rng = np.random.default_rng(seed // 2)
            pts = rng.uniform(0, 10, (27, 2))
            data = StopData.from_points(pts[:3], pts[3:15], pts[15:])
        saved = _pass_saves_what_it_claims(data, seed, weights, _block_pass)
        moved += saved is not None and saved > 0
    assert moved >= 2


def test_tail_classes_ignore_the_start_only() -> None:
    """Robots trade tails when speed, end and skills agree, wherever they start."""
    pick, drop = [[1.0, 0.0], [2.0, 2.0]], [[1.0, 1.0], [3.0, 2.0]]
    starts = [[0.0, 0.0], [5.0, 5.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    allowed = np.ones((5, 2), bool)
    allowed[4, 1] = False
    data = StopData.from_points(
        starts, pick, drop, [None, None, None, (1.0, 1.0), None], speed=[1, 1, 2, 1, 1],
        allowed=allowed,
    )  # fmt: skip
    m, n = data.num_tasks, data.num_robots
    eng = Engine(data, 0)
    tcls = en._tail_classes(m, n, *eng.arrays[:4], eng.inv_speed, data.allowed)
    assert tcls[0] == tcls[1]
    assert len({int(tcls[0]), *(int(c) for c in tcls[2:])}) == 4


# -- long routes: the clock bounds every step ---------------------------------------


def test_batched_insertion_places_every_request_feasibly() -> None:
    """Batches of 3 (the hardest first) still give a complete feasible plan of that distance."""
    data = _random_data(3, m=12, n=3, tight=False)
    eng = Engine(data, 0)
    state = eng.empty_state()
    assert eng.insert_all(state, list(range(12)), k_regret=2, batch=3) == []
    assert _check_plan(data, eng.routes_of(state)) == pytest.approx(eng.distance(state))
    assert en.insert_batch(en.INSERT_BATCH_ABOVE) is None
    assert en.insert_batch(en.INSERT_BATCH_ABOVE + 1) == en.INSERT_BATCH


def test_a_large_instance_polishes_within_its_share_of_the_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """When the construction takes a visible share of the time (here: any) and the routes
    are long (here: any), one local-search pass is timed; new best plans get only the passes
    that fit in POLISH_SHARE (here: none), the last polish goes pass by pass, ruins are small
    and never a whole route, the clock is read after the first iteration, and the plan
    stays feasible and whole."""
    monkeypatch.setattr(en, "LARGE_SHARE", 0.0)
    monkeypatch.setattr(en, "LONG_ROUTE_STOPS", 0)
    monkeypatch.setattr(en, "POLISH_SHARE", 0.0)
    passes: list[int] = []
    polishes: list[int] = []
    local_search, alns = Engine.local_search, Engine.alns

    def counted(self: Engine, state: en.State, max_routes: int | None = None,
                max_passes: int = en.POLISH_PASSES) -> float:  # fmt: skip
        passes.append(max_passes)
        return local_search(self, state, max_routes, max_passes)

    def seen(self: Engine, *args: object, **kw: object) -> object:
        polishes.append(kw["polish"])  # type: ignore[arg-type]
        assert (kw["q_max"], kw["first_chunk"], kw["route_removal"]) == (en.LARGE_Q_MAX, 1, False)
        return alns(self, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(Engine, "local_search", counted)
    monkeypatch.setattr(Engine, "alns", seen)
    data = _random_data(5, m=10, n=3, tight=False)
    res = search(data, 1e6, 1, minimise_robots=False, max_iterations=60)
    assert passes and set(passes) == {1}
    assert polishes and set(polishes) == {0}
    assert _check_plan(data, res.routes) == pytest.approx(res.distance)


def test_a_large_instance_with_cheap_passes_searches_as_usual(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A construction that takes a visible share of the time but short routes (Li & Lim's
    1000 customers): the clock is read after the first iteration, nothing else changes."""
    monkeypatch.setattr(en, "LARGE_SHARE", 0.0)
    monkeypatch.setattr(en, "LONG_ROUTE_STOPS", 10**9)
    alns = Engine.alns
    kws: list[dict[str, object]] = []

    def seen(self: Engine, *args: object, **kw: object) -> object:
        kws.append(kw)
        return alns(self, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(Engine, "alns", seen)
    data = _random_data(5, m=10, n=3, tight=False)
    res = search(data, 1e6, 1, minimise_robots=False, max_iterations=60)
    assert kws and all(
        (k["q_max"], k["polish"], k["first_chunk"], k["route_removal"]) == (None, None, 1, True)
        for k in kws
    )
    assert _check_plan(data, res.routes) == pytest.approx(res.distance)
