"""One robot's own view of routes: scores, insertion bids, route search and colony.

This is the agents' only door into the solvers: the insertion bids are
priced here from the robot's own rows of the cost matrices, and route order
comes from the library's route search (:func:`mrta.solvers.route_search.search`)
and bi-layer colony (:class:`mrta.solvers.aco.ACO`), called on a sub-problem
of the robot's own tasks. Re-pointing the agents at another route engine
means changing this module only.

A robot's contribution to the team objective (``w_d * distance + w_m *
makespan + w_l * delivery``) is its route's ``w_d * distance + w_m * finish
+ w_l * sum of drop-off completions``; a bid for a task is what inserting it
at its best place adds, except that the makespan term counts the robot's new
finish itself (the min-max auction rule: the robot that would finish
earliest wins), so an idle robot outbids a busy one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrta.costs import CostMatrices
from mrta.objectives import CostEvaluator, Objective

#: Relative tolerance under which two bids or scores count as equal.
TOL = 1e-9


@dataclass(frozen=True)
class RobotModel:
    """What one robot knows to price its own routes.

    Parameters
    ----------
    index
        The robot's index in the fleet (its agent id).
    S
        ``(m,)`` its start to each pickup (metres, ``inf``: impossible).
    T
        ``(m, m)`` drop-off to pickup between tasks (shared task knowledge).
    L
        ``(m,)`` loaded legs.
    speed, ready
        Its speed (m/s) and the time it is free at its start (s).
    task_time
        ``(m,)`` seconds from its arrival at a pickup to that drop-off done.
    allowed
        ``(m,)`` bool: it has the task's skills.
    objective
        The team objective.
    pickup_service, dropoff_service
        ``(m,)`` service seconds (to build sub-problems for the solvers).
    """

    index: int
    S: np.ndarray
    T: np.ndarray
    L: np.ndarray
    speed: float
    ready: float
    task_time: np.ndarray
    allowed: np.ndarray
    objective: Objective
    pickup_service: np.ndarray
    dropoff_service: np.ndarray

    @classmethod
    def of(cls, evaluator: CostEvaluator, robot: int) -> RobotModel:
        """Robot ``robot``'s rows of ``evaluator`` (a copy: agents keep their own state)."""
        c = evaluator.costs
        return cls(
            robot,
            np.array(c.S[robot], dtype=float),
            np.array(c.T, dtype=float),
            np.array(c.L, dtype=float),
            float(evaluator.speed[robot]),
            float(evaluator.ready[robot]),
            np.array(evaluator.task_time[robot], dtype=float),
            np.array(evaluator.allowed[robot], dtype=bool),
            evaluator.objective,
            np.array(evaluator.pickup_service, dtype=float),
            np.array(evaluator.dropoff_service, dtype=float),
        )

    @property
    def num_tasks(self) -> int:
        """Number of tasks ``m`` the robot knows of."""
        return int(self.L.shape[0])

    def weights(self) -> tuple[float, float, float]:
        """``(w_distance, w_makespan, w_delivery)``."""
        o = self.objective
        return o.weight("distance"), o.weight("makespan"), o.weight("delivery")

    def can_do(self, task: int) -> bool:
        """True if the robot has the skills of ``task`` and can reach its pickup."""
        return bool(self.allowed[task]) and math.isfinite(float(self.S[task]))

    # -- scores -------------------------------------------------------------

    def stats(self, route: Sequence[int]) -> tuple[float, float, float]:
        """``(distance, finish, sum of drop-off completions)`` of driving ``route``."""
        t = self.ready
        dist = total = 0.0
        prev = -1
        for j in route:
            leg = float(self.S[j] if prev < 0 else self.T[prev, j])
            dist += leg + float(self.L[j])
            t += leg / self.speed + float(self.task_time[j])
            total += t
            prev = int(j)
        return dist, t, total

    def score(self, route: Sequence[int]) -> float:
        """The route's part of the team objective (makespan counted as its finish)."""
        wd, wm, wl = self.weights()
        d, f, s = self.stats(route)
        return wd * d + (wm * f if route else 0.0) + wl * s

    def best_insertion(self, route: Sequence[int], task: int) -> tuple[float, int, float]:
        """``(bid, position, distance added)`` of ``task``'s best place in ``route``.

        The bid is ``inf`` (position -1) when the robot cannot do the task.
        Ties go to the smaller distance, then the earlier position. O(len(route)).
        """
        if not self.can_do(task):
            return math.inf, -1, math.inf
        wd, wm, wl = self.weights()
        v = self.speed
        k = len(route)
        done = []  # completion time of each stop of the route
        t = self.ready
        prev = -1
        for j in route:
            t += float(self.S[j] if prev < 0 else self.T[prev, j]) / v + float(self.task_time[j])
            done.append(t)
            prev = int(j)
        finish = t
        best = (math.inf, math.inf, -1)
        tt_u = float(self.task_time[task])
        for q in range(k + 1):
            pb = route[q - 1] if q > 0 else -1
            nb = route[q] if q < k else -1
            enter = float(self.S[task] if pb < 0 else self.T[pb, task])
            if not math.isfinite(enter):
                continue
            t0 = done[q - 1] if q > 0 else self.ready
            done_u = t0 + enter / v + tt_u
            if nb >= 0:
                old = float(self.S[nb] if pb < 0 else self.T[pb, nb])
                out = float(self.T[task, nb])
                if not math.isfinite(out):
                    continue
                d_dist = enter + float(self.L[task]) + out - old
                shift = (enter + out - old) / v + tt_u
                d_sum = done_u + shift * (k - q)
                new_finish = finish + shift
            else:
                d_dist = enter + float(self.L[task])
                d_sum = done_u
                new_finish = done_u
            bid = wd * d_dist + wl * d_sum + wm * new_finish
            key = (bid, d_dist, q)
            if _less(key, best):
                best = key
        return best[0], best[2], best[1]

    # -- route order ----------------------------------------------------------

    def sub_evaluator(self, tasks: Sequence[int]) -> CostEvaluator:
        """A one-robot evaluator over ``tasks`` (indices into this model), for the solvers."""
        idx = np.asarray(list(tasks), dtype=np.intp)
        costs = CostMatrices(
            self.S[idx][None, :], self.T[np.ix_(idx, idx)], self.L[idx], metric="agent"
        )
        return CostEvaluator(
            costs,
            self.objective,
            speed=[self.speed],
            ready=[self.ready],
            pickup_service=self.pickup_service[idx],
            dropoff_service=self.dropoff_service[idx],
            allowed=self.allowed[idx][None, :],
        )

    def improve(self, route: Sequence[int]) -> list[int]:
        """``route`` re-ordered by the library's route search (or-opt, 2-opt) on its own tasks."""
        route = [int(j) for j in route]
        if len(route) < 3:
            return self._best_small(route)
        from mrta.solvers import route_search as rs

        ev = self.sub_evaluator(route)
        S, T, L, inv_v, ready, tt, allowed, W = rs.kernel_arrays(ev)
        k = len(route)
        R, K = rs.to_arrays([list(range(k))], 1, k)
        near = rs.near_tasks(T, min(10, k - 1))
        order = np.arange(k, dtype=np.int64)
        active = np.ones(k, dtype=np.bool_)
        finished = False
        while not finished:
            _, finished = rs.search(
                R, K, S, T, L, inv_v, ready, tt, allowed, W, near, order, 10_000, active
            )
        new = [route[j] for j in rs.from_arrays(R, K)[0]]
        return (
            new
            if self.score(new) < self.score(route) - TOL * max(1.0, self.score(route))
            else route
        )

    def colony(self, route: Sequence[int], seed: int, iterations: int = 60) -> list[int]:
        """``route`` re-ordered by the bi-layer colony on the robot's own tasks."""
        route = [int(j) for j in route]
        if len(route) < 4:
            return self._best_small(route)
        ev = self.sub_evaluator(route)
        out = _run_colony(ev, [list(range(len(route)))], seed, iterations)
        new = [route[j] for j in out[0]]
        return (
            new
            if self.score(new) < self.score(route) - TOL * max(1.0, self.score(route))
            else route
        )

    def _best_small(self, route: list[int]) -> list[int]:
        """The best order of up to 3 tasks, by trying them all."""
        from itertools import permutations

        best = route
        for perm in permutations(route):
            cand = list(perm)
            if self.score(cand) < self.score(best) - TOL * max(1.0, self.score(best)):
                best = cand
        return best


def _less(a: tuple[float, float, int], b: tuple[float, float, int]) -> bool:
    """Lexicographic ``a < b`` on (bid, distance, position) with a relative tolerance."""
    for x, y in zip(a[:2], b[:2], strict=True):
        if not math.isfinite(y):
            return math.isfinite(x)
        tol = TOL * max(1.0, abs(y))
        if x < y - tol:
            return True
        if x > y + tol:
            return False
    return a[2] < b[2]


def _run_colony(
    evaluator: CostEvaluator, initial: list[list[int]], seed: int, iterations: int
) -> list[list[int]]:
    """The library's ``aco`` on a small sub-problem, warm-started from ``initial``."""
    from mrta.solvers import Budget, get_solver

    solver = get_solver("aco")
    params = solver.Params(iterations=iterations, patience=max(10, iterations // 3))
    out = solver.solve(evaluator.costs, params, seed, Budget(None), evaluator, initial)
    return [list(map(int, r)) for r in out.routes]


def pair_evaluator(
    a: RobotModel,
    b_S: np.ndarray,
    b_speed: float,
    b_ready: float,
    b_allowed: np.ndarray,
    tasks: Sequence[int],
) -> CostEvaluator:
    """A two-robot evaluator over ``tasks``: robot ``a`` (row 0) and a neighbour (row 1).

    The neighbour's start row, speed, ready time and skills come from its message.
    """
    idx = np.asarray(list(tasks), dtype=np.intp)
    S = np.vstack([a.S[idx], np.asarray(b_S, dtype=float)[idx]])
    costs = CostMatrices(S, a.T[np.ix_(idx, idx)], a.L[idx], metric="agent")
    return CostEvaluator(
        costs,
        a.objective,
        speed=[a.speed, b_speed],
        ready=[a.ready, b_ready],
        pickup_service=a.pickup_service[idx],
        dropoff_service=a.dropoff_service[idx],
        allowed=np.vstack([a.allowed[idx], np.asarray(b_allowed, dtype=bool)[idx]]),
    )


def split_pair(
    evaluator: CostEvaluator, initial: list[list[int]], seed: int, iterations: int = 80
) -> list[list[int]]:
    """The colony's best two-robot plan of ``evaluator``'s tasks, warm-started from ``initial``."""
    return _run_colony(evaluator, initial, seed, iterations)


__all__ = ["TOL", "RobotModel", "pair_evaluator", "split_pair"]
