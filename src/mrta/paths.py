"""Waypoints of a plan: what each robot drives through, for the simulator and Nav2.

Without a map a robot drives straight lines: start -> pickup -> drop-off -> ...
With a map (:class:`~mrta.maps.OccupancyGrid`), each leg between two stops is
the shortest collision-free path on the inflated grid, pulled taut into few
``via`` waypoints (:func:`mrta.geodesic.shortest_path`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mrta.errors import InputError, UnreachableError
from mrta.plan import Plan, check_plan
from mrta.problem import Problem

if TYPE_CHECKING:
    from mrta.maps import FreeSpace, OccupancyGrid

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


def plan_waypoints(
    problem: Problem,
    plan: Plan,
    grid: OccupancyGrid | FreeSpace | None = None,
    *,
    robot_radius: float | None = None,
    safety_margin: float | None = None,
) -> dict[str, list[Waypoint]]:
    """Waypoints of every robot: its start, then each pickup and drop-off.

    Parameters
    ----------
    problem, plan
        The instance and a valid plan for it.
    grid
        Optional map. Without it, robots drive straight lines between their
        stops. With it, ``via`` waypoints are inserted between consecutive
        stops so that every straight segment stays in free space inflated by
        ``robot_radius + safety_margin`` (default 0.105 m, no margin): every
        point of it is at least that far from every occupied or unknown cell
        (:func:`mrta.maps.inflate`).
    robot_radius, safety_margin
        Inflation of ``grid`` in metres.

    Raises
    ------
    InputError
        If the plan is invalid, or (with a map) a stop is off the map or in
        an obstacle.
    UnreachableError
        If a robot cannot drive to one of its stops on the map.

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
        for tid, is_pickup in plan.stops(robot.id):  # a task's pickup, later its drop-off
            task = problem.tasks[problem.task_index(tid)]
            if is_pickup:
                pts.append(Waypoint(*task.pickup, "pickup", tid))
            else:
                pts.append(Waypoint(*task.dropoff, "dropoff", tid))
        out[robot.id] = pts
    if grid is None:
        if robot_radius is not None or safety_margin is not None:
            raise InputError("robot_radius and safety_margin apply only with a map")
        return out
    from mrta.geodesic import check_points
    from mrta.maps import as_free_space

    space = as_free_space(grid, robot_radius, safety_margin)
    check_points(problem, space)
    return {rid: route_around_obstacles(space, rid, stops) for rid, stops in out.items()}


def route_around_obstacles(
    space: FreeSpace, robot_id: str, stops: list[Waypoint]
) -> list[Waypoint]:
    """``stops`` with ``via`` waypoints inserted so that each segment is collision-free.

    Raises
    ------
    InputError
        If a stop is off the map or in an obstacle of ``space``.
    UnreachableError
        If the robot cannot drive from one stop to the next.
    """
    from mrta.geodesic import shortest_path

    pts = [stops[0]]
    for a, b in itertools.pairwise(stops):
        try:
            path = shortest_path(space, a.xy, b.xy)
        except UnreachableError:
            what = f"{'pickup' if b.kind == 'pickup' else 'drop-off'} of task {b.task!r}"
            raise UnreachableError(
                f"robot {robot_id!r} cannot drive from {a.xy} to the {what} {b.xy} on the map"
            ) from None
        pts.extend(Waypoint(float(x), float(y), "via") for x, y in path[1:-1])
        pts.append(b)
    return pts


def path_length(points: list[Waypoint]) -> float:
    """Length of the polyline through ``points`` in metres."""
    return polyline_length(np.array([p.xy for p in points]).reshape(-1, 2))


def polyline_length(xy: np.ndarray) -> float:
    """Length of the polyline through the ``(k, 2)`` points ``xy`` in metres."""
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
