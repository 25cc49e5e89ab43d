"""The ``aco`` colony for time objectives and fleets with skills.

Same bi-layer MAX-MIN colony as :mod:`mrta.solvers.aco` (the ants are built
by its construction kernel from the two pheromone layers), but every plan
is improved and compared by the exact objective of the
:class:`~mrta.objectives.CostEvaluator`:

- the first plan is the global cheapest insertion priced by the objective
  (:func:`mrta.solvers.greedy.exact_insertion`), or the warm start;
- each ant's plan is improved by :func:`mrta.solvers.route_search.search`
  (relocate, swap, 2-opt*, or-opt, 2-opt, all priced exactly);
- each iteration one ant is built from the pheromone layers and improved,
  then ``4 * ants`` steps of ruin and recreate run from the current plan: a
  random task (for makespan often one of the latest robot's) and its
  nearest tasks leave the plan and go back one by one where the objective
  rises least, then local search; the result becomes the current plan if it
  is better or only slightly worse in its summed terms (a threshold that
  shrinks to zero over the run), and the best plan ever seen feeds the
  pheromone;
- the assignment layer is zero for (task, robot) pairs the robot lacks the
  skills for, so no ant draws them and no move makes them.

Plans are compared by ``(objective value, total distance)``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from mrta.costs import CostMatrices
from mrta.errors import NoSolutionError
from mrta.objectives import CostEvaluator
from mrta.solvers import local_search as ls
from mrta.solvers import route_search as rs
from mrta.solvers.aco_ants import ACOParams, construct
from mrta.solvers.base import Budget, SolverOutput, usable_initial

#: Moves applied between two looks at the clock. Between two moves the search
#: may scan long (about a millisecond a move at 200 tasks), so a small number
#: keeps a solve within its time limit (the dispatcher re-plans in 0.2 s).
MOVES_PER_CHECK = 50

#: Most tasks one ruin removes here (each step is priced exactly, so many small
#: ruins beat few large ones: at 100 and 500 tasks, sizes of 3-10 found better
#: plans per CPU second than 15-30).
RUIN_MAX = 10

#: Ruin-and-recreate steps per iteration, per ``ants``: one ant's construction
#: and search costs about as much as a dozen small ruins at 100 tasks.
RUINS_PER_ANT = 4

#: Ruin and recreate accepts a plan worse than the current one by up to this
#: share of its summed part (distance and delivery terms, not the makespan:
#: one route decides that, so a worse makespan is no small step) at the start
#: of a run, shrinking to 0 at the end. Measured at 10 x 100 tasks: 0.003
#: beat 0 and 0.01 for delivery; plain descent was best for makespan.
ACCEPT = 0.003


class TimedColony:
    """One run of the colony on ``evaluator``'s objective."""

    def __init__(
        self,
        costs: CostMatrices,
        params: ACOParams,
        seed: int,
        budget: Budget,
        evaluator: CostEvaluator,
        initial: list[list[int]] | None,
    ) -> None:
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
            c = ls.arc_values(self.C, np.arange(n + m), cand_out)
            with np.errstate(divide="ignore", over="ignore"):
                e = (1.0 / (c + 1e-9)) ** params.beta
            self.eta[:, :kc] = np.where(c >= self.big, 0.0, e)
        self.near = rs.near_tasks(self.arrays[1], max(2 * k, 10))
        self.mask = np.asarray(evaluator.allowed.T, dtype=float)  # (m, n)
        self.tau_assign = self.mask.copy()
        # sequence pheromone on the candidate arcs only (all the construction reads)
        self.tau_seq = np.ones((m, kc + 1))
        self.tau_rest = 1.0  # arcs never deposited on (what the construction's fallback reads)
        self.best: list[list[int]] | None = None
        self.best_key = (math.inf, math.inf)
        self.current: list[list[int]] | None = None
        self.current_key = (math.inf, math.inf)
        self.current_summed = math.inf  # the current plan's value without its makespan term
        self.history: list[float] = []

    # -- pieces -------------------------------------------------------------

    def _improve(
        self, routes: list[list[int]], wake: np.ndarray | None = None
    ) -> tuple[list[list[int]], bool]:
        """Local search from ``routes``; (result, finished before the budget ended).

        ``wake`` lists the tasks to look at first (default all).
        """
        R, K = rs.to_arrays(routes, self.n, self.m)
        S, T, L, inv_v, ready, tt, allowed, W = self.arrays
        if wake is None:
            active = np.ones(self.m, dtype=np.bool_)
        else:
            active = np.zeros(self.m, dtype=np.bool_)
            active[wake] = True
        while True:
            order = self.rng.permutation(self.m).astype(np.int64)
            _, done = rs.search(
                R, K, S, T, L, inv_v, ready, tt, allowed, W, self.near, order,
                MOVES_PER_CHECK, active,
            )  # fmt: skip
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

    def _ant(self) -> list[list[int]] | None:
        """One ant's plan, locally improved (None if the budget ended during the search)."""
        m, n = self.m, self.n
        u = self.rng.random((1, m, 2))
        order = np.empty((1, m), dtype=np.int64)
        counts = np.empty((1, n), dtype=np.int64)
        # the construction reads sequence pheromone per candidate slot
        slots = self.cand[:m]
        seq = np.ones(self.cand.shape)
        seq[:m] = np.where(slots >= 0, self.tau_seq, 1.0)
        no_best = np.full(n + m, -1, dtype=np.int64)
        construct(
            self.C, m, n, self.cand, self.eta, self.tau_assign, seq, self.tau_rest,
            float(self.p.beta), float(self.p.q0), no_best, 1.0, u, order, counts,
        )  # fmt: skip
        routes, pos = [], 0
        for c in counts[0].tolist():
            routes.append(order[0, pos : pos + c].tolist())
            pos += c
        routes, finished = self._improve(self._repair(routes))
        self._offer(routes)
        return routes if finished else None

    def _update(self, routes: list[list[int]], value: float) -> None:
        rho = float(self.p.rho)
        lo = float(self.p.tau_ratio)
        for tau in (self.tau_assign, self.tau_seq):
            tau *= 1.0 - rho
            np.maximum(tau, lo, out=tau)
        self.tau_rest = max(lo, self.tau_rest * (1.0 - rho))
        amount = rho * self.best_key[0] / value if value > 0 else rho
        for i, r in enumerate(routes):
            self.tau_assign[r, i] += amount
        # the plan's task-to-task arcs that are candidate arcs, by (row, slot)
        arcs = np.array([(a, b) for r in routes for a, b in itertools.pairwise(r)], dtype=np.int64)
        if arcs.size:
            rows, slots = np.nonzero(self.cand[arcs[:, 0]] == arcs[:, 1:])
            self.tau_seq[arcs[rows, 0], slots] += amount
        np.minimum(self.tau_assign, 1.0, out=self.tau_assign)
        np.minimum(self.tau_seq, 1.0, out=self.tau_seq)
        self.tau_assign *= self.mask

    def _ruin_recreate(self, frac: float) -> bool:
        """One ruin-and-recreate step from the current plan; True if it beat the best.

        A random task (for makespan, half of the time one of the latest
        robot's) and its nearest tasks leave the plan and go back one by one
        where the objective rises least; local search follows. The result
        replaces the current plan if it is better, or worse by less than a
        threshold that shrinks from ``ACCEPT`` to 0 as the run goes on
        (``frac`` is the share of the run done).
        """
        assert self.current is not None
        m = self.m
        top = max(3, min(int(self.p.ruin_max), RUIN_MAX, round(float(self.p.ruin_fraction) * m)))
        q = min(int(self.rng.integers(3, top + 1)), m)
        cur = self.current
        if self.ev.w_makespan > 0 and self.rng.random() < 0.5:
            fin = [self.ev.route_stats(i, r)[1] if r else -1.0 for i, r in enumerate(cur)]
            late = cur[int(np.argmax(fin))]
            seed_task = int(late[int(self.rng.integers(len(late)))])
        else:
            seed_task = int(self.rng.integers(m))
        pool = [seed_task] + [int(x) for x in self.near[seed_task] if x >= 0]
        removed = set(pool[:q])
        kept = [[j for j in r if j not in removed] for r in cur]
        R, K = rs.to_arrays(kept, self.n, m)
        tasks = self.rng.permutation(np.array(sorted(removed), dtype=np.int64))
        rs.insert_tasks(R, K, tasks.copy(), False, len(tasks), *self.arrays)
        rebuilt = rs.from_arrays(R, K)
        changed = {i for i, (x, y) in enumerate(zip(rebuilt, cur, strict=True)) if x != y}
        wake = np.array([j for i in changed for j in rebuilt[i]], dtype=np.int64)
        routes, _ = self._improve(rebuilt, wake)
        key = self._key(routes)
        threshold = ACCEPT * max(0.0, 1.0 - frac) * self.current_summed
        if self.ev.better(key, self.current_key) or key[0] < self.current_key[0] + threshold:
            self._set_current(routes, key)
        return self._offer(routes)

    def _set_current(self, routes: list[list[int]], key: tuple[float, float]) -> None:
        """Make ``routes`` the plan ruin and recreate starts from."""
        self.current, self.current_key = routes, key
        ev = self.ev
        if ev.w_makespan == 0.0:
            self.current_summed = abs(key[0])
        else:  # the summed terms only: a worse makespan is no small step
            d, _, total = ev.components(routes)
            self.current_summed = ev.w_distance * d + ev.w_delivery * total

    # -- main loop ------------------------------------------------------------

    def _done_share(self, it: int) -> float:
        used = self.budget.used_fraction()
        if used is not None:
            return used
        return it / max(1, int(self.p.iterations))

    def run(self) -> SolverOutput:
        """Run the colony until its budget ends; the best plan found and its stats."""
        from mrta.solvers.greedy import exact_insertion

        n, m = self.n, self.m
        p = self.p
        if m == 0:
            return SolverOutput([[] for _ in range(n)], self.ev.value([[]] * n), status="optimal")
        start = usable_initial(self.initial, self.ev)
        if start is None:
            start, _ = exact_insertion(self.ev, self.budget, self.arrays)
        self._offer(start)
        routes, _ = self._improve(start)
        self._offer(routes)
        assert self.best is not None
        self._set_current(self.best, self.best_key)
        stall = 0
        it = 0
        while it < p.iterations and not self.budget.exhausted():
            before = self.best_key
            ant = self._ant()
            if ant is None:
                break
            improved = self.ev.better(self.best_key, before)
            ant_key = self._key(ant)
            if self.ev.better(ant_key, self.current_key):
                self._set_current(ant, ant_key)
            for _ in range(RUINS_PER_ANT * int(p.ants)):
                if self.budget.exhausted():
                    break
                improved |= self._ruin_recreate(self._done_share(it))
            it += 1
            stall = 0 if improved else stall + 1
            self._update(self.best, self.best_key[0])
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
