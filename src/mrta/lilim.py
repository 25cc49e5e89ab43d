"""The Li & Lim pickup-and-delivery benchmark: instances in, SINTEF ``.sol`` routes out, a checker.

An instance file (Li & Lim, ICTAI 2001) is tab- or space-separated integers:
line 1 is ``K Q S`` (vehicles, capacity, speed: ignored), then one line per
node ``id x y demand earliest latest service pickup_index delivery_index``.
Node 0 is the depot; its ``latest`` is when every vehicle must be back. A
pickup has demand > 0, ``pickup_index`` 0 and ``delivery_index`` its partner;
a delivery has demand < 0 and ``pickup_index`` its partner.

:func:`read_lilim` turns it into a :class:`~mrta.problem.Problem` of the full
model: ``K`` robots ``v1 .. vK`` of capacity ``Q`` and speed 1 that start and
end at the depot, with shift ``[depot earliest, depot latest]``; one task
``t<pickup node id>`` per pickup-delivery pair, with its demand, windows and
service times. Travel time equals the double-precision Euclidean distance.

A solution in SINTEF's format lists one route per line, node ids without the
depot::

    Route 1 : 32 171 65 ...

:func:`check_solution` verifies such routes against the instance on its own
(it shares nothing with :mod:`mrta.plan`): every node once, each pickup
before its delivery on the same route, load within the capacity, service
inside every window, back at the depot by its latest time, at most ``K``
routes. Parsing (text -> data) is kept apart from file I/O, as in vrplib.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrta.errors import InputError
from mrta.io import read_json, read_text, write_file, write_json
from mrta.problem import Problem, Robot, Task, problem_from_dict, problem_to_dict

#: Relative tolerance of the checker's time and load comparisons (sums of double distances).
CHECK_TOL = 1e-9


@dataclass(frozen=True)
class Node:
    """One line of a Li & Lim file."""

    id: int
    x: float
    y: float
    demand: float
    earliest: float
    latest: float
    service: float
    pickup: int
    delivery: int


@dataclass(frozen=True)
class LiLimData:
    """A parsed Li & Lim instance.

    Attributes
    ----------
    name
        The instance name (the file's stem, e.g. ``lc101``).
    num_vehicles, capacity
        ``K`` and ``Q`` of line 1.
    nodes
        Node id -> :class:`Node`; node 0 is the depot.
    pairs
        ``(pickup id, delivery id)`` per request, in the order of the pickups in the file.
    """

    name: str
    num_vehicles: int
    capacity: float
    nodes: Mapping[int, Node]
    pairs: tuple[tuple[int, int], ...] = field(default=())

    @property
    def depot(self) -> Node:
        """Node 0."""
        return self.nodes[0]


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{where}: {text!r} is not finite")
    return value


def parse_lilim(text: str, name: str = "lilim") -> LiLimData:
    """Parse the text of a Li & Lim instance.

    Raises
    ------
    InputError
        Naming the line for a malformed header or node, a repeated node id,
        a missing depot, or pickups and deliveries that do not pair up.
    """
    lines = [(k + 1, line.split()) for k, line in enumerate(text.splitlines()) if line.strip()]
    if not lines:
        raise InputError(f"Li & Lim instance {name!r} is empty")
    first, head = lines[0]
    if len(head) != 3:
        raise InputError(
            f"Li & Lim instance {name!r}, line {first}: expected 'vehicles capacity speed', "
            f"got {len(head)} fields"
        )
    k = _number(head[0], f"{name}, line {first}: vehicles")
    q = _number(head[1], f"{name}, line {first}: capacity")
    if k < 1 or k != int(k):
        raise InputError(f"{name}, line {first}: the number of vehicles must be a positive integer")
    if q <= 0:
        raise InputError(f"{name}, line {first}: the capacity must be positive, got {q:g}")
    nodes: dict[int, Node] = {}
    for lineno, parts in lines[1:]:
        where = f"{name}, line {lineno}"
        if len(parts) != 9:
            raise InputError(
                f"{where}: expected 9 fields (id x y demand earliest latest "
                f"service pickup delivery), got {len(parts)}"
            )
        vals = [_number(p, where) for p in parts]
        nid = int(vals[0])
        if nid != vals[0] or nid < 0:
            raise InputError(f"{where}: node id {parts[0]!r} is not a non-negative integer")
        if nid in nodes:
            raise InputError(f"{where}: node {nid} appears twice")
        nodes[nid] = Node(
            nid, vals[1], vals[2], vals[3], vals[4], vals[5], vals[6], int(vals[7]), int(vals[8])
        )
    if 0 not in nodes:
        raise InputError(f"Li & Lim instance {name!r} has no depot (node 0)")
    pairs: list[tuple[int, int]] = []
    for node in nodes.values():
        if node.id == 0:
            continue
        where = f"{name}: node {node.id}"
        if node.earliest > node.latest:
            raise InputError(f"{where}: earliest {node.earliest:g} is after latest {node.latest:g}")
        if node.delivery:  # a pickup
            partner = nodes.get(node.delivery)
            if partner is None or partner.pickup != node.id:
                raise InputError(
                    f"{where}: its delivery {node.delivery} does not name it as pickup"
                )
            pairs.append((node.id, node.delivery))
        elif node.pickup:  # a delivery
            partner = nodes.get(node.pickup)
            if partner is None or partner.delivery != node.id:
                raise InputError(f"{where}: its pickup {node.pickup} does not name it as delivery")
        else:
            raise InputError(f"{where} is neither a pickup nor a delivery")
    return LiLimData(name, int(k), q, nodes, tuple(pairs))


def read_lilim_data(path: str | Path) -> LiLimData:
    """Read and parse a Li & Lim file (:func:`parse_lilim`)."""
    path = Path(path)
    return parse_lilim(read_text(path, "Li & Lim instance"), path.stem)


def task_id(pickup_node: int) -> str:
    """The task id of the request picked up at node ``pickup_node``: ``t<id>``."""
    return f"t{pickup_node}"


def to_problem(data: LiLimData) -> Problem:
    """The :class:`~mrta.problem.Problem` of a Li & Lim instance (see the module docstring)."""
    depot = data.depot
    home = (depot.x, depot.y)
    shift = (depot.earliest, depot.latest)
    robots = tuple(
        Robot(f"v{k + 1}", home, speed=1.0, capacity=data.capacity, end=home, shift=shift)
        for k in range(data.num_vehicles)
    )
    tasks = []
    for p, d in data.pairs:
        a, b = data.nodes[p], data.nodes[d]
        tasks.append(
            Task(
                task_id(p),
                (a.x, a.y),
                (b.x, b.y),
                pickup_service=a.service,
                dropoff_service=b.service,
                demand=a.demand,
                pickup_window=(a.earliest, a.latest),
                dropoff_window=(b.earliest, b.latest),
            )
        )
    return Problem(robots, tuple(tasks), data.name)


def read_lilim(path: str | Path) -> Problem:
    """Read a Li & Lim instance file as a :class:`~mrta.problem.Problem`.

    Examples
    --------
    >>> import tempfile, os
    >>> text = "2\\t10\\t1\\n0 0 0 0 0 100 0 0 0\\n1 3 4 5 0 50 1 0 2\\n2 6 8 -5 0 90 1 1 0\\n"
    >>> with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as fh:
    ...     _ = fh.write(text)
    >>> p = read_lilim(fh.name); os.unlink(fh.name)
    >>> [t.id for t in p.tasks], p.robots[0].capacity, p.robots[0].shift
    (['t1'], 10.0, (0.0, 100.0))
    """
    return to_problem(read_lilim_data(path))


def is_lilim_file(path: str | Path) -> bool:
    """True for a ``.txt`` file or one whose first line is three numbers (``K Q S``)."""
    path = Path(path)
    if path.suffix.lower() == ".txt":
        return True
    if path.suffix.lower() in (".json", ".yaml", ".yml"):
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            head = fh.readline(200).split()
    except OSError:
        return False
    return len(head) == 3 and all(re.fullmatch(r"-?\d+(\.\d*)?", x) for x in head)


# -- instance JSON with the node ids kept -----------------------------------------------

#: Top-level key of an imported instance JSON that keeps the Li & Lim node ids.
SOURCE_KEY = "source"


def lilim_to_dict(data: LiLimData) -> dict[str, Any]:
    """Instance JSON of a Li & Lim instance, keeping its node ids under ``source``."""
    out = problem_to_dict(to_problem(data))
    out[SOURCE_KEY] = {
        "format": "lilim",
        "depot": 0,
        "nodes": {task_id(p): [p, d] for p, d in data.pairs},
    }
    return out


@dataclass(frozen=True)
class NodeIds:
    """Task id -> ``(pickup node, delivery node)`` of a Li & Lim instance."""

    nodes: Mapping[str, tuple[int, int]]


def node_ids(data: LiLimData) -> NodeIds:
    """The node ids of every task of ``data``."""
    return NodeIds({task_id(p): (p, d) for p, d in data.pairs})


def read_instance_with_nodes(path: str | Path) -> tuple[Problem, NodeIds | None, LiLimData | None]:
    """An instance (Li & Lim text or mrta JSON), its node ids if known, and its Li & Lim data.

    The node ids come from the Li & Lim file, or from the ``source`` of a
    JSON written by ``mrta import lilim``; other JSON instances have none.
    """
    if is_lilim_file(path):
        data = read_lilim_data(path)
        return to_problem(data), node_ids(data), data
    raw = read_json(path, "instance")
    problem = problem_from_dict(raw)
    src = raw.get(SOURCE_KEY) if isinstance(raw, Mapping) else None
    if not isinstance(src, Mapping) or src.get("format") != "lilim":
        return problem, None, None
    nodes = src.get("nodes")
    if not isinstance(nodes, Mapping):
        raise InputError(
            f"instance {str(path)!r}: source.nodes must map task ids to [pickup, delivery]"
        )
    out: dict[str, tuple[int, int]] = {}
    for tid, pair in nodes.items():
        if not (isinstance(pair, list) and len(pair) == 2 and all(type(x) is int for x in pair)):
            raise InputError(
                f"instance {str(path)!r}: source.nodes[{tid!r}] must be [pickup, delivery]"
            )
        out[tid] = (pair[0], pair[1])
    return problem, NodeIds(out), None


# -- SINTEF .sol routes -----------------------------------------------------------------


def sol_routes(
    problem: Problem, stops: Mapping[str, Sequence[tuple[str, bool]]], ids: NodeIds
) -> list[list[int]]:
    """Node-id routes (depot left out) of the robots with stops, in robot order."""
    routes = []
    for robot in problem.robots:
        seq = stops.get(robot.id, ())
        if not seq:
            continue
        route = []
        for tid, is_pickup in seq:
            if tid not in ids.nodes:
                raise InputError(
                    f"task {tid!r} has no Li & Lim node id (not from a Li & Lim instance?)"
                )
            p, d = ids.nodes[tid]
            route.append(p if is_pickup else d)
        routes.append(route)
    return routes


def format_sol(routes: Sequence[Sequence[int]], name: str, reference: str = "mrta") -> str:
    """SINTEF's solution text: a small header, then ``Route k : ids``."""
    lines = [
        f"Instance name : {name}",
        "Authors       : mrta",
        "Date          : -",
        f"Reference     : {reference}",
        "Solution",
    ]
    lines += [f"Route {k + 1} : {' '.join(map(str, r))}" for k, r in enumerate(routes)]
    return "\n".join(lines) + "\n"


def write_sol(
    path: str | Path, routes: Sequence[Sequence[int]], name: str, reference: str = "mrta"
) -> None:
    """Write :func:`format_sol` text to ``path`` atomically."""
    write_file(path, format_sol(routes, name, reference), "solution")


def parse_sol(text: str, where: str = "solution") -> list[list[int]]:
    """Routes of a SINTEF ``.sol`` text (lines ``Route k : ids``; other lines are ignored)."""
    routes = []
    for lineno, line in enumerate(text.splitlines(), 1):
        m = re.match(r"\s*Route\s+\d+\s*:(.*)$", line)
        if not m:
            continue
        try:
            routes.append([int(x) for x in m.group(1).split()])
        except ValueError:
            raise InputError(f"{where}, line {lineno}: route holds a non-integer node id") from None
    return routes


def read_sol(path: str | Path) -> list[list[int]]:
    """Read the routes of a SINTEF ``.sol`` file."""
    return parse_sol(read_text(path, "solution"), f"solution {str(path)!r}")


# -- the checker ------------------------------------------------------------------------


@dataclass(frozen=True)
class SolutionCheck:
    """What :func:`check_solution` found.

    Attributes
    ----------
    num_vehicles
        Non-empty routes.
    distance
        Total distance, depot legs included (double-precision Euclidean).
    errors
        One line per broken rule; empty for a feasible solution.
    """

    num_vehicles: int
    distance: float
    errors: tuple[str, ...]

    @property
    def is_feasible(self) -> bool:
        """True when no rule is broken."""
        return not self.errors


def _dist(a: Node, b: Node) -> float:
    dx, dy = a.x - b.x, a.y - b.y
    return math.sqrt(dx * dx + dy * dy)


def check_solution(data: LiLimData, routes: Sequence[Sequence[int]]) -> SolutionCheck:
    """Check Li & Lim routes (node ids, depot omitted) against the instance, independently.

    Rules: every pickup and delivery visited exactly once; a pickup and its
    delivery on the same route, the pickup first; the load never above the
    capacity; service starts no later than each node's ``latest`` (waiting
    for ``earliest`` is allowed); the vehicle is back at the depot by its
    ``latest``; at most ``K`` non-empty routes.

    Examples
    --------
    >>> text = "1 10 1\\n0 0 0 0 0 100 0 0 0\\n1 3 4 5 0 50 1 0 2\\n2 6 8 -5 0 90 1 1 0\\n"
    >>> c = check_solution(parse_lilim(text, "tiny"), [[1, 2]])
    >>> c.is_feasible, c.num_vehicles, c.distance
    (True, 1, 20.0)
    >>> check_solution(parse_lilim(text, "tiny"), [[2, 1]]).errors[0]
    'route 1: node 2 (delivery of 1) comes before its pickup 1'
    """
    errors: list[str] = []
    depot = data.depot
    seen: dict[int, int] = {}
    total = 0.0
    used = [r for r in routes if len(r)]
    if len(used) > data.num_vehicles:
        errors.append(f"{len(used)} routes, more than the {data.num_vehicles} vehicles available")
    for k, route in enumerate(used, 1):
        load = 0.0
        t = depot.earliest
        prev = depot
        on_route: set[int] = set()
        for nid in route:
            node = data.nodes.get(nid)
            if node is None or nid == 0:
                errors.append(f"route {k}: node {nid} is not a pickup or delivery of the instance")
                continue
            if nid in seen:
                errors.append(
                    f"route {k}: node {nid} is visited again (first on route {seen[nid]})"
                )
            seen[nid] = k
            if node.pickup and node.pickup not in on_route:
                where = "comes before" if node.pickup in route else "is not on the route of"
                errors.append(
                    f"route {k}: node {nid} (delivery of {node.pickup}) {where} its pickup "
                    f"{node.pickup}"
                )
            on_route.add(nid)
            leg = _dist(prev, node)
            total += leg
            t = max(t + leg, node.earliest)
            if t > node.latest * (1 + CHECK_TOL) + CHECK_TOL:
                errors.append(
                    f"route {k}: service at node {nid} starts at {t:.4f}, after its latest "
                    f"{node.latest:g}"
                )
            t += node.service
            load += node.demand
            if load > data.capacity * (1 + CHECK_TOL):
                errors.append(
                    f"route {k}: load {load:g} after node {nid} exceeds the capacity "
                    f"{data.capacity:g}"
                )
            prev = node
        for nid in route:
            node = data.nodes.get(nid)
            if node is not None and node.delivery and node.delivery not in on_route:
                errors.append(
                    f"route {k}: node {nid} is picked up but its delivery {node.delivery} "
                    "is not on the route"
                )
        leg = _dist(prev, depot)
        total += leg
        t += leg
        if t > depot.latest * (1 + CHECK_TOL) + CHECK_TOL:
            errors.append(
                f"route {k}: back at the depot at {t:.4f}, after its latest {depot.latest:g}"
            )
    missing = [nid for nid in data.nodes if nid != 0 and nid not in seen]
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        errors.append(f"node(s) {', '.join(map(str, missing[:5]))}{more} are not visited")
    return SolutionCheck(len(used), total, tuple(errors))


def write_lilim_json(path: str | Path, data: LiLimData) -> None:
    """Write the instance JSON of ``data`` (``mrta import lilim``)."""
    write_json(path, lilim_to_dict(data), "instance")


__all__ = [
    "LiLimData",
    "Node",
    "NodeIds",
    "SolutionCheck",
    "check_solution",
    "format_sol",
    "is_lilim_file",
    "lilim_to_dict",
    "node_ids",
    "parse_lilim",
    "parse_sol",
    "read_instance_with_nodes",
    "read_lilim",
    "read_lilim_data",
    "read_sol",
    "sol_routes",
    "to_problem",
    "write_lilim_json",
    "write_sol",
]
