"""The bench's simulation columns and their totals."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from mrta.bench.simulation import SIM_COLUMNS, sim_totals, simulate_run, table_columns
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task


@dataclass(frozen=True)
class _Run:
    size: int
    run: int
    solver: str
    extra: Mapping[str, float] = field(default_factory=dict)


def test_simulate_run_returns_every_simulation_column() -> None:
    """One simulated run gives all columns, a clean run no collisions or stuck robots."""
    problem = Problem((Robot("r0", (0, 0)),), (Task("t0", (1, 0), (1, 1)),))
    cols = simulate_run(problem, Plan({"r0": ("t0",)}))
    assert set(cols) == set(SIM_COLUMNS)
    assert cols["sim_time_s"] >= 2 / 0.22
    assert cols["sim_collisions"] == cols["sim_stuck"] == cols["sim_warnings"] == 0.0


def test_table_shows_times_and_keeps_custom_columns() -> None:
    """Sim time and makespan get headers, counts go below the table, others keep names."""
    names = [*SIM_COLUMNS, "energy_kwh"]
    assert table_columns(names) == {
        "sim_time_s": "Sim time (s)",
        "sim_makespan_s": "Sim makespan (s)",
        "energy_kwh": "energy_kwh",
    }


def test_totals_count_bad_runs_and_warn() -> None:
    """Collisions and stuck robots are added up and the runs named in a warning."""
    rows = [
        _Run(5, 0, "aco", {"sim_time_s": 10.0, "sim_waiting_s": 1.5}),
        _Run(5, 1, "pso", {"sim_time_s": 12.0, "sim_collisions": 2.0, "sim_warnings": 1.0}),
        _Run(10, 0, "aco", {"sim_time_s": 20.0, "sim_stuck": 1.0, "sim_waiting_s": 0.5}),
        _Run(10, 1, "milp"),  # not simulated
    ]
    totals = sim_totals(rows)
    assert totals is not None
    assert (totals.num_runs, totals.collisions, totals.stuck, totals.warnings) == (3, 2, 1, 1)
    assert totals.waiting_s == 2.0 and not totals.is_clean
    assert totals.bad_runs == (
        "5 tasks, run 1, pso: 2 collision(s), 0 robot(s) stuck",
        "10 tasks, run 0, aco: 0 collision(s), 1 robot(s) stuck",
    )
    assert "**WARNING: the simulation is not clean" in totals.describe()
    clean = sim_totals(rows[:1])
    assert clean is not None and clean.is_clean and "WARNING" not in clean.describe()
    assert sim_totals(rows[3:]) is None
