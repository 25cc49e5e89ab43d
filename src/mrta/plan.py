"""Plans, their validation and evaluation, and plan JSON.

A :class:`Plan` is plain data: robot id -> ordered task ids. Every consumer
(evaluation, simulator, export, plots, benchmarks) takes a Plan and nothing
solver-specific.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError
from mrta.io import read_json, write_json
from mrta.limits import check_name, short_repr
from mrta.objectives import DISTANCE, CostEvaluator, Objective, evaluator_for
from mrta.problem import Problem

#: One stop of a route: ``(task id, is_pickup)``.
Stop = tuple[str, bool]

#: Suffixes of a stop in plan JSON: ``"t3+"`` is the pickup of task ``t3``, ``"t3-"`` its drop-off.
PICKUP_MARK, DROPOFF_MARK = "+", "-"


def expand_route(route: Sequence[str]) -> tuple[Stop, ...]:
    """Stops of a one-item-at-a-time route: ``t1, t2`` -> ``t1+, t1-, t2+, t2-``."""
    return tuple(stop for t in route for stop in ((t, True), (t, False)))


def stop_text(stop: Stop) -> str:
    """``"t3+"`` for the pickup of ``t3``, ``"t3-"`` for its drop-off."""
    return stop[0] + (PICKUP_MARK if stop[1] else DROPOFF_MARK)


def parse_stop(text: Any, where: str) -> Stop:
    """``"t3+"`` -> ``("t3", True)``; the last character is the mark, so ids may hold ``+``."""
    if not isinstance(text, str) or len(text) < 2 or text[-1] not in (PICKUP_MARK, DROPOFF_MARK):
        raise InputError(
            f"{where}: stop {text!r} must be a task id followed by + (pickup) or - (drop-off)"
        )
    return text[:-1], text[-1] == PICKUP_MARK


def _check_stops(rid: str, stops: Sequence[Stop]) -> tuple[str, ...]:
    """The tasks of ``stops`` in pickup order; each is picked up once, then dropped off once."""
    state: dict[str, bool] = {}  # task -> dropped off yet
    order: list[str] = []
    for task, is_pickup in stops:
        if is_pickup:
            if task in state:
                raise InputError(f"plan: robot {rid!r} picks up task {task!r} twice")
            state[task] = False
            order.append(task)
        else:
            if task not in state:
                raise InputError(
                    f"plan: robot {rid!r} drops off task {task!r} before picking it up "
                    "(or without picking it up)"
                )
            if state[task]:
                raise InputError(f"plan: robot {rid!r} drops off task {task!r} twice")
            state[task] = True
    open_tasks = [t for t, done in state.items() if not done]
    if open_tasks:
        raise InputError(
            f"plan: robot {rid!r} picks up task {open_tasks[0]!r} but never drops it off"
        )
    return tuple(order)


@dataclass(frozen=True)
class Plan:
    """Per-robot ordered task ids, and the stops of robots that carry several items.

    Robots absent from ``routes`` do nothing. A robot that does its tasks one
    after the other (pickup, drop-off, next pickup, ...) needs only its task
    order in ``routes``; one that interleaves them (capacity > 1) also has
    its stop sequence in ``stop_routes``. Use :func:`check_plan` (or
    :func:`evaluate`) to validate a plan against a problem.

    Parameters
    ----------
    routes
        Robot id -> task ids in the order of their pickups.
    stop_routes
        Robot id -> ``(task id, is_pickup)`` stops, each task picked up once
        and later dropped off once. Robots left out (or given stops that are
        just their route expanded) do their tasks one after the other. A
        robot with stops but no route gets its route from the stops; one with
        both must list its tasks in the order of their pickups.

    Examples
    --------
    >>> plan = Plan.from_stops({"r0": [("t1", True), ("t2", True), ("t1", False), ("t2", False)]})
    >>> plan.route("r0"), plan.is_interleaved
    (('t1', 't2'), True)
    >>> Plan({"r0": ["t1", "t2"]}).stops("r0")
    (('t1', True), ('t1', False), ('t2', True), ('t2', False))
    """

    routes: Mapping[str, tuple[str, ...]]
    stop_routes: Mapping[str, tuple[Stop, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.routes, Mapping):
            raise InputError("plan 'routes' must map robot ids to lists of task ids")
        if not isinstance(self.stop_routes, Mapping):
            raise InputError("plan 'stops' must map robot ids to lists of stops")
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
        stop_routes: dict[str, tuple[Stop, ...]] = {}
        for rid, raw in self.stop_routes.items():
            if not isinstance(rid, str):
                raise InputError(f"plan: robot id {rid!r} is not a string")
            if isinstance(raw, str) or not isinstance(raw, Sequence):
                raise InputError(f"plan: stops of robot {rid!r} must be a list")
            stops = []
            for stop in raw:
                if isinstance(stop, str):
                    stops.append(parse_stop(stop, f"plan: robot {rid!r}"))
                elif (
                    isinstance(stop, Sequence)
                    and len(stop) == 2
                    and isinstance(stop[0], str)
                    and isinstance(stop[1], (bool, np.bool_))
                ):
                    stops.append((stop[0], bool(stop[1])))
                else:
                    raise InputError(
                        f"plan: robot {rid!r} has stop {stop!r}; expected (task id, is_pickup)"
                    )
            order = _check_stops(rid, stops)
            if rid in routes and routes[rid] != order:
                raise InputError(
                    f"plan: robot {rid!r}: its route {list(routes[rid])} is not the order of "
                    f"the pickups in its stops {list(order)}"
                )
            routes[rid] = order
            if tuple(stops) != expand_route(order):  # only interleaved stops are kept
                stop_routes[rid] = tuple(stops)
        object.__setattr__(self, "routes", routes)
        object.__setattr__(self, "stop_routes", stop_routes)

    def route(self, robot_id: str) -> tuple[str, ...]:
        """Tasks of ``robot_id`` in the order of their pickups (empty if it has none)."""
        return self.routes.get(robot_id, ())

    def stops(self, robot_id: str) -> tuple[Stop, ...]:
        """Stops of ``robot_id`` as ``(task id, is_pickup)``, for every plan.

        A one-item-at-a-time route ``t1, t2`` gives ``t1+, t1-, t2+, t2-``.
        """
        if robot_id in self.stop_routes:
            return self.stop_routes[robot_id]
        return expand_route(self.route(robot_id))

    @property
    def is_interleaved(self) -> bool:
        """True if some robot carries more than one item at a time."""
        return bool(self.stop_routes)

    @classmethod
    def from_stops(cls, stops: Mapping[str, Sequence[Stop | str]]) -> Plan:
        """A plan from robot id -> stops (``(task id, is_pickup)`` or ``"t3+"`` text)."""
        return cls({}, stops)  # type: ignore[arg-type]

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

    @classmethod
    def from_stop_indices(cls, problem: Problem, stops: Sequence[Sequence[int]]) -> Plan:
        """A plan from one list of stop nodes per robot (solver output over stops).

        Node ``j < m`` is the pickup of task ``j``, ``m + j`` its drop-off (the
        numbering of :attr:`mrta.costs.CostMatrices.D`).
        """
        if len(stops) != problem.num_robots:
            raise InputError(f"expected {problem.num_robots} stop routes, got {len(stops)}")
        m = problem.num_tasks
        out: dict[str, tuple[Stop, ...]] = {}
        for r, route in zip(problem.robots, stops, strict=True):
            seq = []
            for node in route:
                k = int(node)
                if not 0 <= k < 2 * m:
                    raise InputError(
                        f"robot {r.id!r}: stop node {k} is not a task's pickup or drop-off"
                    )
                seq.append((problem.tasks[k % m].id, k < m))
            out[r.id] = tuple(seq)
        return cls({}, out)

    def to_indices(self, problem: Problem) -> list[list[int]]:
        """One list of task indices per robot (pickup order), in problem order (validates)."""
        check_plan(problem, self)
        return [[problem.task_index(t) for t in self.route(r.id)] for r in problem.robots]

    def to_stop_indices(self, problem: Problem) -> list[list[int]]:
        """One list of stop nodes per robot (see :meth:`from_stop_indices`); validates first."""
        check_plan(problem, self)
        m = problem.num_tasks
        return [
            [problem.task_index(t) + (0 if up else m) for t, up in self.stops(r.id)]
            for r in problem.robots
        ]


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
        (service times and ``ready`` included; ``ready`` if it has no task);
        with an ``end`` (the full model), its arrival there.
    peak_load
        Largest load on board (the full model; ``None`` in the classic one).
    """

    distance: float
    time: float
    num_tasks: int
    finish: float = 0.0
    peak_load: float | None = None


@dataclass(frozen=True)
class TaskTimes:
    """When a task is served: its robot, arrival at the pickup, completion of the drop-off.

    In the full model ``pickup_s`` is when service at the pickup starts (the
    arrival, or the window's earliest time if the robot waits for it).
    """

    robot: str
    pickup_s: float
    dropoff_s: float


@dataclass(frozen=True)
class Violation:
    """One broken rule of the full model: a window, a capacity or a shift's end.

    Attributes
    ----------
    kind
        ``"pickup_window"``, ``"dropoff_window"``, ``"capacity"`` or ``"shift"``.
    robot
        The robot concerned.
    task
        The task concerned (``None`` for a late return).
    amount
        By how much: seconds late, or load units over the capacity.
    message
        One line saying all of it.
    """

    kind: str
    robot: str
    task: str | None
    amount: float
    message: str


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
    num_robots_used
        Robots with at least one task (the ``robots`` term).
    objective_levels
        The value of each level of a lexicographic objective (``(value,)`` otherwise).
    violations
        Windows, capacities and shift ends the plan breaks (full model);
        empty for a feasible plan.
    """

    total_distance: float
    robots: dict[str, RobotStats] = field(default_factory=dict)
    makespan: float = 0.0
    metric: str = "euclidean"
    total_delivery_time: float = 0.0
    objective: Objective = DISTANCE
    objective_value: float = 0.0
    schedule: dict[str, TaskTimes] = field(default_factory=dict)
    num_robots_used: int = 0
    objective_levels: tuple[float, ...] = ()
    violations: tuple[Violation, ...] = ()

    @property
    def is_feasible(self) -> bool:
        """True if the plan breaks no window, capacity or shift end."""
        return not self.violations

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
    if not problem.is_classic:
        return _evaluate_stops(problem, plan, costs, objective)
    if plan.is_interleaved:
        rid = next(iter(plan.stop_routes))
        raise InputError(
            f"plan: robot {rid!r} carries several items at once, but every robot of this "
            "problem carries one at a time (capacity 1, demand 1)"
        )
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
    return _evaluation(
        ev, costs, robots, dist, makespan, delivery, ev.num_used(index_routes), schedule
    )


def _evaluation(
    ev: CostEvaluator,
    costs: CostMatrices,
    robots: dict[str, RobotStats],
    dist: float,
    makespan: float,
    delivery: float,
    used: int,
    schedule: dict[str, TaskTimes],
    violations: tuple[Violation, ...] = (),
) -> Evaluation:
    """The :class:`Evaluation` of both models: the objective's value and levels from the totals."""
    return Evaluation(
        total_distance=dist,
        robots=robots,
        makespan=makespan,
        metric=costs.metric,
        total_delivery_time=delivery,
        objective=ev.objective,
        objective_value=ev.combine(dist, makespan, delivery, float(used)),
        schedule=schedule,
        num_robots_used=used,
        objective_levels=ev.levels(dist, makespan, delivery, float(used)),
        violations=violations,
    )


def _evaluate_stops(
    problem: Problem,
    plan: Plan,
    costs: CostMatrices,
    objective: str | Objective | Mapping[str, float] | None,
) -> Evaluation:
    """:func:`evaluate` for the full model: routes of stops with loads, windows and ends."""
    stop_routes = plan.to_stop_indices(problem)
    ev = evaluator_for(problem, costs, objective)
    m = problem.num_tasks
    robots: dict[str, RobotStats] = {}
    schedule: dict[str, TaskTimes] = {}
    violations: list[Violation] = []
    dist = makespan = delivery = 0.0
    for i, (robot, stops) in enumerate(zip(problem.robots, stop_routes, strict=True)):
        tasks = [k for k in stops if k < m]
        for j in tasks:
            if not ev.allowed[i, j]:
                task = problem.tasks[j]
                raise InputError(
                    f"plan: robot {robot.id!r} lacks skill(s) "
                    f"{sorted(set(task.skills) - set(robot.skills))} needed by task {task.id!r}"
                )
        st = ev.stop_route(i, stops)
        if not math.isfinite(st.distance):
            raise InputError(
                f"plan: robot {robot.id!r} {_impossible_stop(problem, costs, i, stops)}"
            )
        peak = float(st.load.max()) if stops else 0.0
        finish = st.finish if stops else float(ev.depart[i])
        robots[robot.id] = RobotStats(
            st.distance, st.distance / robot.speed, len(tasks), finish, peak
        )
        dist += st.distance
        delivery += st.delivery
        if stops:
            makespan = max(makespan, finish)
        pickup_at: dict[int, float] = {}
        for pos, k in enumerate(stops):
            j = k % m
            task = problem.tasks[j]
            if k < m:
                pickup_at[j] = float(st.start[pos])
            else:
                service = task.dropoff_service
                schedule[task.id] = TaskTimes(
                    robot.id, pickup_at[j], float(st.start[pos]) + service
                )
            if st.lateness[pos] > 0:
                kind = "pickup_window" if k < m else "dropoff_window"
                window = getattr(task, kind)
                what = "pickup" if k < m else "drop-off"
                violations.append(
                    Violation(
                        kind,
                        robot.id,
                        task.id,
                        float(st.lateness[pos]),
                        f"task {task.id!r}: robot {robot.id!r} starts its {what} at "
                        f"{st.start[pos]:.2f} s, {st.lateness[pos]:.2f} s after its window "
                        f"[{window[0]:g}, {window[1]:g}] s closes",
                    )
                )
            if st.load[pos] > robot.capacity and k < m:
                over = float(st.load[pos] - robot.capacity)
                violations.append(
                    Violation(
                        "capacity",
                        robot.id,
                        task.id,
                        over,
                        f"robot {robot.id!r} carries {st.load[pos]:g} after picking up task "
                        f"{task.id!r}, {over:g} over its capacity {robot.capacity:g}",
                    )
                )
        if st.late_return > 0:
            shift_end = robot.shift[1] if robot.shift else math.inf
            where = "is back at its end" if robot.end is not None else "finishes its last stop"
            violations.append(
                Violation(
                    "shift",
                    robot.id,
                    None,
                    st.late_return,
                    f"robot {robot.id!r} {where} at {finish:.2f} s, {st.late_return:.2f} s "
                    f"after its shift ends at {shift_end:g} s",
                )
            )
    return _evaluation(
        ev,
        costs,
        robots,
        dist,
        makespan,
        delivery,
        ev.num_used(stop_routes),
        {t.id: schedule[t.id] for t in problem.tasks},
        tuple(violations),
    )


def _impossible_stop(problem: Problem, costs: CostMatrices, robot: int, stops: list[int]) -> str:
    """Describe the first leg of a route of stops that cannot be driven (infinite cost)."""
    D = costs.D
    assert D is not None  # the full model always has it
    m, n = problem.num_tasks, problem.num_robots

    def name(node: int) -> str:
        if node >= 2 * m + n:
            return "its end"
        if node >= 2 * m:
            return "its start"
        what = "pickup" if node < m else "drop-off"
        return f"the {what} of {problem.tasks[node % m].id!r}"

    nodes = [2 * m + robot, *stops, 2 * m + n + robot]
    for a, b in itertools.pairwise(nodes):
        if not math.isfinite(D[a, b]):
            return f"cannot drive from {name(a)} to {name(b)} ({costs.metric})"
    return "has a route of infinite cost"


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
    if not problem.is_classic or plan.is_interleaved:
        out["stops"] = {r.id: [stop_text(x) for x in plan.stops(r.id)] for r in problem.robots}
    out["metric"] = evaluation.metric
    out["total_distance"] = evaluation.total_distance
    out["robots"] = {
        rid: {"distance": s.distance, "time": s.time, "finish": s.finish}
        for rid, s in evaluation.robots.items()
    }
    if evaluation.objective.is_lexicographic:
        out["objective"] = evaluation.objective.to_dict(
            evaluation.objective_value, evaluation.objective_levels
        )
    else:
        out["objective"] = evaluation.objective.to_dict(evaluation.objective_value)
    out["makespan"] = evaluation.makespan
    out["total_delivery_time"] = evaluation.total_delivery_time
    out["mean_delivery_time"] = evaluation.mean_delivery_time
    out["schedule"] = {
        tid: {"robot": t.robot, "pickup_s": t.pickup_s, "dropoff_s": t.dropoff_s}
        for tid, t in evaluation.schedule.items()
    }
    if not problem.is_classic:
        out["robots_used"] = evaluation.num_robots_used
        out["feasible"] = evaluation.is_feasible
        out["violations"] = [v.message for v in evaluation.violations]
        for rid, st in evaluation.robots.items():
            out["robots"][rid]["peak_load"] = st.peak_load
    out.update({k: v for k, v in extra.items() if k not in ("solver", "seed")})
    return out


def plan_from_dict(data: Any) -> Plan:
    """Read the ``routes`` (and ``stops``, if any) of plan JSON; scores in the file are ignored."""
    if not isinstance(data, Mapping):
        raise InputError("plan must be a JSON object")
    if "routes" not in data and "stops" not in data:
        raise InputError("plan: missing field 'routes'")
    return Plan(data.get("routes", {}), data.get("stops", {}))


def read_plan(path: str | Path) -> Plan:
    """Read a plan JSON file (as written by ``mrta solve --out``)."""
    return plan_from_dict(read_json(path, "plan"))


def write_plan(path: str | Path, data: Mapping[str, Any]) -> None:
    """Write plan JSON made by :func:`plan_to_dict`."""
    write_json(path, data, "plan")
