"""Settings of a benchmark sweep, validated: which instances, solvers, objectives and seeds.

A sweep is the cross product of its instances, solvers, objectives and seeds.
Instances come from *sources* (:func:`parse_source`):

- an instance JSON file, or a folder (every ``*.json`` in it, by name);
- ``paper:SIZES[xRUNS]``, e.g. ``paper:5,10,20x10``: the paper's scenario,
  ``RUNS`` instances (default 10) per number of tasks, generated per seed.

For an instance file every seed of ``--seeds`` is a solver seed. For the
paper's scenario a seed is the *base seed* of the paper's protocol: the
instance of (size, run) and its solver seed both derive from it
(:func:`instance_seed`, :func:`solver_seed`), exactly as ``mrta bench paper
--seed S``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrta.bench.defaults import PAPER_RUNS, PAPER_SIZES, default_solvers
from mrta.errors import InputError
from mrta.objectives import parse_objective
from mrta.solvers import SOLVERS, Budget, make_params


def _derive_seed(seed: int, size: int, run: int, stream: int) -> int:
    state = np.random.SeedSequence([seed, size, run, stream]).generate_state(1, np.uint32)
    return int(state[0])


def instance_seed(seed: int, size: int, run: int) -> int:
    """Seed of the instance of ``run`` at ``size`` tasks, from the base ``seed``.

    Examples
    --------
    >>> instance_seed(0, 5, 0) == instance_seed(0, 5, 0) != instance_seed(0, 5, 1)
    True
    """
    return _derive_seed(seed, size, run, 0)


def solver_seed(seed: int, size: int, run: int) -> int:
    """Seed given to every solver on the instance of ``run`` at ``size`` tasks."""
    return _derive_seed(seed, size, run, 1)


@dataclass(frozen=True)
class PaperSource:
    """``paper:SIZESxRUNS``: ``runs`` paper-scenario instances per number of tasks."""

    sizes: tuple[int, ...] = PAPER_SIZES
    runs: int = PAPER_RUNS

    def __post_init__(self) -> None:
        object.__setattr__(self, "sizes", tuple(self.sizes))
        if not self.sizes:
            raise InputError("need at least one size")
        for size in self.sizes:
            if isinstance(size, bool) or not isinstance(size, int) or size < 1:
                raise InputError(f"sizes must be integers >= 1, got {size!r}")
        if len(set(self.sizes)) != len(self.sizes):
            raise InputError(f"sizes repeat: {','.join(map(str, self.sizes))}")
        _check_int("runs", self.runs, 1)

    def __str__(self) -> str:
        return f"paper:{','.join(map(str, self.sizes))}x{self.runs}"


#: Where instances come from: the paper's generator or instance JSON files.
Source = PaperSource | Path

_PAPER = re.compile(r"paper:(?P<sizes>[^x]*)(?:x(?P<runs>.*))?")


def parse_source(text: str) -> Source:
    """``"paper:5,10x4"`` -> :class:`PaperSource`; a file or folder path -> :class:`Path`.

    Raises
    ------
    InputError
        For a malformed ``paper:`` spec or a path that does not exist.

    Examples
    --------
    >>> parse_source("paper:5,10x4")
    PaperSource(sizes=(5, 10), runs=4)
    """
    match = _PAPER.fullmatch(text)
    if text.startswith("paper:"):
        if match is None:
            raise InputError(f"expected paper:SIZES or paper:SIZESxRUNS, got {text!r}")
        try:
            sizes = tuple(int(s) for s in match["sizes"].split(","))
            runs = PAPER_RUNS if match["runs"] is None else int(match["runs"])
        except ValueError:
            raise InputError(
                f"expected paper:SIZES or paper:SIZESxRUNS with integers, e.g. "
                f"paper:5,10,20x10, got {text!r}"
            ) from None
        return PaperSource(sizes, runs)
    path = Path(text)
    if not path.exists():
        raise InputError(f"instance file or folder {text!r} does not exist")
    return path


def instance_files(source: Path) -> list[Path]:
    """The instance files of a path: itself, or every ``*.json`` of a folder by name.

    Raises
    ------
    InputError
        For a folder without ``*.json`` files.
    """
    if not source.is_dir():
        return [source]
    files = sorted(p for p in source.glob("*.json") if p.is_file())
    if not files:
        raise InputError(f"folder {str(source)!r} holds no instance files (*.json)")
    return files


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"0-4"`` -> ``(0, 1, 2, 3, 4)``; ``"1,5,7-8"`` -> ``(1, 5, 7, 8)``.

    Raises
    ------
    InputError
        For anything but non-negative integers and ranges, or a repeated seed.

    Examples
    --------
    >>> parse_seeds("0-2,7")
    (0, 1, 2, 7)
    """
    seeds: list[int] = []
    for part in text.split(","):
        low, dash, high = part.strip().partition("-")
        try:
            a = int(low)
            b = int(high) if dash else a
        except ValueError:
            raise InputError(
                f"seeds must be integers >= 0 or ranges like 0-4, got {text!r}"
            ) from None
        if a < 0 or b < a:
            raise InputError(f"seeds must be integers >= 0 or ranges A-B with A <= B, got {text!r}")
        seeds.extend(range(a, b + 1))
    if len(set(seeds)) != len(seeds):
        raise InputError(f"seeds repeat in {text!r}")
    return tuple(seeds)


def objective_name(spec: str) -> str:
    """The canonical name of an objective (``"distance=2,makespan=0"`` -> ``"distance"``).

    Raises
    ------
    InputError
        For an unknown objective or bad weights.
    """
    return parse_objective(spec).name


def supports(solver: str, objective: str) -> bool:
    """Whether the registered ``solver`` can minimise ``objective``."""
    components = parse_objective(objective).components
    return components <= getattr(SOLVERS[solver], "objectives", frozenset({"distance"}))


@dataclass(frozen=True)
class BenchConfig:
    """Validated settings of one sweep (see :func:`mrta.bench.run_sweep`).

    ``sources`` name the instances (:func:`parse_source`); every one of them
    is solved by every solver, for every objective and seed. ``map_spec`` names
    the map (a ROS map YAML path or ``"default"``) and ``robot_radius`` /
    ``safety_margin`` its inflation (``None``: 0.105 m and 0 m); ``simulate``
    drives every plan in the simulator, ``dwell`` seconds at every pickup and
    drop-off. ``workers`` local processes run the solves, or the Dask cluster
    at ``dask`` (an address, or ``"local"`` for a ``LocalCluster`` of
    ``workers`` processes).
    """

    sources: tuple[Source, ...] = field(default_factory=lambda: (PaperSource(),))
    solvers: tuple[str, ...] = ()
    objectives: tuple[str, ...] = ("distance",)
    seeds: tuple[int, ...] = (0,)
    workers: int = 1
    dask: str | None = None
    time_limit: float | None = None
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    map_spec: str | None = None
    robot_radius: float | None = None
    safety_margin: float | None = None
    simulate: bool = False
    dwell: float = 0.0

    def __post_init__(self) -> None:
        sources = tuple(parse_source(s) if isinstance(s, str) else s for s in self.sources)
        object.__setattr__(self, "sources", sources)
        object.__setattr__(self, "solvers", tuple(self.solvers or default_solvers()))
        if not isinstance(self.objectives, (list, tuple)):
            raise InputError(f"objectives must be a list of names, got {self.objectives!r}")
        object.__setattr__(self, "objectives", tuple(objective_name(o) for o in self.objectives))
        object.__setattr__(self, "seeds", tuple(self.seeds))
        object.__setattr__(self, "params", {s: dict(p) for s, p in self.params.items()})
        if not sources:
            raise InputError("no instances given")
        for src in sources:
            if not isinstance(src, (PaperSource, Path)):
                raise InputError(f"instances must be paths or paper:SIZESxRUNS, got {src!r}")
        _check_int("workers", self.workers, 1)
        if not self.seeds:
            raise InputError("need at least one seed")
        for seed in self.seeds:
            _check_int("seed", seed, 0)
        if len(set(self.seeds)) != len(self.seeds):
            raise InputError(f"seeds repeat: {','.join(map(str, self.seeds))}")
        if self.dask is not None and (not isinstance(self.dask, str) or not self.dask):
            raise InputError(f"dask must be a scheduler address or 'local', got {self.dask!r}")
        _check_names("solver", self.solvers, SOLVERS)
        if not self.objectives:
            raise InputError("need at least one objective")
        if len(set(self.objectives)) != len(self.objectives):
            raise InputError(f"objectives repeat: {','.join(self.objectives)}")
        if self.time_limit is not None:
            Budget(self.time_limit)  # raises InputError unless positive and finite
        for name, prm in self.params.items():
            if name not in self.solvers:
                raise InputError(
                    f"parameters given for solver {name!r}, which is not benchmarked "
                    f"(solvers: {', '.join(self.solvers)})"
                )
            try:
                make_params(SOLVERS[name].Params, prm)
            except InputError as exc:
                raise InputError(f"solver {name!r}: {exc}") from None
        if self.map_spec is not None:
            if not isinstance(self.map_spec, str) or not self.map_spec:
                raise InputError(f"map must be a map file path or 'default', got {self.map_spec!r}")
        elif self.robot_radius is not None or self.safety_margin is not None:
            raise InputError("--robot-radius and --safety-margin need --map")
        for name in ("robot_radius", "safety_margin", "dwell"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _check_length(name.replace("_", " "), value))
        if not isinstance(self.simulate, bool):
            raise InputError(f"simulate must be True or False, got {self.simulate!r}")
        if self.dwell and not self.simulate:
            raise InputError("--dwell applies only with simulation (--simulate)")

    @property
    def metric(self) -> str:
        """What the distances measure: ``geodesic`` on a map, else ``euclidean``."""
        return "euclidean" if self.map_spec is None else "geodesic"

    def unsupported(self) -> list[tuple[str, str]]:
        """The (solver, objective) pairs left out: the solver cannot minimise the objective."""
        return [(s, o) for s in self.solvers for o in self.objectives if not supports(s, o)]

    def settings(self) -> dict[str, Any]:
        """What the rows of a sweep depend on beyond their key (checked by ``--resume``)."""
        return {
            "map": self.map_spec,
            "robot_radius": self.robot_radius,
            "safety_margin": self.safety_margin,
            "simulate": self.simulate,
            "dwell": self.dwell,
            "time_limit": self.time_limit,
        }

    def executor(self) -> str:
        """The executor in words, for the summary."""
        if self.dask is None:
            return f"{self.workers} local worker process(es)"
        if self.dask == "local":
            return f"a Dask LocalCluster of {self.workers} worker process(es)"
        return f"the Dask cluster at {self.dask}"


def _check_names(what: str, names: Sequence[str], known: Mapping[str, Any]) -> None:
    if not names:
        raise InputError(f"no {what} given and none of the default {what}s is registered")
    for name in names:
        if name not in known:
            raise InputError(f"unknown {what} {name!r}; choose from {', '.join(known)}")
    if len(set(names)) != len(names):
        raise InputError(f"{what}s repeat: {','.join(names)}")


def _check_length(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise InputError(f"{name} must be >= 0 and finite, got {value!r}")
    return v


def _check_int(name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
