"""What a simulation measured: per robot and for the fleet, beside the planned values."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrta.io import write_json
from mrta.sim.config import SimConfig
from mrta.sim.world import SimObstacles


@dataclass(frozen=True)
class SimEvent:
    """A robot reached a stop: ``kind`` is ``"pickup"`` or ``"dropoff"`` (time in s)."""

    time: float
    robot: str
    kind: str
    task: str


@dataclass(frozen=True)
class RobotSimStats:
    """Measured and planned figures of one robot (metres, seconds).

    Attributes
    ----------
    distance
        Distance the robot actually drove.
    completion_time
        When its last drop-off was done (its dwell included); 0 for a robot
        without tasks. For a robot that did not finish it is the time it
        stopped trying (``stuck`` is then true).
    waiting_time
        Time spent standing for other robots (waiting in its lane, or holding
        aside while yielding); dwells are not counted.
    planned_distance, planned_time
        Length of its planned path and that length at its top speed.
    num_tasks, tasks_done
        Tasks in its route and tasks it delivered.
    num_waits, num_yields, num_detours
        Times it started waiting, stepped aside for a robot of higher priority,
        and drove around a standing robot.
    collisions
        Contacts it started with other robots or obstacles (must be 0).
    stuck, stuck_reason
        Whether it failed to finish, and why (with who kept it waiting).
    stuck_block
        For a stuck robot, who kept it waiting when it gave up
        (:meth:`mrta.sim.traffic.Fleet.block_report`): ``at`` (its position),
        ``since`` (when it started waiting, ``None`` if it was not waiting) and
        ``blocked_by``, each blocker's ``robot``, ``mode``, ``at`` and the
        robots it ``waits_for`` itself.
    """

    robot: str
    distance: float
    completion_time: float
    waiting_time: float
    planned_distance: float
    planned_time: float
    num_tasks: int
    tasks_done: int
    num_waits: int = 0
    num_yields: int = 0
    num_detours: int = 0
    collisions: int = 0
    stuck: bool = False
    stuck_reason: str | None = None
    stuck_block: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready fields."""
        return {
            "distance": self.distance,
            "completion_time": self.completion_time,
            "waiting_time": self.waiting_time,
            "planned_distance": self.planned_distance,
            "planned_time": self.planned_time,
            "num_tasks": self.num_tasks,
            "tasks_done": self.tasks_done,
            "num_waits": self.num_waits,
            "num_yields": self.num_yields,
            "num_detours": self.num_detours,
            "collisions": self.collisions,
            "stuck": self.stuck,
            "stuck_reason": self.stuck_reason,
            "stuck_block": self.stuck_block,
        }


@dataclass(frozen=True)
class SimResult:
    """Outcome of :func:`mrta.sim.simulate`.

    Attributes
    ----------
    robots
        Per-robot figures, in problem order.
    collisions
        Robot-robot contacts (each pair counted once) plus robot-obstacle
        contacts, over the whole run.
    sim_time
        Simulated seconds until every robot finished or the run was stopped.
    wall_time_s
        Wall-clock seconds the run took.
    events
        Every pickup and drop-off reached, in time order.
    times, trajectory
        Sample times ``(k,)`` and robot poses ``(k, n, 3)`` (x, y, yaw) for
        pictures; ``paths`` holds the planned polyline of every robot.
    config
        The settings used.
    map_name
        Name of the obstacle map, if one was used.
    obstacles
        The walls the robots drove among (``None`` without a map), for pictures.
    """

    robots: dict[str, RobotSimStats]
    collisions: int
    sim_time: float
    wall_time_s: float
    events: list[SimEvent] = field(default_factory=list)
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    paths: dict[str, np.ndarray] = field(default_factory=dict)
    config: SimConfig = field(default_factory=SimConfig)
    map_name: str | None = None
    obstacles: SimObstacles | None = field(default=None, repr=False)

    @property
    def makespan(self) -> float:
        """Latest completion time over the robots, in seconds."""
        return max((s.completion_time for s in self.robots.values()), default=0.0)

    @property
    def sum_completion_times(self) -> float:
        """Sum of the robots' completion times, in seconds."""
        return float(sum(s.completion_time for s in self.robots.values()))

    @property
    def total_distance(self) -> float:
        """Distance driven by the whole fleet, in metres."""
        return float(sum(s.distance for s in self.robots.values()))

    @property
    def planned_distance(self) -> float:
        """Planned path length of the whole fleet, in metres."""
        return float(sum(s.planned_distance for s in self.robots.values()))

    @property
    def planned_makespan(self) -> float:
        """Largest planned time (distance / top speed), in seconds."""
        return max((s.planned_time for s in self.robots.values()), default=0.0)

    @property
    def planned_sum_times(self) -> float:
        """Sum of the planned times, in seconds."""
        return float(sum(s.planned_time for s in self.robots.values()))

    @property
    def waiting_time(self) -> float:
        """Waiting time of the whole fleet, in seconds."""
        return float(sum(s.waiting_time for s in self.robots.values()))

    @property
    def stuck(self) -> list[str]:
        """Ids of the robots that did not finish."""
        return [rid for rid, s in self.robots.items() if s.stuck]

    @property
    def all_done(self) -> bool:
        """Whether every robot delivered all its tasks."""
        return not self.stuck

    def summary(self) -> str:
        """One line: makespan, sum of completion times, distance, waits, collisions."""
        stuck = f", STUCK: {'; '.join(self._stuck_notes())}" if self.stuck else ""
        return (
            f"simulated: makespan {self.makespan:.1f} s (planned {self.planned_makespan:.1f}), "
            f"sum of completion times {self.sum_completion_times:.1f} s "
            f"(planned {self.planned_sum_times:.1f}), driven {self.total_distance:.2f} m "
            f"(planned {self.planned_distance:.2f}), waiting {self.waiting_time:.1f} s, "
            f"collisions {self.collisions}{stuck}; {self.wall_time_s:.2f} s wall time"
        )

    def _stuck_notes(self) -> list[str]:
        """Per stuck robot: its id, and who blocks it where since when, if anyone does."""
        notes = []
        for rid in self.stuck:
            block = self.robots[rid].stuck_block
            if block and block["blocked_by"]:
                by = ", ".join(
                    f"{b['robot']} ({b['mode']}) at ({b['at'][0]:.2f}, {b['at'][1]:.2f})"
                    for b in block["blocked_by"]
                )
                x, y = block["at"]
                since = f" since {block['since']:.1f} s" if block["since"] is not None else ""
                notes.append(f"{rid} at ({x:.2f}, {y:.2f}) blocked by {by}{since}")
            else:
                notes.append(rid)
        return notes

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: per-robot figures, fleet figures, settings and events."""
        cfg = self.config
        return {
            "robots": {rid: s.to_dict() for rid, s in self.robots.items()},
            "makespan": self.makespan,
            "sum_completion_times": self.sum_completion_times,
            "total_distance": self.total_distance,
            "waiting_time": self.waiting_time,
            "collisions": self.collisions,
            "all_done": self.all_done,
            "stuck": self.stuck,
            "planned": {
                "total_distance": self.planned_distance,
                "makespan": self.planned_makespan,
                "sum_times": self.planned_sum_times,
            },
            "sim_time": self.sim_time,
            "wall_time_s": self.wall_time_s,
            "map": self.map_name,
            "config": {name: getattr(cfg, name) for name in cfg.__dataclass_fields__},
            "events": [
                {"time": e.time, "robot": e.robot, "kind": e.kind, "task": e.task}
                for e in self.events
            ],
        }

    def write(self, path: str | Path) -> None:
        """Write :meth:`to_dict` as JSON."""
        write_json(path, self.to_dict(), "simulation")


def format_sim_table(result: SimResult) -> str:
    """The table ``mrta simulate`` prints: measured and planned figures per robot."""
    header = (
        "robot",
        "tasks",
        "driven (m)",
        "planned (m)",
        "done at (s)",
        "planned (s)",
        "waiting (s)",
        "collisions",
        "status",
    )
    rows = [header]
    for rid, s in result.robots.items():
        status = f"stuck: {s.stuck_reason}" if s.stuck else "done"
        rows.append(
            (
                rid,
                f"{s.tasks_done}/{s.num_tasks}",
                f"{s.distance:.2f}",
                f"{s.planned_distance:.2f}",
                f"{s.completion_time:.1f}",
                f"{s.planned_time:.1f}",
                f"{s.waiting_time:.1f}",
                str(s.collisions),
                status,
            )
        )
    done = sum(s.tasks_done for s in result.robots.values())
    total = sum(s.num_tasks for s in result.robots.values())
    rows.append(
        (
            "fleet",
            f"{done}/{total}",
            f"{result.total_distance:.2f}",
            f"{result.planned_distance:.2f}",
            f"{result.makespan:.1f}",
            f"{result.planned_makespan:.1f}",
            f"{result.waiting_time:.1f}",
            str(result.collisions),
            "all done" if result.all_done else f"{len(result.stuck)} stuck",
        )
    )
    widths = [max(len(r[c]) for r in rows) for c in range(len(header))]
    lines = []
    for k, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [r[c].rjust(widths[c]) for c in range(1, 8)]
        cells.append(r[8])
        lines.append("  ".join(cells))
        if k == 0 or k == len(rows) - 2:
            lines.append("-" * len(lines[-1]))
    lines.append(
        f"makespan {result.makespan:.1f} s (planned {result.planned_makespan:.1f} s), "
        f"sum of completion times {result.sum_completion_times:.1f} s "
        f"(planned {result.planned_sum_times:.1f} s)"
    )
    return "\n".join(lines)
