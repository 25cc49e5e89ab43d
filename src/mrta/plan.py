"""Plans, their validation and evaluation, and plan JSON.

A :class:`Plan` is plain data: robot id -> ordered task ids. Every consumer
(evaluation, simulator, export, plots, benchmarks) takes a Plan and nothing
solver-specific.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError
from mrta.io import read_json, write_json
from mrta.limits import check_name, short_repr
from mrta.objectives import DISTANCE, Objective, evaluator_for
from mrta.problem import Problem


@dataclass(frozen=True)
class Plan:
    """Per-robot ordered task ids.

    Robots absent from ``routes`` do nothing. Use :func:`check_plan` (or
    :func:`evaluate`) to validate a plan against a problem.
    """

    routes: Mapping[str, tuple[str, ...]]

    def __post_init__(self) -> None:
        if not isinstance(self.routes, Mapping):
            raise InputError("plan 'routes' must map robot ids to lists of task ids")
        routes: dict[str, tuple[str, ...]] = {}
        for rid, tasks in self.routes.items():
            if not isinstance(rid, str):
                raise InputError(f"plan: robot id {short_repr(rid)} is not a string")
            check_name(rid, "plan: robot id")
            if isinstance(tasks, str) or not isinstance(tasks, Sequence):
                raise InputError(f"plan: route of robot {rid!r} must be a list of task ids")
            for t in tasks:
                if not isinstance(t, str):
                    raise InputError(
                        f"plan: robot {rid!r} has task id {short_repr(t)}, not a string"
                    )
                check_name(t, f"plan: a task id of robot {rid!r}")
            routes[rid] = tuple(tasks)
        object.__setattr__(self, "routes", routes)

    def route(self, robot_id: str) -> tuple[str, ...]:
        """Tasks of ``robot_id`` in order (empty if it has none)."""
        return self.routes.get(robot_id, ())

    @classmethod
    def from_indices(cls, problem: Problem, routes: Sequence[Sequence[int]]) -> Plan:
        """Build a plan from one list of task indices per robot (solver output)."""
        if len(routes) != problem.num_robots:
            raise InputError(f"expected {problem.num_robots} routes, got {len(routes)}")
        return cls(
            {
                r.id: tuple(problem.tasks[int(j)].id for j in route)
                for r, route in zip(problem.robots, routes, strict=True)
            }
        )

    def to_indices(self, problem: Problem) -> list[list[int]]:
        """One list of task indices per robot, in problem order (validates first)."""
        check_plan(problem, self)
        return [[problem.task_index(t) for t in self.route(r.id)] for r in problem.robots]


def check_plan(problem: Problem, plan: Plan) -> None:
    """Raise :class:`InputError` unless ``plan`` does every task exactly once.

    Raises
    ------
    InputError
        If the plan names an unknown robot or task, repeats a task or misses one.
    """
    seen: dict[str, str] = {}
    for rid, tasks in plan.routes.items():
        try:
            problem.robot_index(rid)
        except KeyError:
            raise InputError(f"plan names unknown robot {rid!r}") from None
        for t in tasks:
            try:
                problem.task_index(t)
            except KeyError:
                raise InputError(f"plan: robot {rid!r} has unknown task {t!r}") from None
            if t in seen:
                raise InputError(f"plan: task {t!r} is done twice (robots {seen[t]!r}, {rid!r})")
            seen[t] = rid
    missing = [t.id for t in problem.tasks if t.id not in seen]
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise InputError(f"plan misses task(s) {', '.join(map(repr, missing[:5]))}{more}")


@dataclass(frozen=True)
class RobotStats:
    """One robot's share of a plan.

    Attributes
    ----------
    distance
        Metres driven.
    time
        Seconds of driving at the robot's speed (no service, no ``ready``).
    num_tasks
        Tasks on its route.
    finish
        Seconds from the start at which its last drop-off is complete
        (service times and ``ready`` included; ``ready`` if it has no task).
    """

    distance: float
    time: float
    num_tasks: int
    finish: float = 0.0


@dataclass(frozen=True)
class TaskTimes:
    """When a task is served: its robot, arrival at the pickup, completion of the drop-off."""

    robot: str
    pickup_s: float
    dropoff_s: float


@dataclass(frozen=True)
class Evaluation:
    """Scores of a plan, recomputed from cost matrices.

    Attributes
    ----------
    total_distance
        Sum of all robots' distances in metres (paper eqs. 4-5).
    robots
        Per-robot distance, travel time and finish time.
    makespan
        Seconds until the last drop-off is complete (services included).
    metric
        The metric of the matrices used.
    total_delivery_time
        Sum over tasks of the drop-off completion times, seconds.
    objective
        The objective the plan is scored by.
    objective_value
        Its value for this plan.
    schedule
        Task id -> :class:`TaskTimes`.
    """

    total_distance: float
    robots: dict[str, RobotStats] = field(default_factory=dict)
    makespan: float = 0.0
    metric: str = "euclidean"
    total_delivery_time: float = 0.0
    objective: Objective = DISTANCE
    objective_value: float = 0.0
    schedule: dict[str, TaskTimes] = field(default_factory=dict)

    @property
    def total_time(self) -> float:
        """Sum of the robots' travel times in seconds."""
        return float(sum(s.time for s in self.robots.values()))

    @property
    def mean_delivery_time(self) -> float:
        """Mean drop-off completion time over tasks, seconds (0 without tasks)."""
        return self.total_delivery_time / len(self.schedule) if self.schedule else 0.0


def evaluate(
    problem: Problem,
    plan: Plan,
    costs: CostMatrices | None = None,
    objective: str | Objective | Mapping[str, float] | None = None,
) -> Evaluation:
    """Validate ``plan`` and score it on ``costs`` (Euclidean if not given).

    Raises
    ------
    InputError
        If the plan is invalid for the problem (see :func:`check_plan`), gives
        a task to a robot without its skills, or uses an impossible leg.

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0), speed=0.5)], [Task("t0", (3, 4), (3, 0))])
    >>> e = evaluate(p, Plan({"r0": ["t0"]}))
    >>> e.total_distance, e.robots["r0"].time
    (9.0, 18.0)
    """
    if costs is None:
        costs = euclidean_costs(problem)
    if costs.num_robots != problem.num_robots or costs.num_tasks != problem.num_tasks:
        raise InputError("cost matrices do not match the problem's robots and tasks")
    index_routes = plan.to_indices(problem)
    ev = evaluator_for(problem, costs, objective)
    robots = {}
    robot_of: dict[int, str] = {}
    makespan = delivery = 0.0
    for i, (robot, route) in enumerate(zip(problem.robots, index_routes, strict=True)):
        for j in route:
            if not ev.allowed[i, j]:
                task = problem.tasks[j]
                raise InputError(
                    f"plan: robot {robot.id!r} lacks skill(s) "
                    f"{sorted(set(task.skills) - set(robot.skills))} needed by task {task.id!r}"
                )
        dist, finish, completions = ev.route_stats(i, route)
        if not math.isfinite(dist):
            raise InputError(
                f"plan: robot {robot.id!r} {_impossible_leg(problem, costs, i, route)}"
            )
        robots[robot.id] = RobotStats(dist, dist / robot.speed, len(route), finish)
        delivery += completions
        if route:
            makespan = max(makespan, finish)
        for j in route:
            robot_of[j] = robot.id
    dist = float(sum(s.distance for s in robots.values()))
    arrive, done = ev.schedule(index_routes)
    schedule = {
        t.id: TaskTimes(robot_of[j], float(arrive[j]), float(done[j]))
        for j, t in enumerate(problem.tasks)
    }
    return Evaluation(
        total_distance=dist,
        robots=robots,
        makespan=makespan,
        metric=costs.metric,
        total_delivery_time=delivery,
        objective=ev.objective,
        objective_value=ev.combine(dist, makespan, delivery),
        schedule=schedule,
    )


def _impossible_leg(problem: Problem, costs: CostMatrices, robot: int, route: list[int]) -> str:
    """Describe the first leg of ``route`` that cannot be driven (infinite cost)."""
    prev: int | None = None
    for j in route:
        tid = problem.tasks[j].id
        if prev is None and not math.isfinite(costs.S[robot, j]):
            return f"cannot reach the pickup of its first task {tid!r} ({costs.metric})"
        if prev is not None and not math.isfinite(costs.T[prev, j]):
            return (
                f"cannot drive from the drop-off of {problem.tasks[prev].id!r} "
                f"to the pickup of {tid!r} ({costs.metric})"
            )
        if not math.isfinite(costs.L[j]):
            return f"cannot drive from the pickup to the drop-off of {tid!r} ({costs.metric})"
        prev = j
    return "has a route of infinite cost"


def plan_to_dict(
    problem: Problem,
    plan: Plan,
    evaluation: Evaluation,
    **extra: Any,
) -> dict[str, Any]:
    """Plan JSON: routes for every robot, scores, and ``extra`` metadata."""
    out: dict[str, Any] = {"instance": problem.name}
    out.update({k: v for k, v in extra.items() if k in ("solver", "seed")})
    out["routes"] = {r.id: list(plan.route(r.id)) for r in problem.robots}
    out["metric"] = evaluation.metric
    out["total_distance"] = evaluation.total_distance
    out["robots"] = {
        rid: {"distance": s.distance, "time": s.time, "finish": s.finish}
        for rid, s in evaluation.robots.items()
    }
    out["objective"] = evaluation.objective.to_dict(evaluation.objective_value)
    out["makespan"] = evaluation.makespan
    out["total_delivery_time"] = evaluation.total_delivery_time
    out["mean_delivery_time"] = evaluation.mean_delivery_time
    out["schedule"] = {
        tid: {"robot": t.robot, "pickup_s": t.pickup_s, "dropoff_s": t.dropoff_s}
        for tid, t in evaluation.schedule.items()
    }
    out.update({k: v for k, v in extra.items() if k not in ("solver", "seed")})
    return out


def plan_from_dict(data: Any) -> Plan:
    """Read the ``routes`` of plan JSON; scores in the file are ignored."""
    if not isinstance(data, Mapping):
        raise InputError("plan must be a JSON object")
    if "routes" not in data:
        raise InputError("plan: missing field 'routes'")
    return Plan(data["routes"])


def read_plan(path: str | Path) -> Plan:
    """Read a plan JSON file (as written by ``mrta solve --out``)."""
    return plan_from_dict(read_json(path, "plan"))


def write_plan(path: str | Path, data: Mapping[str, Any]) -> None:
    """Write plan JSON made by :func:`plan_to_dict`."""
    write_json(path, data, "plan")
