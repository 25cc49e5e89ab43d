"""The static sub-problem of one moment, its route times and cheapest insertion.

At an event the dispatcher freezes the fleet into a :class:`Frame`: every
working robot is ready at a point at a time (a robot carrying an item at that
item's drop-off, when it will have delivered it; any other at its position,
now), and the open tasks (released, not yet picked up) are to be done. Times
in a frame are seconds from the frame's ``now``; they follow the times of
:mod:`mrta.objectives`:

- arrival at the first pickup ``j1`` of robot ``i`` = ``ready_i + S[i, j1] / v_i``;
- completion of ``j`` = arrival at its pickup + ``pickup_service_j`` +
  ``L[j] / v_i`` + ``dropoff_service_j``;
- arrival at the next pickup ``k`` = completion of ``j`` + ``T[j, k] / v_i``.

The objective is ``w_distance * distance + w_makespan * makespan +
w_delivery * sum of completion times``, ties broken by distance. Because
every completion time is measured from the same ``now``, the sum differs from
the sum of delivery times ``completion - release`` by a constant (the waiting
already elapsed), so minimising one minimises the other.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mrta.costs import CostMatrices

Routes = list[list[int]]


@dataclass(frozen=True)
class Frame:
    """A static sub-problem: ready robots, open tasks, their costs and the weights.

    Attributes
    ----------
    now
        Absolute time (s) that frame times are measured from.
    robot_ids, task_ids
        Robots (working ones) and open tasks, in matrix order.
    costs
        ``S`` from each robot's ready point, ``T``, ``L`` of the open tasks.
    speed, ready
        ``(n,)`` speeds (m/s) and ready times (s from ``now``).
    service
        ``(m,)`` pickup + drop-off service time of each task (s).
    allowed
        ``(n, m)`` True where the robot has every skill the task needs.
    weights
        Objective weights over ``distance``, ``makespan``, ``delivery``.
    """

    now: float
    robot_ids: tuple[str, ...]
    task_ids: tuple[str, ...]
    costs: CostMatrices
    speed: np.ndarray
    ready: np.ndarray
    service: np.ndarray
    allowed: np.ndarray
    weights: Mapping[str, float]

    @property
    def num_robots(self) -> int:
        """Robots in the frame."""
        return len(self.robot_ids)

    @property
    def num_tasks(self) -> int:
        """Open tasks in the frame."""
        return len(self.task_ids)

    def route_times(self, i: int, route: Sequence[int]) -> list[tuple[float, float]]:
        """``(arrival at pickup, completion of drop-off)`` of each task of robot ``i``, in s."""
        S, T, L = self.costs.S, self.costs.T, self.costs.L
        v = float(self.speed[i])
        t = float(self.ready[i])
        out = []
        prev = -1
        for j in route:
            t += (S[i, j] if prev < 0 else T[prev, j]) / v
            done = t + float(self.service[j]) + L[j] / v
            out.append((t, float(done)))
            t = float(done)
            prev = j
        return out

    def route_measures(self, i: int, route: Sequence[int]) -> tuple[float, float, float]:
        """``(distance, end time, sum of completion times)`` of robot ``i`` driving ``route``."""
        dist = self.costs.route_cost(i, route)
        times = self.route_times(i, route)
        end = times[-1][1] if times else float(self.ready[i])
        return dist, end, float(sum(done for _, done in times))

    def value(self, routes: Sequence[Sequence[int]]) -> tuple[float, float]:
        """``(objective value, total distance)`` of a plan given as index routes."""
        dist = 0.0
        end = float(self.ready.max()) if self.num_robots else 0.0
        total_done = 0.0
        for i, route in enumerate(routes):
            d, e, s = self.route_measures(i, route)
            dist += d
            end = max(end, e)
            total_done += s
        w = self.weights
        value = (
            w.get("distance", 0.0) * dist
            + w.get("makespan", 0.0) * end
            + w.get("delivery", 0.0) * total_done
        )
        return value, dist

    def feasible(self, routes: Sequence[Sequence[int]]) -> bool:
        """True if every task is done once, by an allowed robot, over finite legs."""
        seen = [j for r in routes for j in r]
        if sorted(seen) != list(range(self.num_tasks)):
            return False
        for i, r in enumerate(routes):
            if any(not self.allowed[i, j] for j in r):
                return False
            if not np.isfinite(self.costs.route_cost(i, r)):
                return False
        return True

    def insertion(self, routes: Sequence[Sequence[int]], u: int) -> tuple[int, int] | None:
        """Cheapest ``(robot, position)`` at which to insert task ``u`` (``None``: nowhere).

        Cheapest in the objective, ties broken by added distance, then by the
        lowest robot and position.
        """
        S, T, L = self.costs.S, self.costs.T, self.costs.L
        w_d = self.weights.get("distance", 0.0)
        w_m = self.weights.get("makespan", 0.0)
        w_del = self.weights.get("delivery", 0.0)
        ends = np.array([self.route_measures(i, r)[1] for i, r in enumerate(routes)])
        if len(ends) == 0:
            return None
        order = np.argsort(-ends, kind="stable")
        top = float(ends[order[0]])
        second = float(ends[order[1]]) if len(ends) > 1 else -np.inf
        best: tuple[float, float, int, int] | None = None
        for i, route in enumerate(routes):
            if not self.allowed[i, u]:
                continue
            v = float(self.speed[i])
            q = len(route)
            r = np.asarray(route, dtype=np.intp)
            times = self.route_times(i, route)
            t_prev = np.array([float(self.ready[i])] + [done for _, done in times])
            # Cost from the node before each gap (start, then each task) to u ...
            into = np.concatenate([[S[i, u]], T[r, u]]) if q else np.array([S[i, u]])
            # ... and the leg that the insertion replaces (none after the last task).
            out_u = np.concatenate([T[u, r], [0.0]]) if q else np.array([0.0])
            old = np.concatenate([[S[i, r[0]]], T[r[:-1], r[1:]], [0.0]]) if q else np.array([0.0])
            with np.errstate(invalid="ignore"):
                add_dist = into + L[u] + out_u - old
                shift = (into + out_u - old) / v + self.service[u] + L[u] / v
            done_u = t_prev + into / v + self.service[u] + L[u] / v
            after = q - np.arange(q + 1)  # tasks that follow the gap
            delivery = done_u + after * np.where(after > 0, shift, 0.0)
            end_i = np.where(after > 0, ends[i] + shift, done_u)
            others = second if i == order[0] else top
            makespan = np.maximum(end_i, others) - top
            delta = w_d * add_dist + w_m * makespan + w_del * delivery
            for k in range(q + 1):
                if not (np.isfinite(delta[k]) and np.isfinite(add_dist[k])):
                    continue
                cand = (float(delta[k]), float(add_dist[k]), i, k)
                if best is None or cand[:2] < best[:2]:
                    best = cand
        return None if best is None else (best[2], best[3])


def parse_weights(objective: str) -> dict[str, float]:
    """Weights of an objective name (``"delivery"``, ``"distance=1,makespan=0.5"``)."""
    from mrta.errors import InputError

    names = ("distance", "makespan", "delivery")
    text = objective.strip()
    if text in names:
        return {text: 1.0}
    weights: dict[str, float] = {}
    for part in text.split(","):
        key, sep, val = part.partition("=")
        key = key.strip()
        if not sep or key not in names or key in weights:
            raise InputError(
                f"objective {objective!r}: expected one of {', '.join(names)} or "
                "weights like 'distance=1,makespan=0.5'"
            )
        try:
            weights[key] = float(val)
        except ValueError:
            raise InputError(f"objective {objective!r}: {val.strip()!r} is not a number") from None
        if not np.isfinite(weights[key]) or weights[key] < 0:
            raise InputError(f"objective {objective!r}: weight of {key} must be >= 0")
    return weights
