"""The command line's loaders of instances, plans and maps: one home, one set of rules.

Every command (``solve``, ``evaluate``, ``simulate``, ``export``) loads its
inputs here, so all of them reject the same files with the same words.

**A plan of another instance** is an error in every command: a plan file
whose ``"instance"`` field names another instance than the one given is
refused, even when its robot and task ids happen to fit (generated
instances all use ``r0, r1, ...`` and ``t0, t1, ...``, so a plan of another
instance often *fits* and would silently be scored, driven or exported with
the wrong points). A plan without an ``"instance"`` field (written by hand)
is accepted if it fits the instance. To use a plan with a renamed
instance, edit the plan's ``"instance"`` field.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from mrta.errors import InputError
from mrta.io import read_json

# The library is imported inside the loaders, so that the command line starts
# without numpy and friends (see mrta._lazy).
if TYPE_CHECKING:
    from mrta.maps import FreeSpace, OccupancyGrid
    from mrta.plan import Plan
    from mrta.problem import Problem


def load_instance(path: str | Path, *, matrices: bool = False) -> Problem:
    """The instance file ``path`` (see :func:`mrta.problem.read_instance`).

    A Li & Lim benchmark file (``.txt``, or a first line of three numbers) is
    read by :func:`mrta.lilim.read_lilim`.

    With ``matrices`` (for commands that build cost matrices: ``solve``,
    ``evaluate``), an instance whose matrices would not fit in memory is
    refused as soon as its robots and tasks are counted, before they are
    validated one by one (which takes tens of seconds for 400 000 tasks).
    """
    from mrta.lilim import is_lilim_file, read_lilim
    from mrta.problem import problem_from_dict

    if is_lilim_file(path):  # a Li & Lim benchmark file (.txt): read directly
        return read_lilim(path)
    data = read_json(path, "instance")
    robots, tasks = (data.get(k) if isinstance(data, dict) else None for k in ("robots", "tasks"))
    if matrices and isinstance(robots, list) and isinstance(tasks, list):
        from mrta.solvers.memory import check_setup_memory

        check_setup_memory(len(robots), len(tasks))
    return problem_from_dict(data)


def load_plan_data(problem: Problem, path: str | Path) -> tuple[Plan, dict[str, Any]]:
    """Plan JSON ``path`` checked against ``problem``, and the file's parsed content.

    Raises
    ------
    InputError
        If the file names another instance (the rule of this module), or the
        plan does not fit the problem (unknown robot or task, a task missed
        or done twice).
    """
    from mrta.plan import check_plan, plan_from_dict

    data: Any = read_json(path, "plan")
    plan = plan_from_dict(data)
    made_for = data.get("instance")
    if made_for is not None and made_for != problem.name:
        raise InputError(
            f"plan {str(path)!r} was made for instance {made_for!r}, not {problem.name!r}; "
            "give the plan's own instance (or edit its 'instance' field)"
        )
    check_plan(problem, plan)
    return plan, data


def load_plan_for(problem: Problem, path: str | Path) -> Plan:
    """Plan JSON ``path`` checked against ``problem`` (see :func:`load_plan_data`)."""
    return load_plan_data(problem, path)[0]


def load_grid(spec: str | None) -> OccupancyGrid | None:
    """The map named by ``--map`` (a ROS map YAML, or ``default``), or ``None``."""
    if spec is None:
        return None
    from mrta.maps import load_map

    return load_map(spec)


def load_free_space(
    spec: str | None, robot_radius: float | None, safety_margin: float | None
) -> FreeSpace | None:
    """The map named by ``--map``, inflated by the robot radius and margin (``None``: no map)."""
    if spec is None:
        if robot_radius is not None or safety_margin is not None:
            raise InputError("--robot-radius and --safety-margin need --map")
        return None
    from mrta.maps import as_free_space, load_map

    return as_free_space(load_map(spec), robot_radius, safety_margin)


__all__ = [
    "load_free_space",
    "load_grid",
    "load_instance",
    "load_plan_data",
    "load_plan_for",
]
