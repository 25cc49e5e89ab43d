"""The ``aco`` colony for time objectives and fleets with skills.

Same bi-layer MAX-MIN colony as :mod:`mrta.solvers.aco` (the ants are built
by its construction kernel from the two pheromone layers), but every plan
is improved and compared by the exact objective of the
:class:`~mrta.objectives.CostEvaluator`:

- the first plan is the global cheapest insertion priced by the objective
  (:func:`mrta.solvers.greedy.exact_insertion`), or the warm start;
- each ant's plan is improved by :func:`mrta.solvers.route_search.search`
  (relocate, swap, 2-opt*, or-opt, 2-opt, all priced exactly);
- once the colony stagnates, ruin and recreate: a random task and its
  nearest tasks leave the best plan and go back one by one where the
  objective rises least, then local search; better plans replace the best;
- the assignment layer is zero for (task, robot) pairs the robot lacks the
  skills for, so no ant draws them and no move makes them.

Plans are compared by ``(objective value, total distance)``.
"""

from __future__ import annotations

import math

import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers import local_search as ls
from mrta.solvers import route_search as rs
from mrta.solvers.base import Budget, SolverOutput, usable_initial

#: Moves applied between two looks at the clock.
MOVES_PER_CHECK = 2_000


class TimedColony:
    """One run of the colony on ``evaluator``'s objective."""

    def __init__(
        self,
        costs: CostMatrices,
        params: object,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator,
        initial: list[list[int]] | None,
    ) -> None:
        from mrta.solvers.aco import ACOParams

        assert isinstance(params, ACOParams)
        self.p = params
        self.costs = costs
        self.ev = evaluator
        self.budget = budget
        self.initial = initial
        self.rng = np.random.default_rng(seed)
        n, m = costs.num_robots, costs.num_tasks
        self.n, self.m = n, m
        self.arrays = rs.kernel_arrays(evaluator)
        self.C, self.big = ls.giant_costs(costs)
        k = int(params.candidates)
        cand_out, _ = ls.candidate_lists(self.C, m, k)
        kc = cand_out.shape[1]
        self.cand = np.full((n + m, kc + 1), -1, dtype=np.int64)
        self.cand[:, :kc] = cand_out
        self.eta = np.zeros((n + m, kc + 1))
        if kc:
            rows = np.arange(n + m)[:, None]
            c = self.C[rows, cand_out]
            with np.errstate(divide="ignore", over="ignore"):
                e = (1.0 / (c + 1e-9)) ** params.beta
            self.eta[:, :kc] = np.where(c >= self.big, 0.0, e)
        self.near = rs.near_tasks(self.arrays[1], max(2 * k, 10))
        self.mask = np.asarray(evaluator.allowed.T, dtype=float)  # (m, n)
        self.tau_assign = self.mask.copy()
        self.tau_seq = np.ones((m, m))
        self.best: list[list[int]] | None = None
        self.best_key = (math.inf, math.inf)
        self.history: list[float] = []

    # -- pieces -------------------------------------------------------------

    def _improve(self, routes: list[list[int]]) -> tuple[list[list[int]], bool]:
        """Local search from ``routes``; (result, finished before the budget ended)."""
        R, K = rs.to_arrays(routes, self.n, self.m)
        S, T, L, inv_v, ready, tt, allowed, W = self.arrays
        while True:
            order = self.rng.permutation(self.m).astype(np.int64)
            _, done = rs.search(
                R, K, S, T, L, inv_v, ready, tt, allowed, W, self.near, order, MOVES_PER_CHECK
            )
            if done:
                return rs.from_arrays(R, K), True
            if self.budget.exhausted():
                return rs.from_arrays(R, K), False

    def _key(self, routes: list[list[int]]) -> tuple[float, float]:
        R, K = rs.to_arrays(routes, self.n, self.m)
        S, T, L, inv_v, ready, tt, _, W = self.arrays
        v, d = rs.plan_value(R, K, S, T, L, inv_v, ready, tt, W)
        return float(v), float(d)

    def _offer(self, routes: list[list[int]]) -> bool:
        key = self._key(routes)
        if self.best is None or self.ev.better(key, self.best_key):
            self.best = [list(r) for r in routes]
            self.best_key = key
            return True
        return False

    def _repair(self, routes: list[list[int]]) -> list[list[int]]:
        """Move tasks on robots that may not do them to their cheapest allowed place."""
        if not self.ev.restricted:
            return routes
        bad = [j for i, r in enumerate(routes) for j in r if not self.ev.allowed[i, j]]
        if not bad:
            return routes
        kept = [[j for j in r if self.ev.allowed[i, j]] for i, r in enumerate(routes)]
        R, K = rs.to_arrays(kept, self.n, self.m)
        tasks = np.array(bad, dtype=np.int64)
        rs.insert_tasks(R, K, tasks, False, len(bad), *self.arrays)
        return rs.from_arrays(R, K)

    def _ants(self, A: int) -> tuple[list[list[int]], float] | None:
        """One iteration; the iteration-best plan and value (None if the budget ended)."""
        from mrta.solvers.aco import _construct

        m, n = self.m, self.n
        u = self.rng.random((A, m, 2))
        order = np.empty((A, m), dtype=np.int64)
        counts = np.empty((A, n), dtype=np.int64)
        _construct(
            self.C, m, n, self.cand, self.eta, self.tau_assign, self.tau_seq,
            float(self.p.beta), float(self.p.q0), u, order, counts,
        )  # fmt: skip
        ib: list[list[int]] | None = None
        ib_key = (math.inf, math.inf)
        for a in range(A):
            routes, pos = [], 0
            for c in counts[a].tolist():
                routes.append(order[a, pos : pos + c].tolist())
                pos += c
            routes, finished = self._improve(self._repair(routes))
            key = self._key(routes)
            if ib is None or self.ev.better(key, ib_key):
                ib, ib_key = routes, key
            if not finished:
                self._offer(routes)
                return None
        assert ib is not None
        return ib, ib_key[0]

    def _update(self, routes: list[list[int]], value: float) -> None:
        rho = float(self.p.rho)
        lo = float(self.p.tau_ratio)
        for tau in (self.tau_assign, self.tau_seq):
            tau *= 1.0 - rho
            np.maximum(tau, lo, out=tau)
        amount = rho * self.best_key[0] / value if value > 0 else rho
        for i, r in enumerate(routes):
            prev = -1
            for j in r:
                self.tau_assign[j, i] += amount
                if prev >= 0:
                    self.tau_seq[prev, j] += amount
                prev = j
        np.minimum(self.tau_assign, 1.0, out=self.tau_assign)
        np.minimum(self.tau_seq, 1.0, out=self.tau_seq)
        self.tau_assign *= self.mask

    def _ruin_recreate(self, rounds: int) -> bool:
        """``rounds`` ruin-and-recreate steps from the best plan; True if one improved it."""
        assert self.best is not None
        m = self.m
        q = max(2, min(int(self.p.ruin_max), round(float(self.p.ruin_fraction) * m)))
        q = min(q, m)
        improved = False
        for _ in range(rounds):
            seed_task = int(self.rng.integers(m))
            pool = [seed_task] + [int(x) for x in self.near[seed_task] if x >= 0]
            removed = set(pool[:q])
            if len(removed) < q:  # few neighbours: top up at random
                extra = self.rng.permutation(m)
                for x in extra.tolist():
                    if len(removed) >= q:
                        break
                    removed.add(int(x))
            kept = [[j for j in r if j not in removed] for r in self.best]
            R, K = rs.to_arrays(kept, self.n, m)
            tasks = self.rng.permutation(np.array(sorted(removed), dtype=np.int64))
            rs.insert_tasks(R, K, tasks, False, len(tasks), *self.arrays)
            routes, finished = self._improve(rs.from_arrays(R, K))
            if self._offer(routes):
                improved = True
            if not finished or self.budget.exhausted():
                break
        return improved

    # -- main loop ------------------------------------------------------------

    def run(self) -> SolverOutput:
        from mrta.solvers.greedy import exact_insertion

        n, m = self.n, self.m
        p = self.p
        if m == 0:
            return SolverOutput([[] for _ in range(n)], self.ev.value([[]] * n), status="optimal")
        start = usable_initial(self.initial, self.ev)
        if start is None:
            start, _ = exact_insertion(self.ev, self.budget)
        self._offer(start)
        routes, _ = self._improve(start)
        self._offer(routes)
        stall = 0
        it = 0
        while it < p.iterations and not self.budget.exhausted():
            res = self._ants(int(p.ants))
            if res is None:
                break
            ib, ib_value = res
            improved = self._offer(ib)
            it += 1
            stall = 0 if improved else stall + 1
            if (
                stall >= p.stall
                and not self.budget.exhausted()
                and self._ruin_recreate(max(1, int(p.ants)))
            ):
                stall = 0
            assert self.best is not None
            if it % p.best_every == 0:
                self._update(self.best, self.best_key[0])
            else:
                self._update(ib, ib_value)
            self.history.append(self.best_key[0])
            self.budget.report(it, self.best_key[0])
            if p.patience and stall >= p.patience:
                break
        status = "feasible"
        if self.budget.exhausted():
            status = "interrupted" if self.budget.stop_requested else "time_limit"
        assert self.best is not None
        if not self.ev.feasible(self.best):
            raise NoSolutionError(
                "aco found no plan that avoids every impossible move (infinite cost)"
            )
        if not self.history:
            self.history.append(self.best_key[0])
        return SolverOutput(
            self.best,
            self.ev.value(self.best),
            num_iterations=max(it, 1),
            history=self.history,
            status=status,
        )
