"""The paper's experiment (section 4: Table 1 and Fig. 3): a preset of the benchmark sweep.

Protocol: for every size (number of tasks) and run, one instance of the
paper's scenario is generated from a seed derived from the base seed, the size
and the run; every solver plans that same instance with a solver seed derived
the same way (:func:`~mrta.bench.config.instance_seed`,
:func:`~mrta.bench.config.solver_seed`). It is the sweep
``mrta bench run paper:SIZESxRUNS --seeds SEED`` (:func:`mrta.bench.run_sweep`):
the same rows, table and plots.

On a map (``map_spec="default"`` or a ROS map YAML), the instances are drawn in the
map's reachable free space and every solver plans on geodesic cost matrices
(shortest paths around the inflated obstacles), computed once per instance and
shared by all solvers. With ``simulate=True`` (the default on a map) every plan
is also driven in the fleet simulator (:mod:`mrta.sim`, around the walls when
there is a map) and the runs gain the simulated completion time
(:mod:`mrta.bench.simulation`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mrta.bench.config import BenchConfig, PaperSource
from mrta.bench.defaults import PAPER_RUNS, PAPER_SIZES
from mrta.bench.executors import EvaluateRun, MakeCosts
from mrta.bench.report import BenchResult
from mrta.bench.runner import MakeInstance, run_sweep
from mrta.generate import paper_scenario


def run_paper_bench(
    sizes: Sequence[int] = PAPER_SIZES,
    runs: int = PAPER_RUNS,
    solvers: Sequence[str] | None = None,
    seed: int = 0,
    workers: int = 1,
    out_dir: str | Path | None = None,
    *,
    time_limit: float | None = None,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    map_spec: str | None = None,
    robot_radius: float | None = None,
    safety_margin: float | None = None,
    simulate: bool | None = None,
    dwell: float = 0.0,
    evaluate_run: EvaluateRun | None = None,
    make_instance: MakeInstance = paper_scenario,
    make_costs: MakeCosts | None = None,
    progress: bool = False,
    dask: str | None = None,
    resume: bool = False,
    overwrite: bool = True,
    command: str | None = None,
) -> BenchResult:
    """Run the paper's experiment and (optionally) write its outputs.

    Parameters
    ----------
    sizes
        Numbers of tasks, one instance per size and run.
    runs
        Runs (instances) per size.
    solvers
        Registered solver names; :func:`~mrta.bench.config.default_solvers` if not given.
    seed
        Base seed (>= 0); instance and solver seeds derive from it, the size and
        the run.
    workers
        Parallel worker processes (1 runs everything in this process), or the
        size of the Dask ``LocalCluster`` with ``dask="local"``.
    out_dir
        Folder for ``results.csv``, ``summary.md`` and the box plots; nothing is
        written when ``None``.
    time_limit
        Wall-clock seconds per solve, or ``None``.
    params
        Solver parameters, ``{solver: {name: value}}``.
    map_spec
        A ROS map YAML file or ``"default"`` (the embedded warehouse): tasks
        are drawn in its reachable free space and every solver plans on
        geodesic distances (computed once per instance). ``None``: no map,
        Euclidean distances.
    robot_radius, safety_margin
        Inflation of the map in metres (default 0.105 m and 0 m) for drawing
        the tasks and planning. The simulated robots get ``robot_radius`` as
        body radius and are routed around the map's walls by the simulator
        (body radius plus its own path margin, :class:`mrta.sim.SimConfig`).
    simulate
        Drive every plan in the fleet simulator (:mod:`mrta.bench.simulation`);
        ``None`` means on with a map, off without.
    dwell
        Seconds the simulated robots stand at every pickup and drop-off.
    evaluate_run
        Optional ``(problem, plan) -> {column: number}`` adding columns to every
        run (a module-level function when ``workers > 1``).
    make_instance
        ``(num_tasks, seed) -> Problem``; the paper's scenario by default (on
        the map's free space when ``map_spec`` is given).
    make_costs
        ``(problem) -> CostMatrices`` for all solvers on an instance; geodesic
        on ``map_spec``, Euclidean without one, by default.
    progress
        Show a progress bar on stderr (it counts solves, simulation included).
    dask, resume, overwrite, command
        As for :func:`mrta.bench.run_sweep` (here ``overwrite`` is on by default).

    Raises
    ------
    InputError
        For an unknown solver, bad parameter, bad setting, or a map the
        paper's robots do not fit on.

    Examples
    --------
    >>> res = run_paper_bench(sizes=[3], runs=2, solvers=["aco-paper"])
    >>> [(r.size, r.run, r.solver) for r in res.rows]
    [(3, 0, 'aco-paper'), (3, 1, 'aco-paper')]
    """
    config = BenchConfig(
        sources=(PaperSource(tuple(sizes), runs),),
        solvers=tuple(solvers or ()),
        seeds=(seed,),
        workers=workers,
        dask=dask,
        time_limit=time_limit,
        params=params or {},
        map_spec=None if map_spec is None else str(map_spec),
        robot_radius=robot_radius,
        safety_margin=safety_margin,
        simulate=(map_spec is not None) if simulate is None else simulate,
        dwell=dwell,
    )
    return run_sweep(
        config,
        out_dir,
        resume=resume,
        overwrite=overwrite,
        command=command,
        evaluate_run=evaluate_run,
        make_instance=make_instance,
        make_costs=make_costs,
        progress=progress,
    )
