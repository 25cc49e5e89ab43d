"""Simulated completion time for ``mrta bench paper``: every plan driven in :mod:`mrta.sim`.

The paper's "Time (s)" is measured by driving each plan with Nav2 in Gazebo
and summing the robots' completion times. Here each benchmarked plan is driven
in the fleet simulator (ir-sim, TurtleBot3 Burger limits, Nav2-like follower,
robots wait for and yield to each other; around the walls when there is a
map) by :func:`simulate_run`, run inside the benchmark's worker processes as
its ``evaluate_run`` hook. Its columns:

- ``sim_time_s``: sum of the robots' completion times (the paper's Time);
- ``sim_makespan_s``: the last robot's completion time;
- ``sim_waiting_s``: time the robots stood waiting for each other;
- ``sim_collisions``: contacts with walls or robots (must be 0);
- ``sim_stuck``: robots that could not finish (must be 0);
- ``sim_warnings``: simulator warnings (a stop closer to a wall than the
  robot radius), caught so they do not garble the progress bar.

The first two are table columns; :func:`sim_totals` adds up the rest for the
summary, which says loudly when anything collided or got stuck.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mrta.bench.stats import RunRecord
from mrta.errors import MrtaWarning
from mrta.plan import Plan
from mrta.problem import Problem

if TYPE_CHECKING:
    from mrta.maps import FreeSpace, OccupancyGrid
    from mrta.sim import SimConfig

#: Every column :func:`simulate_run` adds, in order.
SIM_COLUMNS = (
    "sim_time_s",
    "sim_makespan_s",
    "sim_waiting_s",
    "sim_collisions",
    "sim_stuck",
    "sim_warnings",
)
#: The simulation columns shown in the summary table, with their headers.
SIM_TABLE_COLUMNS = {"sim_time_s": "Sim time (s)", "sim_makespan_s": "Sim makespan (s)"}


@dataclass(frozen=True)
class SimTimes:
    """The fleet figures a benchmark needs from one simulated plan (seconds, metres)."""

    makespan: float
    sum_completion_times: float
    total_distance: float
    waiting_time: float
    collisions: int
    all_done: bool

    def to_dict(self) -> dict[str, float | int | bool]:
        """Plain JSON-ready fields."""
        return {
            "makespan": self.makespan,
            "sum_completion_times": self.sum_completion_times,
            "total_distance": self.total_distance,
            "waiting_time": self.waiting_time,
            "collisions": self.collisions,
            "all_done": self.all_done,
        }


def simulated_times(
    problem: Problem,
    plan: Plan,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    config: SimConfig | None = None,
) -> SimTimes:
    """Simulate ``plan`` and return only the fleet figures (for benchmark tables).

    Examples
    --------
    >>> from mrta.problem import Problem, Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (1, 0), (1, 1))])
    >>> t = simulated_times(p, Plan({"r0": ["t0"]}))
    >>> t.all_done, t.makespan > 2 / 0.22
    (True, True)
    """
    from mrta.sim import simulate  # ir-sim only when simulating

    r = simulate(problem, plan, grid=grid, config=config)
    return SimTimes(
        r.makespan,
        r.sum_completion_times,
        r.total_distance,
        r.waiting_time,
        r.collisions,
        r.all_done,
    )


def sim_columns(
    problem: Problem,
    plan: Plan,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    config: SimConfig | None = None,
) -> dict[str, float]:
    """Benchmark columns of one simulated plan, for ``mrta.bench``'s ``evaluate_run`` hook.

    ``sim_time_s`` is the sum of the robots' completion times (the paper's
    "Time (s)"), ``sim_makespan_s`` the last completion; then waiting time,
    collisions and the number of robots that got stuck. Module-level, so a
    ``functools.partial`` of it (e.g. with ``grid=default_map()``) can be sent
    to benchmark worker processes.
    """
    from mrta.sim import simulate  # ir-sim only when simulating

    r = simulate(problem, plan, grid=grid, config=config)
    return {
        "sim_time_s": r.sum_completion_times,
        "sim_makespan_s": r.makespan,
        "sim_waiting_s": r.waiting_time,
        "sim_collisions": float(r.collisions),
        "sim_stuck": float(len(r.stuck)),
    }


def simulate_run(
    problem: Problem,
    plan: Plan,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    config: SimConfig | None = None,
) -> dict[str, float]:
    """Drive ``plan`` in the simulator and return the benchmark's simulation columns.

    Parameters
    ----------
    problem, plan
        The instance and a plan for it.
    grid
        The map (the robots drive around its walls), or ``None`` for straight
        lines between the stops.
    config
        Simulator settings (TurtleBot3 Burger defaults).

    Returns
    -------
    dict
        :data:`SIM_COLUMNS` -> value; counts as floats.

    Examples
    --------
    >>> from mrta.problem import Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (1, 0), (1, 1))])
    >>> cols = simulate_run(p, Plan({"r0": ["t0"]}))
    >>> cols["sim_time_s"] >= 2 / 0.22, cols["sim_collisions"], cols["sim_stuck"]
    (True, 0.0, 0.0)
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MrtaWarning)
        columns = sim_columns(problem, plan, grid, config=config)
    num_warnings = 0
    for w in caught:
        if issubclass(w.category, MrtaWarning):
            num_warnings += 1
        else:  # not ours to count: pass it on unchanged
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
    out = {name: float(columns[name]) for name in SIM_COLUMNS if name in columns}
    out["sim_warnings"] = float(num_warnings)
    return out


def make_sim_hook(
    grid: OccupancyGrid | FreeSpace | None, config: SimConfig
) -> Callable[[Problem, Plan], Mapping[str, float]]:
    """:func:`simulate_run` bound to a map and settings (picklable, for worker processes)."""
    return functools.partial(simulate_run, grid=grid, config=config)


def table_columns(names: Iterable[str]) -> dict[str, str]:
    """Extra columns of the summary table, with headers, from the runs' extra column ``names``.

    The simulation columns of :data:`SIM_TABLE_COLUMNS` get their headers; the
    other simulation columns are summed up below the table instead
    (:func:`sim_totals`); any other column (from a custom hook) keeps its name.
    """
    out = {}
    for name in names:
        if name in SIM_TABLE_COLUMNS:
            out[name] = SIM_TABLE_COLUMNS[name]
        elif name not in SIM_COLUMNS:
            out[name] = name
    return out


@dataclass(frozen=True)
class SimTotals:
    """Simulation counts over all runs of a benchmark.

    Attributes
    ----------
    num_runs
        Plans that were simulated.
    collisions
        Contacts (walls or robots) over all runs; must be 0.
    stuck
        Robots that could not finish, over all runs; must be 0.
    warnings
        Simulator warnings over all runs (stops closer to a wall than the radius).
    waiting_s
        Total time robots stood waiting for each other, in seconds.
    bad_runs
        ``"<size> tasks, run <k>, <solver>: ..."`` for every run with a collision
        or a stuck robot.
    """

    num_runs: int
    collisions: int
    stuck: int
    warnings: int
    waiting_s: float
    bad_runs: tuple[str, ...]

    @property
    def is_clean(self) -> bool:
        """No collision and no robot stuck."""
        return self.collisions == 0 and self.stuck == 0

    def describe(self) -> str:
        """One paragraph: the counts, and a loud warning when a run collided or got stuck."""
        text = (
            f"Simulation: {self.num_runs} plans driven; {self.collisions} collisions, "
            f"{self.stuck} robots stuck, {self.warnings} simulator warnings, "
            f"{self.waiting_s:.1f} s waiting in total."
        )
        if self.is_clean:
            return text
        shown = "; ".join(self.bad_runs[:10])
        more = f"; and {len(self.bad_runs) - 10} more" if len(self.bad_runs) > 10 else ""
        return (
            f"{text}\n\n**WARNING: the simulation is not clean: {self.collisions} collision(s) "
            f"and {self.stuck} robot(s) stuck in {len(self.bad_runs)} run(s). Their simulated "
            f"times are not valid completion times (a stuck robot's time is when it gave up).** "
            f"Runs: {shown}{more}. See the `sim_collisions` and `sim_stuck` columns of "
            "`results.csv`."
        )


def sim_totals(rows: Iterable[RunRecord]) -> SimTotals | None:
    """Add up the simulation columns of ``rows``; ``None`` if no run was simulated."""
    num_runs = collisions = stuck = num_warnings = 0
    waiting = 0.0
    bad: list[str] = []
    for r in rows:
        if "sim_time_s" not in r.extra:
            continue
        num_runs += 1
        c = int(r.extra.get("sim_collisions", 0.0))
        s = int(r.extra.get("sim_stuck", 0.0))
        collisions += c
        stuck += s
        num_warnings += int(r.extra.get("sim_warnings", 0.0))
        w = r.extra.get("sim_waiting_s", 0.0)
        waiting += w if math.isfinite(w) else 0.0
        if c or s:
            bad.append(
                f"{r.size} tasks, run {r.run}, {r.solver}: {c} collision(s), {s} robot(s) stuck"
            )
    if num_runs == 0:
        return None
    return SimTotals(num_runs, collisions, stuck, num_warnings, waiting, tuple(bad))
