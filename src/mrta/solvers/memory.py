"""Memory a solve will allocate, estimated before it allocates anything.

:func:`mrta.solve` calls :func:`check_setup_memory` before it builds the cost
matrices and :func:`check_solver_memory` before the solver starts, so that a
problem or a parameter too large for the machine is refused with the
estimate in the message (and a hint) instead of ending in ``MemoryError`` or
the operating system killing the process. The budget is the free memory, or
``MRTA_MAX_MEMORY_GB`` (:func:`mrta.limits.memory_budget`).

The formulas count the solvers' largest arrays (8 bytes per float or index);
they are estimates of the peak, not exact byte counts.
"""

from __future__ import annotations

from typing import Any

from mrta.limits import check_memory

#: Bytes ``milp`` holds per move variable (HiGHS' model, matrix, presolve and
#: search copies, and the Python side): its peak RSS above a greedy solve of
#: the same instance was 1.7 kB per variable at 500 random tasks and 1.4 kB
#: at 1500 (``/usr/bin/time -f %M``).
MILP_BYTES_PER_VARIABLE = 1500.0
#: Address space reserved per solver thread (the default thread stack).
THREAD_STACK_BYTES = 8 * 2**20
_DOUBLE = 8.0


def setup_bytes(num_robots: int, num_tasks: int) -> float:
    """Peak bytes of the cost matrices: S and L in float64, T as :mod:`mrta.costs` stores it.

    (T is float32 above :data:`mrta.costs.FLOAT32_ABOVE_TASKS` tasks; half
    as much again is allowed for the set-up of geodesic matrices.)
    """
    from mrta.costs import FLOAT32_ABOVE_TASKS

    n, m = float(num_robots), float(num_tasks)
    t_entry = 4.0 if num_tasks > FLOAT32_ABOVE_TASKS else _DOUBLE
    return _DOUBLE * (n * m + m) + 1.5 * t_entry * m * m


def check_setup_memory(num_robots: int, num_tasks: int) -> None:
    """Refuse a problem whose cost matrices would not fit in memory."""
    check_memory(
        setup_bytes(num_robots, num_tasks),
        f"the cost matrices of {num_tasks} tasks x {num_robots} robots "
        "(a tasks x tasks matrix of distances)",
        "split the instance into smaller ones",
    )


def solver_bytes(name: str, params: Any, num_robots: int, num_tasks: int) -> tuple[float, str]:
    """Estimated peak bytes of solver ``name`` with ``params``, and the reason.

    The reason names the term that dominates (e.g. ``"ants=1000000000 x 10 tasks"``).
    It is known from the problem's size alone, so it is checked before the
    cost matrices are built (``milp`` counts every move, an upper bound when
    some are impossible). Solvers without a formula count only their share
    of the matrices.
    """
    n, m = float(num_robots), float(num_tasks)
    if name in ("aco", "aco-paper"):
        ants = float(params.ants)
        per_ant = _DOUBLE * (4 * m + n)
        matrices = _DOUBLE * (2 if name == "aco-paper" else 1) * m * m
        return ants * per_ant + matrices, f"ants={params.ants} x {num_tasks} tasks"
    if name == "pso":
        particles = float(params.particles)
        return (
            6 * _DOUBLE * particles * m,
            f"particles={params.particles} x {num_tasks} tasks",
        )
    if name == "milp":
        moves = num_robots * num_tasks + num_tasks * (num_tasks - 1)
        threads = float(params.threads) * THREAD_STACK_BYTES
        if threads > moves * MILP_BYTES_PER_VARIABLE:
            return threads, f"threads={params.threads} (thread stacks)"
        return (
            moves * MILP_BYTES_PER_VARIABLE + threads,
            f"a model of {moves} move variables ({num_tasks} tasks)",
        )
    if name == "greedy":  # insertion costs and the stacked S/T: two tasks x nodes arrays
        return 2 * _DOUBLE * m * (n + m), f"{num_tasks} tasks"
    return 2 * _DOUBLE * m * (n + 1), f"{num_tasks} tasks"


def check_solver_memory(name: str, params: Any, num_robots: int, num_tasks: int) -> None:
    """Refuse a solve whose solver would allocate more than the memory budget.

    Raises
    ------
    InputError
        Naming the solver, the estimate and a way out.
    """
    needed, why = solver_bytes(name, params, num_robots, num_tasks)
    hint = (
        "use --solver aco or greedy, or fewer tasks"
        if name == "milp"
        else "use smaller solver parameters or fewer tasks"
    )
    check_memory(needed, f"solver {name!r} with {why}", hint)


__all__ = [
    "MILP_BYTES_PER_VARIABLE",
    "check_setup_memory",
    "check_solver_memory",
    "setup_bytes",
    "solver_bytes",
]
