"""The public ``solve`` entry point and its :class:`Result`."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrta.comm import CommSpec, Network, parse_comm
from mrta.costs import CostMatrices, euclidean_costs
from mrta.errors import InputError, MrtaError
from mrta.generate import check_seed
from mrta.io import write_json
from mrta.objectives import Objective, evaluator_for, parse_objective
from mrta.plan import Evaluation, Plan, evaluate, plan_to_dict
from mrta.problem import Problem
from mrta.solvers import DEFAULT_SOLVER, Budget, get_solver, make_params
from mrta.solvers.base import check_model, check_objective
from mrta.solvers.memory import check_setup_memory, check_solver_memory


@dataclass(frozen=True)
class Result:
    """Outcome of :func:`solve`.

    Attributes
    ----------
    plan
        The best plan found.
    evaluation
        Its scores, recomputed from the cost matrices (not the solver's claim).
    solver, seed, params
        What produced it.
    runtime_s
        The solver's own wall time in seconds (no start-up, no evaluation).
    num_iterations, history
        Iterations run and best cost after each.
    status
        ``"optimal"`` (proven), ``"feasible"``, ``"time_limit"``, ``"interrupted"``.
    lower_bound
        Proven lower bound on the optimal objective value, if known.
    setup_s
        Seconds from the start of the time budget to the solver's start
        (cost matrices, compilation): the time limit covers them too.
    note
        What the user should know about how the plan came about, e.g. that
        the time limit ran out during the set-up.
    decentral
        A decentralised solver's protocol figures (rounds, messages, bytes,
        converged, conflicts, diameter, ...), with task ids; ``None`` otherwise.
    """

    plan: Plan
    evaluation: Evaluation
    solver: str
    seed: int
    params: dict[str, Any]
    runtime_s: float
    num_iterations: int = 0
    history: list[float] = field(default_factory=list)
    status: str = "feasible"
    lower_bound: float | None = None
    setup_s: float = 0.0
    note: str | None = None
    decentral: dict[str, Any] | None = None

    @property
    def cost(self) -> float:
        """Total distance of the plan in metres."""
        return self.evaluation.total_distance

    @property
    def objective(self) -> Objective:
        """The objective the plan was optimised for."""
        return self.evaluation.objective

    @property
    def value(self) -> float:
        """The plan's objective value (the total distance for ``distance``)."""
        return self.evaluation.objective_value

    @property
    def gap(self) -> float | None:
        """Relative gap ``(value - lower_bound) / value``, if a bound is known."""
        if self.lower_bound is None or self.value <= 0:
            return None if self.lower_bound is None else 0.0
        return max(0.0, (self.value - self.lower_bound) / self.value)

    def summary(self) -> str:
        """One line: solver, objective value, status, runtime."""
        gap = "" if self.gap is None else f", gap {100 * self.gap:.2f}%"
        setup = f" after {self.setup_s:.1f} s of set-up" if self.setup_s >= 0.1 else ""
        note = f"; {self.note}" if self.note else ""
        if self.decentral is not None:
            d = self.decentral
            note += (
                f"; {d['rounds']} rounds, {d['messages']} messages, {d['bytes']} bytes, "
                f"{'converged' if d['converged'] else 'NOT converged'}, "
                f"{d['conflicts']} conflict(s), diameter {d['diameter']}"
            )
        ev = self.evaluation
        if self.objective.is_lexicographic:
            levels = ", ".join(f"{x:.2f}".rstrip("0").rstrip(".") for x in ev.objective_levels)
            head = f"{self.objective.name} ({levels}) (distance {self.cost:.2f} m)"
        elif self.objective.is_distance:
            head = f"total distance {self.cost:.2f} m"
        else:
            head = (
                f"{self.objective.name} {self.value:.2f} (distance {self.cost:.2f} m, "
                f"makespan {ev.makespan:.1f} s, mean delivery {ev.mean_delivery_time:.1f} s)"
            )
        if not ev.is_feasible:
            note += f"; INFEASIBLE: {ev.violations[0].message}"
            if len(ev.violations) > 1:
                note += f" (and {len(ev.violations) - 1} more)"
        return (
            f"{self.solver}: {head} ({self.status}{gap}), "
            f"{self.num_iterations} iterations in {self.runtime_s:.3f} s{setup}{note}"
        )

    def to_dict(self, problem: Problem) -> dict[str, Any]:
        """Plan JSON as written by ``mrta solve --out``."""
        return plan_to_dict(
            problem,
            self.plan,
            self.evaluation,
            solver=self.solver,
            seed=self.seed,
            runtime_s=self.runtime_s,
            status=self.status,
            lower_bound=self.lower_bound,
            gap=self.gap,
            num_iterations=self.num_iterations,
            params=self.params,
            history=self.history,
            **({} if self.decentral is None else {"decentral": self.decentral}),
        )

    def write(self, problem: Problem, path: str | Path) -> None:
        """Write plan JSON to ``path``."""
        write_json(path, self.to_dict(problem), "plan")


def solve(
    problem: Problem,
    solver: str = DEFAULT_SOLVER,
    *,
    seed: int = 0,
    time_limit: float | None = None,
    params: Mapping[str, Any] | None = None,
    costs: CostMatrices | None = None,
    budget: Budget | None = None,
    objective: str | Objective | Mapping[str, float] | None = None,
    initial: Plan | None = None,
    comm: str | CommSpec | Network | None = None,
) -> Result:
    """Plan ``problem`` with a registered solver.

    Parameters
    ----------
    problem
        The instance.
    solver
        Registry name (see :data:`mrta.solvers.SOLVERS`).
    seed
        Seed of the solver's random generator; same seed, same plan when the
        solver is stopped by iterations rather than time.
    time_limit
        Wall-clock seconds for the whole solve, or ``None``. The clock starts
        when ``solve`` is called, so building the cost matrices counts; when
        the set-up alone uses the limit up, the solver returns its first
        construction (status ``"time_limit"``) and :attr:`Result.note` says so.
    params
        Solver parameters by name (values may be strings, as from the CLI).
    costs
        Cost matrices to plan on; Euclidean when not given.
    budget
        A :class:`~mrta.solvers.Budget` to use instead of ``time_limit`` (lets
        a caller request a clean stop, e.g. on Ctrl-C, and start the clock
        before its own set-up, e.g. geodesic matrices).
    objective
        ``"distance"`` (default), ``"makespan"``, ``"delivery"`` or weights
        such as ``"distance=1,makespan=0.5"`` (see :mod:`mrta.objectives`).
    initial
        A plan to start from (warm start); solvers that cannot use one ignore it.
    comm
        The network of a decentralised solver (``cbba``, ``auction``,
        ``cbba-aco``): a spec such as ``"range=6,loss=0.1"`` (robots at their
        starts, partitions from ``problem``'s instance are not read here: pass a
        :class:`~mrta.comm.CommSpec` with them) or a ready
        :class:`~mrta.comm.Network`. Default: everyone hears everyone.

    Raises
    ------
    InputError
        For an unknown solver, parameter or bad value, an objective the
        solver cannot optimise, or a problem or parameter whose memory
        estimate exceeds the free memory (:mod:`mrta.solvers.memory`).

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (3, 4), (3, 0))])
    >>> solve(p, "aco-paper", seed=1).cost
    9.0
    """
    if budget is None:
        budget = Budget(time_limit)  # started now: the limit covers the set-up
    impl = get_solver(solver)
    check_model(impl, problem)
    prm = make_params(impl.Params, params)
    seed = check_seed(seed)
    obj = parse_objective(objective)
    if costs is None:
        check_setup_memory(problem.num_robots, problem.num_tasks)
    check_solver_memory(solver, prm, problem.num_robots, problem.num_tasks)
    if costs is None:
        costs = euclidean_costs(problem)
    if costs.num_robots != problem.num_robots or costs.num_tasks != problem.num_tasks:
        raise InputError("cost matrices do not match the problem's robots and tasks")
    evaluator = evaluator_for(problem, costs, obj)
    check_objective(impl, evaluator)
    start = None if initial is None else initial.to_indices(problem)
    setup_s = budget.elapsed()
    note = None
    if budget.time_limit is not None and budget.exhausted() and not budget.stop_requested:
        note = (
            f"the time limit of {budget.time_limit:g} s ran out during the set-up "
            f"({setup_s:.1f} s); this is the solver's first construction"
        )
    network = _network(problem, impl, comm)
    t0 = time.perf_counter()
    if network is not None:
        out = impl.solve(costs, prm, seed, budget, evaluator, start, network=network)  # type: ignore[call-arg]
    else:
        out = impl.solve(costs, prm, seed, budget, evaluator, start)
    runtime = time.perf_counter() - t0
    if out.note:
        note = out.note if note is None else f"{note}; {out.note}"
    if out.stops is not None:
        plan = Plan.from_stop_indices(problem, out.stops)
    else:
        plan = Plan.from_indices(problem, out.routes)
    evaluation = evaluate(problem, plan, costs, obj)
    if not math.isclose(out.cost, evaluation.objective_value, rel_tol=1e-9, abs_tol=1e-6):
        raise MrtaError(
            f"internal error: {solver} reported {obj.name} {out.cost} but its plan scores "
            f"{evaluation.objective_value}; please report this"
        )
    return Result(
        plan=plan,
        evaluation=evaluation,
        solver=solver,
        seed=seed,
        params={k: getattr(prm, k) for k in prm.__dataclass_fields__},
        runtime_s=runtime,
        num_iterations=out.num_iterations,
        history=list(out.history),
        status=out.status,
        lower_bound=out.lower_bound,
        setup_s=setup_s,
        note=note,
        decentral=_decentral_ids(problem, out.decentral),
    )


def _network(problem: Problem, impl: Any, comm: str | CommSpec | Network | None) -> Network | None:
    """The network a decentralised solver runs on (``None``: its default, or not decentral)."""
    decentral = getattr(impl, "is_decentral", False)
    if comm is None:
        return None
    if not decentral:
        from mrta.solvers import SOLVERS

        names = [n for n in SOLVERS if getattr(SOLVERS[n], "is_decentral", False)]
        raise InputError(
            f"a communication model applies to the decentralised solvers "
            f"({', '.join(names)}), not to {impl.name!r}"
        )
    if isinstance(comm, Network):
        if comm.num_robots != problem.num_robots:
            raise InputError(
                f"the network has {comm.num_robots} robots, the problem {problem.num_robots}"
            )
        return comm
    spec = parse_comm(comm)
    ids = [r.id for r in problem.robots]
    for part in spec.partitions:
        for g in part.groups:
            for rid in g:
                if rid not in ids:
                    raise InputError(f"partition: unknown robot {rid!r}")
    return Network(spec, ids, problem.starts())


def _decentral_ids(problem: Problem, block: dict[str, Any] | None) -> dict[str, Any] | None:
    """The protocol figures with task and robot ids instead of indices."""
    if block is None:
        return None
    out = dict(block)
    robots = [r.id for r in problem.robots]
    out["resolved"] = [
        {
            "task": problem.tasks[e["task"]].id,
            "claimed_by": [robots[i] for i in e["claimed_by"]],
            "kept_by": robots[e["kept_by"]],
        }
        for e in block.get("resolved", [])
    ]
    return out
