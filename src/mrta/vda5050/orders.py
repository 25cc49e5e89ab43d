"""The dispatcher's route of one vehicle as a VDA 5050 order, and its updates (no MQTT here).

A vehicle's open work (:func:`route_stops`: the drop-off of an item it
carries, then pickup and drop-off of each queued task) becomes one order:

- nodes: where the vehicle stands (a temporary node, section 6.6.3.1), then
  every stop, with ``via`` nodes between them on a map; an edge between each
  two; ``sequenceId`` 0, 1, 2, ... over nodes and edges;
- a pickup node carries a ``pick`` action, a drop-off node a ``drop`` action
  (HARD blocking; ``loadId`` = task id, ``stationType``, ``loadType``, and
  ``duration`` = the task's service time when it has one);
- the **base** (released) runs up to the drop-off of the next task; the rest
  of the route is the **horizon**, which the master may change freely.

:class:`VehicleOrder` keeps what was sent. :meth:`~VehicleOrder.update`
stitches at the decision point (the last base node, re-sent unchanged), with
``orderUpdateId`` + 1 and ``sequenceId`` s continuing from it; released base
nodes are never sent again nor changed. A change inside the base cannot be an
update: the master cancels the order (``cancelOrder``) and starts a new one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from mrta.problem import Point

#: ``stationType`` and ``loadType`` parameters of every pick and drop.
STATION_TYPE = "floor"
LOAD_TYPE = "item"
#: ``allowedDeviationXY`` of every node, in metres.
NODE_DEVIATION_M = 0.1
#: Via points between two stops: ``legs(a, b)`` -> the points strictly between them.
Legs = Callable[[Point, Point], Sequence[Point]]


@dataclass(frozen=True)
class OrderStop:
    """One stop of a vehicle: the ``pickup`` or ``dropoff`` of ``task`` at ``point``."""

    task: str
    kind: str
    point: Point
    service_s: float = 0.0

    @property
    def action_type(self) -> str:
        """``pick`` or ``drop``."""
        return "pick" if self.kind == "pickup" else "drop"

    @property
    def node_id(self) -> str:
        """``TASK.pick`` or ``TASK.drop``."""
        return f"{self.task}.{self.action_type}"


@dataclass(frozen=True)
class ActionRef:
    """What an action id of an order stands for."""

    task: str
    kind: str  # "pickup" | "dropoff"
    sequence_id: int


def route_stops(
    route: Sequence[str],
    carrying: str | None,
    task_of: Callable[[str], Any],
) -> list[OrderStop]:
    """The stops of a dispatcher route: a carried item's drop-off, then pickup, drop-off, ...

    ``route`` is the robot's route in :attr:`mrta.dispatch.Dispatcher.plan`
    (a carried item first); ``task_of`` gives a task as it stands now.
    """
    stops = []
    for tid in route:
        task = task_of(tid)
        if tid != carrying:
            stops.append(OrderStop(tid, "pickup", task.pickup, task.pickup_service))
        stops.append(OrderStop(tid, "dropoff", task.dropoff, task.dropoff_service))
    return stops


def split_base(stops: Sequence[OrderStop]) -> tuple[list[OrderStop], list[OrderStop]]:
    """``(base, horizon)``: the base ends at the first drop-off."""
    for k, s in enumerate(stops):
        if s.kind == "dropoff":
            return list(stops[: k + 1]), list(stops[k + 1 :])
    return list(stops), []


@dataclass
class VehicleOrder:
    """What the master has sent one vehicle under one ``orderId``.

    Parameters
    ----------
    order_id
        The order's id.
    map_id
        ``mapId`` of every node position.
    legs
        Via points between two stops (``None``: straight edges).
    """

    order_id: str
    map_id: str
    legs: Legs | None = None
    update_id: int = -1
    #: Base nodes sent, in order (never changed once sent).
    base_nodes: list[dict[str, Any]] = field(default_factory=list)
    #: Stops in the base, and in the horizon of the last message.
    base_stops: list[OrderStop] = field(default_factory=list)
    horizon_stops: list[OrderStop] = field(default_factory=list)
    #: Every pick/drop action id of this order -> what it is.
    actions: dict[str, ActionRef] = field(default_factory=dict)

    @property
    def decision_point(self) -> dict[str, Any]:
        """The last base node: where the next update is stitched."""
        return self.base_nodes[-1]

    def start(
        self, position: Point, base: Sequence[OrderStop], horizon: Sequence[OrderStop]
    ) -> dict[str, Any]:
        """The first message (``orderUpdateId`` 0) from ``position`` (the body, no header)."""
        first = self._node(f"{self.order_id}.start", 0, position, True, [])
        self.base_nodes = [first]
        return self._message(first, base, horizon)

    def update(self, release: Sequence[OrderStop], horizon: Sequence[OrderStop]) -> dict[str, Any]:
        """An update: ``release`` appended to the base, ``horizon`` replacing the old horizon."""
        if not self.base_nodes:
            raise ValueError("update before start")
        return self._message(self.decision_point, release, horizon)

    def _message(
        self, stitch: dict[str, Any], release: Sequence[OrderStop], horizon: Sequence[OrderStop]
    ) -> dict[str, Any]:
        self.update_id += 1
        nodes = [stitch]
        edges: list[dict[str, Any]] = []
        seq = int(stitch["sequenceId"])
        at = (float(stitch["nodePosition"]["x"]), float(stitch["nodePosition"]["y"]))
        for released, stops in ((True, release), (False, horizon)):
            for stop in stops:
                via = list(self.legs(at, stop.point)) if self.legs is not None else []
                for k, point in enumerate([*via, stop.point]):
                    is_stop = k == len(via)
                    seq += 2
                    node_id = stop.node_id if is_stop else f"{self.order_id}.n{seq}"
                    actions = [self._action(stop, seq)] if is_stop else []
                    node = self._node(node_id, seq, point, released, actions)
                    edges.append(self._edge(nodes[-1], node, seq - 1, released))
                    nodes.append(node)
                    if released:
                        self.base_nodes.append(node)
                at = stop.point
        self.base_stops.extend(release)
        self.horizon_stops = list(horizon)
        return {
            "orderId": self.order_id,
            "orderUpdateId": self.update_id,
            "nodes": nodes,
            "edges": edges,
        }

    def _node(
        self, node_id: str, seq: int, point: Point, released: bool, actions: list[dict[str, Any]]
    ) -> dict[str, Any]:
        return {
            "nodeId": node_id,
            "sequenceId": seq,
            "released": released,
            "nodePosition": {
                "x": round(float(point[0]), 4),
                "y": round(float(point[1]), 4),
                "mapId": self.map_id,
                "allowedDeviationXY": NODE_DEVIATION_M,
            },
            "actions": actions,
        }

    def _edge(
        self, a: dict[str, Any], b: dict[str, Any], seq: int, released: bool
    ) -> dict[str, Any]:
        pa, pb = a["nodePosition"], b["nodePosition"]
        return {
            "edgeId": f"{self.order_id}.e{seq}",
            "sequenceId": seq,
            "released": released,
            "startNodeId": a["nodeId"],
            "endNodeId": b["nodeId"],
            "length": round(math.hypot(pb["x"] - pa["x"], pb["y"] - pa["y"]), 4),
            "actions": [],
        }

    def action_id(self, stop: OrderStop) -> str:
        """The id of ``stop``'s pick or drop action in this order."""
        return f"{self.order_id}.{stop.task}.{stop.action_type}"

    def _action(self, stop: OrderStop, seq: int) -> dict[str, Any]:
        action_id = self.action_id(stop)
        self.actions[action_id] = ActionRef(stop.task, stop.kind, seq)
        params: list[dict[str, Any]] = [
            {"key": "loadId", "value": stop.task},
            {"key": "stationType", "value": STATION_TYPE},
            {"key": "loadType", "value": LOAD_TYPE},
        ]
        if stop.service_s > 0:
            params.append({"key": "duration", "value": float(stop.service_s)})
        return {
            "actionId": action_id,
            "actionType": stop.action_type,
            "blockingType": "HARD",
            "actionParameters": params,
        }


def cancel_order_body(action_id: str) -> dict[str, Any]:
    """The body of an ``instantActions`` message with one ``cancelOrder``."""
    return {
        "actions": [{"actionId": action_id, "actionType": "cancelOrder", "blockingType": "HARD"}]
    }
