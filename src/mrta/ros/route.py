"""A robot's open work as the stops and waypoints it is sent (no ROS needed).

From the dispatcher's :meth:`~mrta.dispatch.Dispatcher.state`: a robot
carrying an item drives to its drop-off first, then to the pickup and
drop-off of each task of its route. On a map the legs go around obstacles
(:func:`mrta.paths.route_around_obstacles`); without one they are straight.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from mrta.errors import InputError, UnreachableError
from mrta.maps import FreeSpace
from mrta.paths import Waypoint, route_around_obstacles
from mrta.problem import Point, Task
from mrta.ros.protocol import finite_or_none


@dataclass(frozen=True)
class RobotRoute:
    """What one robot is sent: its stops in order and the path through them.

    ``points[0]`` is the robot's position when planned; ``indices[k]`` is the
    index in ``points`` of ``stops[k]``; ``etas[k]`` its planned time
    (dispatcher seconds: arrival at a pickup, completion of a drop-off).
    """

    robot: str
    status: str
    position: Point
    stops: tuple[Waypoint, ...]
    points: tuple[Waypoint, ...]
    indices: tuple[int, ...]
    services: tuple[float, ...]
    etas: tuple[float | None, ...]
    warning: str | None = None

    def stop_map(self) -> dict[int, tuple[str, str]]:
        """``{index in points: (kind, task)}`` of every stop."""
        return {i: (w.kind, str(w.task)) for i, w in zip(self.indices, self.stops, strict=True)}

    def to_dict(self) -> dict[str, Any]:
        """The robot's entry in ``/mrta/assignments``."""
        tasks = []
        for w in self.stops:
            if w.task not in tasks:
                tasks.append(w.task)
        return {
            "id": self.robot,
            "status": self.status,
            "position": [round(self.position[0], 3), round(self.position[1], 3)],
            "route": tasks,
            "stops": [
                {
                    "index": i,
                    "kind": w.kind,
                    "task": w.task,
                    "x": round(w.x, 3),
                    "y": round(w.y, 3),
                    "service_s": s,
                    "eta_s": None if eta is None else finite_or_none(eta),
                }
                for i, w, s, eta in zip(
                    self.indices, self.stops, self.services, self.etas, strict=True
                )
            ],
        }


def robot_stops(entry: Mapping[str, Any], task_of: Callable[[str], Task]) -> list[Waypoint]:
    """The stops of one robot of the dispatcher's state, in driving order.

    ``entry["route"]`` starts with the item the robot carries, if any (its
    drop-off is then the first stop); ``task_of`` gives a task as it stands
    now (an item put down by a failed robot is picked up where it lies).
    """
    stops: list[Waypoint] = []
    carried = entry.get("task") if entry.get("status") == "carrying" else None
    for tid in entry.get("route", []):
        task = task_of(tid)
        if tid != carried:
            stops.append(Waypoint(*task.pickup, "pickup", tid))
        stops.append(Waypoint(*task.dropoff, "dropoff", tid))
    return stops


def robot_route(
    entry: Mapping[str, Any],
    task_of: Callable[[str], Task],
    schedule: Mapping[str, Any],
    space: FreeSpace | None = None,
    previous: RobotRoute | None = None,
) -> RobotRoute:
    """:class:`RobotRoute` of one robot entry of the dispatcher's state.

    If ``previous`` (the route sent last) has the same stops, its path is
    kept (the robot is on it) and only status, position and times are new.
    """
    rid = str(entry["id"])
    position = (float(entry["position"][0]), float(entry["position"][1]))
    stops = robot_stops(entry, task_of)
    warning = None
    if previous is not None and previous.stops == tuple(stops):
        points, indices = list(previous.points), list(previous.indices)
    else:
        points = [Waypoint(*position, "start"), *stops]
        if space is not None and stops:
            try:
                points = route_around_obstacles(space, rid, points)
            except (InputError, UnreachableError) as exc:  # e.g. a pose inside inflated walls
                warning = f"{exc}; sending straight lines between its stops"
        indices, k = [], 0
        for i, p in enumerate(points):
            if i > 0 and k < len(stops) and p == stops[k]:
                indices.append(i)
                k += 1
    services, etas = [], []
    for w in stops:
        task = task_of(str(w.task))
        times = schedule.get(str(w.task))
        if w.kind == "pickup":
            services.append(task.pickup_service)
            etas.append(None if times is None else float(times.pickup_s))
        else:
            services.append(task.dropoff_service)
            etas.append(None if times is None else float(times.dropoff_s))
    return RobotRoute(
        rid,
        str(entry.get("status", "idle")),
        position,
        tuple(stops),
        tuple(points),
        tuple(indices),
        tuple(services),
        tuple(etas),
        warning,
    )


def robot_routes(
    state: Mapping[str, Any],
    task_of: Callable[[str], Task],
    schedule: Mapping[str, Any],
    space: FreeSpace | None = None,
    previous: Mapping[str, RobotRoute] | None = None,
) -> dict[str, RobotRoute]:
    """:func:`robot_route` of every robot of the dispatcher's state."""
    before = previous or {}
    return {
        str(e["id"]): robot_route(e, task_of, schedule, space, before.get(str(e["id"])))
        for e in state["robots"]
    }
