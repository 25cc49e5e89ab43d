"""Helpers shared by several test modules: brute-force references, CLI and table parsing."""

from __future__ import annotations

import csv
import itertools
import math
import os
import signal
import statistics
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from mrta.costs import CostMatrices
from mrta.solvers import SolverOutput
from mrta.solvers.greedy import Greedy


def brute_force_optimum(costs: CostMatrices) -> tuple[float, list[list[int]]]:
    """Optimal total cost and routes by enumerating every assignment and order.

    Feasible for ``m <= 7`` tasks and a handful of robots only.
    """
    n, m = costs.num_robots, costs.num_tasks
    best, best_routes = math.inf, [[] for _ in range(n)]
    for perm in itertools.permutations(range(m)):
        # Cut the permutation into n consecutive (possibly empty) routes.
        for cuts in itertools.combinations_with_replacement(range(m + 1), n - 1):
            bounds = (0, *cuts, m)
            routes = [list(perm[bounds[i] : bounds[i + 1]]) for i in range(n)]
            c = costs.total_cost(routes)
            if c < best - 1e-12:
                best, best_routes = c, routes
    return best, best_routes


def cost_from_coordinates(
    starts: np.ndarray, pickups: np.ndarray, dropoffs: np.ndarray, routes: list[list[int]]
) -> list[float]:
    """Per-robot distance recomputed point by point from coordinates (eq. 5)."""
    out = []
    for i, route in enumerate(routes):
        pos, dist = starts[i], 0.0
        for j in route:
            dist += math.dist(pos, pickups[j]) + math.dist(pickups[j], dropoffs[j])
            pos = dropoffs[j]
        out.append(dist)
    return out


def random_costs(
    rng: np.random.Generator, n: int, m: int, *, inf_fraction: float = 0.0
) -> CostMatrices:
    """Asymmetric random cost matrices, with a share of moves made impossible (inf).

    Asymmetric, non-metric costs give the solvers harder cases than points in
    a plane (e.g. many short subtours for a MILP).
    """
    S = rng.uniform(1.0, 10.0, (n, m))
    T = rng.uniform(1.0, 10.0, (m, m))
    L = rng.uniform(0.5, 2.0, m)
    if inf_fraction > 0:
        S[rng.random((n, m)) < inf_fraction] = np.inf
        T[rng.random((m, m)) < inf_fraction] = np.inf
    return CostMatrices(S, T, L, metric="random")


def assert_valid_routes(costs: CostMatrices, routes: list[list[int]]) -> None:
    """Every task exactly once, one route per robot, and only finite-cost moves."""
    assert len(routes) == costs.num_robots
    done = sorted(j for route in routes for j in route)
    assert done == list(range(costs.num_tasks))
    for i, route in enumerate(routes):
        if route:
            assert np.isfinite(costs.S[i, route[0]]), f"robot {i} starts with an impossible move"
            for a, b in itertools.pairwise(route):
                assert np.isfinite(costs.T[a, b]), f"impossible move {a} -> {b}"


def run_cli(argv: list[str]) -> int:
    """``mrta.cli.main`` in-process; argparse's own exits become return codes."""
    from mrta.cli import main

    try:
        return main(list(argv))
    except SystemExit as exc:
        return int(exc.code or 0)


def run_mrta(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run ``mrta args`` in-process; return exit code, stdout and stderr."""
    code = run_cli(args)
    out, err = capsys.readouterr()
    return code, out, err


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """Rows of a CSV file as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def table_cells(text: str) -> dict[tuple[str, str], dict[str, str]]:
    """Parse the Markdown summary table in ``text``: (size, solver) -> column -> cell."""
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    out = {}
    for ln in lines[2:]:
        cells = dict(zip(header, (c.strip() for c in ln.strip("|").split("|")), strict=True))
        out[(cells["Tasks"], cells["Solver"])] = cells
    return out


def fmt_mean_std(values: list[float]) -> str:
    """Mean ± sample std with two decimals, as the bench table prints it, computed independently."""
    return f"{statistics.mean(values):.2f} ± {statistics.stdev(values):.2f}"


class RaisingGreedy(Greedy):
    """``greedy``, except that it raises on every instance of 4 tasks (a solver bug).

    Module-level, so that worker processes (pool or Dask) can load it by name.
    """

    name: ClassVar[str] = "raising"

    def solve(self, costs: CostMatrices, *args: Any, **kwargs: Any) -> SolverOutput:
        """Raise on 4 tasks, plan as greedy otherwise."""
        if costs.num_tasks == 4:
            raise RuntimeError("boom on 4 tasks")
        return super().solve(costs, *args, **kwargs)


class DyingGreedy(Greedy):
    """``greedy``, except that its process dies (SIGKILL) on every instance of 4 tasks.

    It dies after 1 s, when the quick solves beside it have long finished.
    """

    name: ClassVar[str] = "dying"

    def solve(self, costs: CostMatrices, *args: Any, **kwargs: Any) -> SolverOutput:
        """Kill this process on 4 tasks, plan as greedy otherwise."""
        if costs.num_tasks == 4:
            time.sleep(1.0)
            os.kill(os.getpid(), signal.SIGKILL)
        return super().solve(costs, *args, **kwargs)


def write_instances(folder: Path, sizes: list[int], seed: int = 0) -> list[Path]:
    """Paper-scenario instance files ``i00.json``, ... with the given numbers of tasks."""
    from mrta.generate import paper_scenario
    from mrta.problem import write_instance

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, size in enumerate(sizes):
        path = folder / f"i{k:02d}.json"
        write_instance(paper_scenario(size, seed + k), path)
        paths.append(path)
    return paths


class DistanceOnlyGreedy(Greedy):
    """Greedy registered as a solver that can minimise only the total distance."""

    name: ClassVar[str] = "distance-only"
    objectives: ClassVar[frozenset[str]] = frozenset({"distance"})
