"""Pareto fronts of two objectives: what finishing early costs in distance.

Two ways to find the non-dominated plans for objectives ``(f, g)``, e.g.
``("distance", "makespan")``:

- ``milp`` (exact; the epsilon-constraint method): the first point is the
  lexicographic optimum of ``f`` then ``g``; each next one minimises ``f``
  subject to ``g`` below the last point's ``g`` (by a relative 1e-5), again
  with ``g`` minimised among the plans of least ``f``. When HiGHS proves the
  next problem infeasible the front is complete; a point whose two solves
  were both proven optimal is marked proven (it is Pareto-optimal).
  Distance and makespan use the set-partitioning model up to
  ``enumerate_max_tasks`` tasks; pairs with delivery the same model over
  every robot's Pareto-optimal orders of every subset up to 10 tasks
  (:class:`~mrta.solvers.milp_fleet.LabelColumns`), the arc-flow model above.
- any other solver (e.g. ``aco``): a weighted-sum sweep. The two anchors
  (``f`` alone, ``g`` alone) set the scales; then ``points`` weightings
  ``a f / f* + (1 - a) g / g*`` between them, each run warm-started from the
  plan found for the nearest weighting. Every plan a run returns goes to an
  archive; the front is its non-dominated part. Weighted sums can only find
  points on the convex hull of the front, so this is an approximation.

The time limit covers the whole front; when it runs out the points found so
far are returned and the front is marked incomplete.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, NoSolutionError
from mrta.objectives import COMPONENTS, evaluator_for
from mrta.plan import Evaluation, Plan, evaluate, plan_to_dict
from mrta.problem import Problem
from mrta.result import solve
from mrta.solvers import Budget, get_solver, make_params
from mrta.solvers.base import usable_initial
from mrta.solvers.greedy import exact_insertion
from mrta.solvers.milp import MILP, MILPParams
from mrta.solvers.milp_fleet import (
    LABEL_MAX_TASKS,
    FleetOutcome,
    InfeasibleError,
    LabelColumns,
    RouteColumns,
    solve_fleet,
    solve_labels,
    solve_partition,
)

#: Relative step by which each next point must improve the second objective
#: (well above the tolerance within which a plan meets a cap, ``within_cap``).
STEP = 1e-5

#: Units of each objective in tables and pictures.
UNITS = {"distance": "m", "makespan": "s", "delivery": "s"}
LABELS = {
    "distance": "total distance (m)",
    "makespan": "makespan (s)",
    "delivery": "sum of delivery times (s)",
}


@dataclass(frozen=True)
class FrontPoint:
    """One plan of a front.

    Attributes
    ----------
    plan
        The plan.
    evaluation
        Its scores (objective: the first of the two).
    values
        The two objective values.
    proven
        True if the plan is proven Pareto-optimal (``milp``, both solves optimal).
    """

    plan: Plan
    evaluation: Evaluation
    values: tuple[float, float]
    proven: bool = False


@dataclass
class ParetoFront:
    """The non-dominated plans found for two objectives, by increasing first objective.

    Attributes
    ----------
    objectives
        The two objective names.
    points
        Non-dominated points, first objective ascending.
    solver
        ``"milp"`` (epsilon constraints) or the solver of the weighted-sum sweep.
    complete
        ``milp``: the next step was proven infeasible and every point proven
        Pareto-optimal (so no point is missing); weighted sums: every planned
        run was made before the time limit.
    runtime_s
        Wall time of the whole sweep in seconds.
    num_solves
        Solver runs made.
    """

    objectives: tuple[str, str]
    points: list[FrontPoint] = field(default_factory=list)
    solver: str = "milp"
    complete: bool = False
    runtime_s: float = 0.0
    num_solves: int = 0

    def table(self) -> str:
        """The front as a text table, one row per point."""
        head = (
            "point",
            "distance (m)",
            "makespan (s)",
            "delivery sum (s)",
            "mean delivery (s)",
            "robots used",
            "proven",
        )
        rows = [head]
        for k, p in enumerate(self.points):
            ev = p.evaluation
            used = sum(1 for s in ev.robots.values() if s.num_tasks)
            rows.append(
                (
                    str(k),
                    f"{ev.total_distance:.2f}",
                    f"{ev.makespan:.1f}",
                    f"{ev.total_delivery_time:.1f}",
                    f"{ev.mean_delivery_time:.1f}",
                    str(used),
                    "yes" if p.proven else "no",
                )
            )
        widths = [max(len(r[c]) for r in rows) for c in range(len(head))]
        lines = ["  ".join(f"{r[c]:>{widths[c]}}" for c in range(len(head))) for r in rows]
        lines.insert(1, "-" * len(lines[0]))
        return "\n".join(lines)

    def summary(self) -> str:
        """One line: how many points, how, complete or not, how long."""
        how = (
            "epsilon constraints (milp)"
            if self.solver == "milp"
            else f"weighted sums ({self.solver})"
        )
        state = "complete" if self.complete else "incomplete (time limit)"
        proven = sum(p.proven for p in self.points)
        return (
            f"{len(self.points)} non-dominated plans for {self.objectives[0]} vs "
            f"{self.objectives[1]} by {how}, {state}; {proven} proven Pareto-optimal; "
            f"{self.num_solves} solves in {self.runtime_s:.1f} s"
        )

    def write(self, problem: Problem, out_dir: str | Path) -> list[Path]:
        """Write ``point-KK.json`` plan files, ``front.json`` and ``front.png`` to ``out_dir``."""
        from mrta.plotting import plot_front

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)  # the CLI passes a fresh temporary folder
        written = []
        for k, p in enumerate(self.points):
            path = out / f"point-{k:02d}.json"
            data = plan_to_dict(
                problem,
                p.plan,
                p.evaluation,
                solver=self.solver,
                pareto={
                    "objectives": list(self.objectives),
                    "values": list(p.values),
                    "point": k,
                    "proven": p.proven,
                },
            )
            path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
            written.append(path)
        summary = {
            "instance": problem.name,
            "objectives": list(self.objectives),
            "solver": self.solver,
            "complete": self.complete,
            "runtime_s": self.runtime_s,
            "points": [
                {"file": f"point-{k:02d}.json", "values": list(p.values), "proven": p.proven}
                for k, p in enumerate(self.points)
            ],
        }
        (out / "front.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        written.append(out / "front.json")
        picture = out / "front.png"
        plot_front(
            [p.values for p in self.points],
            [p.proven for p in self.points],
            picture,
            labels=(LABELS[self.objectives[0]], LABELS[self.objectives[1]]),
            title=(
                f"{problem.name}: {len(self.points)} non-dominated plans "
                f"({'epsilon constraints' if self.solver == 'milp' else 'weighted sums'}, "
                f"{self.solver}{'' if self.complete else ', incomplete'})"
            ),
        )
        written.append(picture)
        return written


def parse_pair(text: str | Sequence[str]) -> tuple[str, str]:
    """Two distinct objective names from ``"distance,makespan"`` (or a pair).

    Raises
    ------
    InputError
        Unless there are exactly two distinct names of :data:`~mrta.objectives.COMPONENTS`.
    """
    names = [s.strip() for s in text.split(",")] if isinstance(text, str) else list(text)
    if len(names) != 2 or names[0] == names[1]:
        raise InputError(
            f"objectives: give two different names such as distance,makespan, got {text!r}"
        )
    for name in names:
        if name not in COMPONENTS:
            raise InputError(f"unknown objective {name!r}; choose two of {', '.join(COMPONENTS)}")
    return names[0], names[1]


def pareto_front(
    problem: Problem,
    objectives: str | Sequence[str] = ("distance", "makespan"),
    *,
    solver: str = "milp",
    time_limit: float = 60.0,
    costs: CostMatrices | None = None,
    seed: int = 0,
    points: int = 8,
    params: Mapping[str, Any] | None = None,
    budget: Budget | None = None,
) -> ParetoFront:
    """The non-dominated plans of ``problem`` for two objectives.

    Parameters
    ----------
    problem
        The instance.
    objectives
        Two of ``distance``, ``makespan``, ``delivery``.
    solver
        ``"milp"`` for the exact epsilon-constraint sweep; any other
        registered solver for a weighted-sum sweep.
    time_limit
        Seconds for the whole front.
    costs
        Cost matrices (Euclidean if not given).
    seed
        Seed of a stochastic solver.
    points
        Weightings between the two anchors in a weighted-sum sweep.
    params
        Solver parameters (``milp``: e.g. ``enumerate_max_tasks``).
    budget
        A budget to use instead of ``time_limit`` (lets a caller stop it).

    Raises
    ------
    InputError
        For bad objectives, solver, parameters or limits.

    Examples
    --------
    >>> from mrta.generate import paper_scenario
    >>> front = pareto_front(paper_scenario(4, seed=1), time_limit=30)
    >>> front.complete, front.points[0].values[0] <= front.points[-1].values[0]
    (True, True)
    """
    pair = parse_pair(objectives)
    if not isinstance(points, int) or points < 0:
        raise InputError(f"points must be an integer >= 0, got {points!r}")
    impl = get_solver(solver)
    if budget is None:
        budget = Budget(time_limit)
    if costs is None:
        costs = euclidean_costs(problem)
    if costs.num_robots != problem.num_robots or costs.num_tasks != problem.num_tasks:
        raise InputError("cost matrices do not match the problem's robots and tasks")
    t0 = time.perf_counter()
    if solver == "milp":
        front = _epsilon_constraint(problem, costs, pair, make_params(impl.Params, params), budget)
    else:
        front = _weighted_sums(problem, costs, pair, solver, seed, points, params, budget)
    front.runtime_s = time.perf_counter() - t0
    return front


def _point(
    problem: Problem,
    costs: CostMatrices,
    pair: tuple[str, str],
    routes: list[list[int]],
    proven: bool,
) -> FrontPoint:
    plan = Plan.from_indices(problem, routes)
    ev = evaluate(problem, plan, costs, pair[0])
    values = {
        "distance": ev.total_distance,
        "makespan": ev.makespan,
        "delivery": ev.total_delivery_time,
    }
    return FrontPoint(plan, ev, (values[pair[0]], values[pair[1]]), proven)


def _epsilon_constraint(
    problem: Problem,
    costs: CostMatrices,
    pair: tuple[str, str],
    params: MILPParams,
    budget: Budget,
) -> ParetoFront:
    f, g = pair
    m = costs.num_tasks
    evs = {name: evaluator_for(problem, costs, name) for name in pair}
    front = ParetoFront(pair, solver="milp")
    if m == 0:
        front.points.append(_point(problem, costs, pair, [[] for _ in problem.robots], True))
        front.complete = True
        return front

    routes_by_subset: list[RouteColumns] = []
    labels: list[LabelColumns] = []

    def capped(
        name: str, caps: dict[str, float], starts: list[list[list[int]] | None]
    ) -> FleetOutcome:
        front.num_solves += 1
        ev = evs[name]
        if not caps and ev.is_distance:  # the fast distance model
            out = MILP().solve(costs, params, 0, budget, ev, starts[0])
            lower = -math.inf if out.lower_bound is None else out.lower_bound
            return FleetOutcome(out.routes, out.cost, lower, out.status, out.num_iterations)
        if m <= params.enumerate_max_tasks and set(caps) | {name} <= {"distance", "makespan"}:
            # Both objectives use the least-distance order of every subset: enumerate once.
            if not routes_by_subset:
                routes_by_subset.append(RouteColumns(ev, 1.0, 0.0))
            return solve_partition(ev, params, budget, starts, caps, routes_by_subset[0])
        if m <= min(params.enumerate_max_tasks, LABEL_MAX_TASKS):
            # Delivery: every Pareto-optimal order of every subset, enumerated once.
            if not labels:
                labels.append(LabelColumns(ev))
            return solve_labels(ev, params, budget, starts, caps, labels[0])
        return solve_fleet(ev, params, budget, starts, caps)

    # The plan of least g meets every cap on g: a warm start for every step.
    try:
        far: list[list[int]] | None = capped(
            g, {}, [usable_initial(exact_insertion(evs[g])[0], evs[g])]
        ).routes
    except NoSolutionError:
        if not budget.exhausted():
            raise
        far = None

    def lexmin(caps: dict[str, float]) -> tuple[list[list[int]], bool]:
        """Least ``f`` within ``caps``, then least ``g`` among those plans."""
        starts = [usable_initial(exact_insertion(evs[f])[0], evs[f]), far]
        first = capped(f, caps, starts)
        tie = {**caps, f: first.value}
        try:
            second = capped(g, tie, [first.routes])
        except NoSolutionError:  # out of time: keep the plan of least f
            return first.routes, False
        return second.routes, first.status == "optimal" and second.status == "optimal"

    caps: dict[str, float] = {}
    while True:
        try:
            routes, proven = lexmin(caps)
        except InfeasibleError:
            front.complete = all(p.proven for p in front.points)
            break
        except NoSolutionError:
            if budget.exhausted():  # no plan within the time left
                break
            raise
        p = _point(problem, costs, pair, routes, proven)
        front.points.append(p)
        if budget.exhausted():
            break
        caps = {g: p.values[1] - STEP * max(1.0, abs(p.values[1]))}
    front.points = _non_dominated(front.points)
    return front


def _weighted_sums(
    problem: Problem,
    costs: CostMatrices,
    pair: tuple[str, str],
    solver: str,
    seed: int,
    points: int,
    params: Mapping[str, Any] | None,
    budget: Budget,
) -> ParetoFront:
    f, g = pair
    front = ParetoFront(pair, solver=solver)
    runs = points + 2
    archive: list[FrontPoint] = []

    def run(weights: dict[str, float], initial: Plan | None) -> FrontPoint | None:
        left = budget.remaining()
        if left <= 0:
            return None
        share = left / max(1, runs - front.num_solves)
        front.num_solves += 1
        result = solve(
            problem,
            solver,
            seed=seed,
            time_limit=share if math.isfinite(share) else None,
            params=params,
            costs=costs,
            objective=weights,
            initial=initial,
        )
        p = _point(problem, costs, pair, [list(r) for r in result.plan.to_indices(problem)], False)
        archive.append(p)
        return p

    a = run({f: 1.0}, None)
    b = run({g: 1.0}, None)
    if a is not None and b is not None:
        scale_f = max(a.values[0], 1e-9)
        scale_g = max(b.values[1], 1e-9)
        previous = a
        for k in range(1, points + 1):
            alpha = 1.0 - k / (points + 1)
            p = run({f: alpha / scale_f, g: (1.0 - alpha) / scale_g}, previous.plan)
            if p is None:
                break
            previous = p
        front.complete = front.num_solves == runs
    front.points = _non_dominated(archive)
    return front


def _non_dominated(points: list[FrontPoint]) -> list[FrontPoint]:
    """The points no other point dominates, one per value pair, by first value ascending."""
    ordered = sorted(points, key=lambda p: (p.values[0], p.values[1], not p.proven))
    out: list[FrontPoint] = []
    for p in ordered:
        if out and p.values[1] >= out[-1].values[1] - 1e-9 * max(1.0, abs(out[-1].values[1])):
            continue  # dominated by (or equal to) the last point kept
        out.append(p)
    return out


__all__ = ["FrontPoint", "ParetoFront", "pareto_front", "parse_pair"]
