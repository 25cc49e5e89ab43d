"""Fleet simulation: drive a plan in ir-sim and measure what it really takes.

>>> from mrta.generate import paper_scenario
>>> from mrta.sim import simulate
>>> from mrta.result import solve
>>> problem = paper_scenario(3, seed=0)
>>> result = simulate(problem, solve(problem, "aco-paper", seed=0).plan)
>>> result.collisions, result.all_done
(0, True)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.sim.config import SimConfig
    from mrta.sim.engine import SimTimes, sim_columns, simulate, simulated_times
    from mrta.sim.result import RobotSimStats, SimEvent, SimResult, format_sim_table
    from mrta.sim.world import SimObstacles

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.sim.config": ["SimConfig"],
        "mrta.sim.engine": ["SimTimes", "sim_columns", "simulate", "simulated_times"],
        "mrta.sim.result": ["RobotSimStats", "SimEvent", "SimResult", "format_sim_table"],
        "mrta.sim.world": ["SimObstacles"],
    },
)

__all__ = [
    "RobotSimStats",
    "SimConfig",
    "SimEvent",
    "SimObstacles",
    "SimResult",
    "SimTimes",
    "format_sim_table",
    "sim_columns",
    "simulate",
    "simulated_times",
]
