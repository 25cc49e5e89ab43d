"""Traffic stress test of the simulator: many plans on the warehouse map and on narrow corridors.

Each row is one plan driven in the simulator: a paper-style instance
(3 robots, ``--tasks`` tasks, ``mrta generate --scenario paper --map ...``)
planned by ``aco`` on geodesic costs for the total distance or the makespan,
with a fixed iteration budget (``--iterations``: the same plan on every
machine) or a wall-time budget as ``mrta solve --time-limit`` gives it
(``--time-limits``: the plan depends on the machine and its load; keep it
with ``--cache``), for every combination of ``--seeds`` x budgets x
``--objectives``.
Two maps:

- ``warehouse``: the embedded map (``--map default``): 1.2 m aisles between
  the racks;
- ``corridor``: a map this script builds (:func:`corridor_map`): the same
  10 x 15 m area cut by two walls that robots pass only through 0.6 m wide
  corridors, 1 m and 2 m long, where two robots cannot pass each other.

It counts robots stuck, collisions (robot-robot and robot-wall contacts) and
the simulated against the planned makespan and sum of completion times
(planned = path length / top speed), and ends with the list of the plans
that failed (a robot stuck or any collision), each with the seed, budget and
objective that remake it: each should become a test.

Usage::

    python benchmarks/sim_traffic_stress.py --quick              # 4 + 2 plans, minutes
    python benchmarks/sim_traffic_stress.py                      # 36 + 12 plans
    python benchmarks/sim_traffic_stress.py --seeds 1 2 3 --iterations 5 50 \\
        --maps warehouse --cache /tmp/stress   # plans kept, re-runs only simulate

``--cache DIR`` keeps every instance and plan as JSON (``mrta simulate`` reads
them) and reuses them on the next run, so a change of the simulator is
measured on exactly the same plans as before.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import OccupancyGrid, as_free_space, default_map
from mrta.plan import Plan, read_plan, write_plan
from mrta.problem import Problem, read_instance, write_instance
from mrta.result import solve
from mrta.sim import SimResult, simulate
from mrta.solvers import Budget


def corridor_map() -> OccupancyGrid:
    """11 x 16 m (origin (-0.5, -0.5), 5 cm cells): the paper's area cut by two walls.

    Outer walls 0.25 m thick. A wall 1 m thick at ``y`` 5..6 m with two
    corridors 0.6 m wide (``x`` 1.7..2.3 and 7.7..8.3 m), and a wall 2 m
    thick at ``y`` 10..12 m with one corridor 0.6 m wide (``x`` 4.7..5.3 m).
    After inflation by the robot radius a corridor leaves a 0.39 m band for
    the robot centres: one robot at a time. ``tests/data/good/corridor60/``
    holds it as a ROS map, with a plan the tests drive.
    """
    res, x0, y0 = 0.05, -0.5, -0.5
    rows, cols = 320, 220
    ys = y0 + (np.arange(rows) + 0.5) * res
    xs = x0 + (np.arange(cols) + 0.5) * res
    yy, xx = np.meshgrid(ys, xs, indexing="ij")
    blocked = (xx < -0.25) | (xx > 10.25) | (yy < -0.25) | (yy > 15.25)
    band1 = (yy > 5.0) & (yy < 6.0)
    gaps1 = ((xx > 1.7) & (xx < 2.3)) | ((xx > 7.7) & (xx < 8.3))
    band2 = (yy > 10.0) & (yy < 12.0)
    gaps2 = (xx > 4.7) & (xx < 5.3)
    blocked |= (band1 & ~gaps1) | (band2 & ~gaps2)
    return OccupancyGrid.from_blocked(blocked, res, (x0, y0))


@dataclass(frozen=True)
class Case:
    """One plan of the stress test."""

    map_name: str
    seed: int
    #: ``"itN"`` (N colony iterations: the same plan on every machine) or
    #: ``"tlS"`` (S seconds of wall time, set-up included, as ``mrta solve --time-limit S``).
    budget: str
    objective: str

    @property
    def label(self) -> str:
        """File-name stem of the case."""
        return f"{self.map_name}-s{self.seed}-{self.budget}-{self.objective}"


def _instance_and_plan(
    case: Case, tasks: int, grid: OccupancyGrid, cache: Path | None
) -> tuple[Problem, Plan, float]:
    """The case's instance and plan (from the cache when there), and the seconds to make them."""
    t0 = time.perf_counter()
    inst_path = plan_path = None
    if cache is not None:
        inst_path = cache / f"{case.map_name}-s{case.seed}-{tasks}.json"
        plan_path = cache / f"{case.label}-{tasks}.plan.json"
        if inst_path.exists() and plan_path.exists():
            return read_instance(inst_path), read_plan(plan_path), 0.0
    space = as_free_space(grid)
    problem = paper_scenario(tasks, case.seed, space)
    if case.budget.startswith("tl"):
        # the clock starts before the geodesic matrices, as in `mrta solve --time-limit`
        budget, params = Budget(float(case.budget[2:])), None
    else:
        budget, params = None, {"iterations": int(case.budget[2:])}
    costs = geodesic_costs(problem, space)
    result = solve(
        problem,
        "aco",
        seed=case.seed,
        costs=costs,
        params=params,
        budget=budget,
        objective=case.objective,
    )
    if inst_path is not None and plan_path is not None:
        write_instance(problem, inst_path)
        write_plan(plan_path, result.to_dict(problem))
    return problem, result.plan, time.perf_counter() - t0


def _failure(r: SimResult) -> str | None:
    """What went wrong in a run, or ``None``."""
    parts = [f"{rid} stuck ({r.robots[rid].stuck_reason})" for rid in r.stuck]
    if r.collisions:
        parts.append(f"{r.collisions} collision(s)")
    return "; ".join(parts) or None


def main() -> None:
    """Print one row per plan, totals, and the failures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=["warehouse", "corridor"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 6, 7])
    ap.add_argument("--iterations", type=int, nargs="*", default=[5, 50])
    ap.add_argument(
        "--time-limits",
        type=float,
        nargs="*",
        default=[5.0],
        help="wall-time budgets (s) as `mrta solve --time-limit`; the plans vary with the machine",
    )
    ap.add_argument("--objectives", nargs="+", default=["distance", "makespan"])
    ap.add_argument("--tasks", type=int, default=200, help="tasks per warehouse instance")
    ap.add_argument("--corridor-tasks", type=int, default=60)
    ap.add_argument(
        "--corridor-seeds", type=int, nargs="+", default=[1, 2], help="seeds on the corridor map"
    )
    ap.add_argument(
        "--quick", action="store_true", help="2 warehouse seeds, 1 budget; 1 corridor seed"
    )
    ap.add_argument("--cache", type=Path, default=None, help="keep and reuse instances and plans")
    args = ap.parse_args()
    if args.quick:
        args.seeds, args.iterations, args.corridor_seeds = args.seeds[:2], [5], [1]
        args.time_limits = []
    budgets = [f"it{n}" for n in args.iterations] + [f"tl{s:g}" for s in args.time_limits]
    if args.cache is not None:
        args.cache.mkdir(parents=True, exist_ok=True)
    grids = {"warehouse": default_map(), "corridor": corridor_map()}
    cases = []
    for name in args.maps:
        if name not in grids:
            ap.error(f"--maps: unknown map {name!r} (warehouse, corridor)")
        seeds = args.seeds if name == "warehouse" else args.corridor_seeds
        cases += [Case(name, s, b, obj) for s in seeds for b in budgets for obj in args.objectives]
    print(f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    head = (
        f"{'map':<9} {'seed':>4} {'budget':>6} {'objective':<9} {'done':>7} {'stuck':>5} "
        f"{'coll':>4} {'yields':>6} {'wait (s)':>8} {'mk ratio':>8} {'sum ratio':>9} "
        f"{'plan (s)':>8} {'sim (s)':>7}"
    )
    print(head)
    print("-" * len(head))
    failures: list[tuple[Case, str]] = []
    rows: list[tuple[Case, SimResult]] = []
    for case in cases:
        tasks = args.tasks if case.map_name == "warehouse" else args.corridor_tasks
        grid = grids[case.map_name]
        problem, plan, plan_s = _instance_and_plan(case, tasks, grid, args.cache)
        r = simulate(problem, plan, grid=grid, map_name=case.map_name)
        rows.append((case, r))
        done = sum(s.tasks_done for s in r.robots.values())
        yields = sum(s.num_yields for s in r.robots.values())
        print(
            f"{case.map_name:<9} {case.seed:>4} {case.budget:>6} {case.objective:<9} "
            f"{f'{done}/{tasks}':>7} {len(r.stuck):>5} {r.collisions:>4} {yields:>6} "
            f"{r.waiting_time:>8.1f} {r.makespan / r.planned_makespan:>8.3f} "
            f"{r.sum_completion_times / r.planned_sum_times:>9.3f} {plan_s:>8.1f} "
            f"{r.wall_time_s:>7.1f}",
            flush=True,
        )
        why = _failure(r)
        if why is not None:
            failures.append((case, why))
    print()
    for name in args.maps:
        mine = [r for c, r in rows if c.map_name == name]
        if not mine:
            continue
        mk = [r.makespan / r.planned_makespan for r in mine]
        print(
            f"{name}: {len(mine)} plans, {sum(len(r.stuck) for r in mine)} robots stuck, "
            f"{sum(r.collisions for r in mine)} collisions; makespan ratio "
            f"{min(mk):.3f}-{max(mk):.3f} (mean {statistics.mean(mk):.3f})"
        )
    print(f"load average at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if failures:
        print(f"{len(failures)} failing plan(s):")
        for case, why in failures:
            tasks = args.tasks if case.map_name == "warehouse" else args.corridor_tasks
            print(
                f"  map {case.map_name} seed {case.seed} tasks {tasks} budget "
                f"{case.budget} objective {case.objective}: {why}"
            )
    else:
        print("no failing plan")


if __name__ == "__main__":
    main()
