"""The dispatcher node's ROS parameters: names, defaults, and their checks (no ROS needed)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mrta.errors import InputError

# light on purpose: ``mrta --help`` builds the ros options from this module without numpy
#: Default speed of every robot, m/s: a TurtleBot3 Burger (``mrta.problem.ROBOT_SPEED_MPS``).
ROBOT_SPEED_MPS = 0.22

#: Values ``nav2`` takes: use Nav2 when ``nav2_msgs`` imports, always, or never.
NAV2_MODES = ("auto", "on", "off")

#: ROS parameters of the dispatcher node: name -> (default, description).
PARAMETERS: dict[str, tuple[Any, str]] = {
    "robots": (["r0", "r1", "r2"], "robot ids; robot R uses the topics /R/..."),
    "map": ("", "'' (straight lines, Euclidean costs), 'default' or a ROS map YAML"),
    "objective": (
        "delivery",
        "distance | makespan | delivery | weighted, e.g. distance=1,makespan=0.5",
    ),
    "policy": ("replan", "replan | insertion | nearest-idle | batch"),
    "replan_budget": (0.2, "seconds a re-plan may take"),
    "robot_speed": (ROBOT_SPEED_MPS, "speed of every robot in m/s"),
    "robot_skills": ([], "skills per robot, entries 'R=skill1,skill2'"),
    "frame_id": ("map", "TF frame of the plans and of the poses read"),
    "nav2": ("auto", "drive robots through Nav2 NavigateThroughPoses: auto | on | off"),
    "seed": (0, "seed of the solver's random generator"),
    "db": ("", "'' (nothing kept) or an SQLite store file: tasks and plans survive a restart"),
}


@dataclass(frozen=True)
class NodeSettings:
    """Checked parameters of the dispatcher node (see :data:`PARAMETERS`)."""

    robots: tuple[str, ...] = ("r0", "r1", "r2")
    map: str = ""
    objective: str = "delivery"
    policy: str = "replan"
    replan_budget: float = 0.2
    robot_speed: float = ROBOT_SPEED_MPS
    robot_skills: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    frame_id: str = "map"
    nav2: str = "auto"
    seed: int = 0
    db: str = ""


def parse_robot_skills(entries: Sequence[str], robots: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """``['r0=lift,arm', 'r1=lift']`` as ``{'r0': ('arm', 'lift'), 'r1': ('lift',)}``.

    Examples
    --------
    >>> parse_robot_skills(["r0=lift,arm"], ["r0", "r1"])
    {'r0': ('arm', 'lift')}
    """
    out: dict[str, tuple[str, ...]] = {}
    for entry in entries:
        if not entry.strip():
            continue
        rid, sep, skills = entry.partition("=")
        rid = rid.strip()
        if not sep or not rid:
            raise InputError(f"robot_skills: expected 'ROBOT=skill1,skill2', got {entry!r}")
        if rid not in robots:
            raise InputError(f"robot_skills: {rid!r} is not one of the robots {', '.join(robots)}")
        if rid in out:
            raise InputError(f"robot_skills: robot {rid!r} is listed twice")
        names = [s.strip() for s in skills.split(",") if s.strip()]
        out[rid] = tuple(sorted(set(names)))
    return out


def check_robot_ids(robots: Sequence[str]) -> tuple[str, ...]:
    """``robots`` if they are distinct ids that can name ROS namespaces, else InputError.

    Examples
    --------
    >>> check_robot_ids(["r0", "tb3_1"])
    ('r0', 'tb3_1')
    """
    if not robots or any(not r for r in robots):
        raise InputError(f"robots: expected a list of robot ids, got {list(robots)!r}")
    if len(set(robots)) != len(robots):
        raise InputError(f"robots: an id appears twice in {list(robots)!r}")
    from mrta.ros.poses import _ROS_NAME

    bad = [r for r in robots if not _ROS_NAME.match(r)]
    if bad:
        raise InputError(
            f"robots: {', '.join(map(repr, bad))} cannot name a ROS namespace "
            "(letters, digits and underscores, starting with a letter)"
        )
    return tuple(robots)


def _positive(values: Mapping[str, Any], name: str, what: str) -> float:
    value = values.get(name, PARAMETERS[name][0])
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} must be {what}, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be {what} > 0, got {value!r}")
    return float(value)


def _frame_id(frame_id: str) -> str:
    from mrta.ros.poses import check_frame_id

    return check_frame_id(frame_id)


def _strings(value: Any) -> list[str]:
    """A parameter that is a string or a list of strings, as a list."""
    if isinstance(value, str):
        return [value]
    return [str(v) for v in value]


def settings_from_parameters(values: Mapping[str, Any]) -> NodeSettings:
    """Check parameter values (as ROS hands them over) and return them as settings.

    Raises
    ------
    InputError
        If a value is of the wrong kind or out of range. The objective and
        policy are checked by the dispatcher itself, the map by its reader.
    """
    robots = [r.strip() for r in _strings(values.get("robots", PARAMETERS["robots"][0]))]
    if len(robots) == 1 and "," in robots[0]:  # robots:=r0,r1 given as one string
        robots = [r.strip() for r in robots[0].split(",")]
    robots = list(check_robot_ids(robots))
    speed = _positive(values, "robot_speed", "a speed in m/s")
    budget = _positive(values, "replan_budget", "a number of seconds")
    nav2 = str(values.get("nav2", "auto"))
    if nav2 not in NAV2_MODES:
        raise InputError(f"nav2 must be one of {', '.join(NAV2_MODES)}, got {nav2!r}")
    seed = values.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    return NodeSettings(
        robots=tuple(robots),
        map=str(values.get("map", "")).strip(),
        objective=str(values.get("objective", "delivery")),
        policy=str(values.get("policy", "replan")),
        replan_budget=budget,
        robot_speed=speed,
        robot_skills=parse_robot_skills(_strings(values.get("robot_skills", [])), robots),
        frame_id=_frame_id(str(values.get("frame_id", "map"))),
        nav2=nav2,
        seed=seed,
        db=""
        if str(values.get("db", "")).strip() == ":memory:"
        else str(values.get("db", "")).strip(),
    )
