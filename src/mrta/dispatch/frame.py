"""The static sub-problem of one moment: ready robots, open tasks, one evaluator.

At an event the dispatcher freezes the fleet into a :class:`Frame`: every
working robot is ready at a point at a time (a robot carrying an item at that
item's drop-off, when it will have delivered it; any other at its position,
now), and the open tasks (released, not yet picked up) are to be done. Times
in a frame are seconds from the frame's ``now``; they are priced by the
:class:`~mrta.objectives.CostEvaluator` of :mod:`mrta.objectives`, the one
place the objective is computed.

Because every drop-off time is measured from the same ``now``, the sum of
completion times differs from the sum of delivery times ``completion -
release`` by a constant (the waiting already elapsed), so minimising one
minimises the other.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrta.costs import CostMatrices
from mrta.objectives import CostEvaluator, Objective, evaluator_for
from mrta.problem import Problem
from mrta.solvers import route_search as rs

Routes = list[list[int]]


@dataclass(frozen=True)
class Frame:
    """A static sub-problem: ready robots and open tasks, with their evaluator.

    Attributes
    ----------
    now
        Absolute time (s) that frame times are measured from.
    problem
        The working robots, each starting where it is ready (``ready`` in
        seconds from ``now``), and the open tasks.
    evaluator
        The objective on the frame's cost matrices (``S`` from each robot's
        ready point, ``T``, ``L``).
    """

    now: float
    problem: Problem
    evaluator: CostEvaluator

    @classmethod
    def build(
        cls, now: float, problem: Problem, costs: CostMatrices, objective: Objective
    ) -> Frame:
        """The frame of ``problem`` on ``costs`` for ``objective``."""
        return cls(now, problem, evaluator_for(problem, costs, objective))

    @property
    def robot_ids(self) -> tuple[str, ...]:
        """Robots in matrix order."""
        return tuple(r.id for r in self.problem.robots)

    @property
    def task_ids(self) -> tuple[str, ...]:
        """Open tasks in matrix order."""
        return tuple(t.id for t in self.problem.tasks)

    @property
    def num_robots(self) -> int:
        """Robots in the frame."""
        return self.problem.num_robots

    @property
    def num_tasks(self) -> int:
        """Open tasks in the frame."""
        return self.problem.num_tasks

    def key(self, routes: Sequence[Sequence[int]]) -> tuple[float, ...]:
        """``(objective value, total distance)`` of a plan given as index routes."""
        return self.evaluator.key(routes)

    def feasible(self, routes: Sequence[Sequence[int]]) -> bool:
        """True if every task is done once, by an allowed robot, over finite legs."""
        if sorted(j for r in routes for j in r) != list(range(self.num_tasks)):
            return False
        return self.evaluator.feasible(routes)

    def times(self, routes: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
        """Absolute ``(arrival at pickup, drop-off completion)`` of each task (s)."""
        arrive, done = self.evaluator.schedule(routes)
        return arrive + self.now, done + self.now

    def insert(self, routes: Sequence[Sequence[int]], tasks: Sequence[int]) -> Routes:
        """``routes`` with ``tasks`` inserted in turn, each where it raises the objective least.

        Tasks no robot of the frame may do, or that no robot can reach by
        finite legs (walled off on a map), are left out.
        """
        ev = self.evaluator
        R, K = rs.to_arrays([list(r) for r in routes], self.num_robots, self.num_tasks)
        todo = np.array([j for j in tasks if ev.allowed[:, j].any()], dtype=np.int64)
        new = set(todo.tolist())  # (the kernel marks inserted tasks -1 in todo)
        if len(todo):
            rs.insert_tasks(R, K, todo, False, len(todo), *rs.kernel_arrays(ev))
        out = rs.from_arrays(R, K)
        # The kernels price impossible legs as a large finite cost: drop what they forced in.
        S, T = ev.costs.S, ev.costs.T
        for i, route in enumerate(out):
            kept: list[int] = []
            for j in route:
                leg = S[i, j] if not kept else T[kept[-1], j]
                if j in new and not np.isfinite(leg):
                    continue
                kept.append(j)
            out[i] = kept
        return out

    def restrict(self, keep: Sequence[int]) -> Frame:
        """The frame with only the tasks ``keep`` (in that order)."""
        idx = np.asarray(keep, dtype=np.intp)
        c = self.evaluator.costs
        costs = CostMatrices(c.S[:, idx], c.T[np.ix_(idx, idx)], c.L[idx], metric=c.metric)
        tasks = tuple(self.problem.tasks[j] for j in idx)
        problem = Problem(self.problem.robots, tasks, self.problem.name)
        return Frame.build(self.now, problem, costs, self.evaluator.objective)
