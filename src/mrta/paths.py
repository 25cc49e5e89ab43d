"""Waypoints of a plan: what each robot drives through, for the simulator and Nav2.

Without a map a robot drives straight lines: start -> pickup -> drop-off -> ...
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta.plan import Plan, check_plan
from mrta.problem import Problem

#: Kinds of waypoint. ``via`` points only shape the path around obstacles.
WAYPOINT_KINDS = ("start", "pickup", "dropoff", "via")


@dataclass(frozen=True)
class Waypoint:
    """A point a robot drives through, in metres.

    ``kind`` is one of :data:`WAYPOINT_KINDS`; ``task`` names the task of a
    pickup or drop-off (``None`` for start and via points).
    """

    x: float
    y: float
    kind: str
    task: str | None = None

    @property
    def xy(self) -> tuple[float, float]:
        """The point as ``(x, y)``."""
        return (self.x, self.y)


def plan_waypoints(problem: Problem, plan: Plan) -> dict[str, list[Waypoint]]:
    """Straight-line waypoints of every robot: its start, then each pickup and drop-off.

    Examples
    --------
    >>> from mrta.problem import Robot, Task
    >>> p = Problem([Robot("r0", (0, 0))], [Task("t0", (1, 0), (1, 2))])
    >>> [w.kind for w in plan_waypoints(p, Plan({"r0": ["t0"]}))["r0"]]
    ['start', 'pickup', 'dropoff']
    """
    check_plan(problem, plan)
    out: dict[str, list[Waypoint]] = {}
    for robot in problem.robots:
        pts = [Waypoint(*robot.start, "start")]
        for tid in plan.route(robot.id):
            task = problem.tasks[problem.task_index(tid)]
            pts.append(Waypoint(*task.pickup, "pickup", tid))
            pts.append(Waypoint(*task.dropoff, "dropoff", tid))
        out[robot.id] = pts
    return out


def path_length(points: list[Waypoint]) -> float:
    """Length of the polyline through ``points`` in metres."""
    if len(points) < 2:
        return 0.0
    xy = np.array([p.xy for p in points])
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
