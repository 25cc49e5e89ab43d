"""Benchmark records: one :class:`BenchRow` per solve, the ``results.csv`` format and its journal.

A sweep appends every finished solve to ``results.csv`` at once
(:class:`ResultsLog`: one ``write`` per line on a file opened for appending,
then ``fsync``), so a sweep killed at any moment keeps every solve that
finished. A solve is identified by :func:`row_key` (instance hash, solver,
objective, seed, parameters); ``--resume`` skips the solves whose key is
already in the file.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from mrta.bench.stats import extra_columns
from mrta.errors import InputError
from mrta.problem import Problem, problem_to_dict


@dataclass(frozen=True)
class BenchRow:
    """One solve of a benchmark: one solver, objective and seed on one instance.

    Attributes
    ----------
    size, run, solver
        Number of tasks, index of the instance in its set (from 0; the run of
        a generated paper instance) and solver name.
    instance, instance_seed, solver_seed
        Instance name, the seed that generated it (``None`` for an instance
        read from a file) and the seed the solver got.
    total_distance_m
        Total distance of the plan in metres (``nan`` if the solve failed).
    travel_time_s, makespan_s
        Summed and largest per-robot travel time at robot speed, in seconds.
    runtime_s
        Solver wall time in seconds (the only column that depends on the
        machine and the executor).
    status
        Solver status (``optimal``, ``feasible``, ``time_limit``, ...) or ``error``.
    num_iterations
        Iterations the solver reported.
    lower_bound
        Proven lower bound on the optimal objective value, if the solver gave one.
    gap_to_opt_pct
        ``100 * (value - optimum) / optimum`` against the proven optimum of
        ``milp`` on the same instance and objective; ``None`` when unknown.
    error
        What went wrong when ``status == "error"`` (one line).
    metric
        What the distances measure: ``euclidean`` (straight lines) or
        ``geodesic`` (shortest paths around a map's obstacles).
    objective
        Name of the objective the solver minimised (``distance``, ``makespan``, ...).
    seed
        The sweep's seed of this solve (``--seeds``): the solver seed for an
        instance file, the base seed of the paper protocol for a generated one.
    instance_hash
        Hash of the instance's robots and tasks (:func:`instance_hash`).
    params
        The solver parameters given (``name=value;...``, sorted; empty: defaults).
    mean_delivery_time_s
        Mean over tasks of the drop-off completion time, in seconds from time 0.
    objective_value
        Value of the objective for this plan.
    gap_to_bound_pct
        ``100 * (value - bound) / bound`` against the best proven lower bound
        of ``milp`` on the same instance and objective (the optimum where it
        proved optimality); ``None`` where ``milp`` did not run.
    extra
        Columns added by an ``evaluate_run`` hook (e.g. ``sim_time_s``).
    """

    size: int
    run: int
    solver: str
    instance: str
    instance_seed: int | None
    solver_seed: int
    total_distance_m: float
    travel_time_s: float
    makespan_s: float
    runtime_s: float
    status: str
    num_iterations: int = 0
    lower_bound: float | None = None
    gap_to_opt_pct: float | None = None
    error: str = ""
    metric: str = "euclidean"
    objective: str = "distance"
    seed: int = 0
    instance_hash: str = ""
    params: str = ""
    mean_delivery_time_s: float = math.nan
    objective_value: float = math.nan
    gap_to_bound_pct: float | None = None
    extra: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if math.isnan(self.objective_value) and self.objective == "distance":
            object.__setattr__(self, "objective_value", self.total_distance_m)


#: Fixed CSV columns, in order; extra columns follow.
CSV_COLUMNS = [f.name for f in fields(BenchRow) if f.name != "extra"]
#: Columns that differ between two runs of the same sweep (machine, load, executor).
RUNTIME_COLUMNS = ("runtime_s",)
#: Columns filled from all rows at the end of a sweep (not part of a solve's own record).
DERIVED_COLUMNS = ("gap_to_opt_pct", "gap_to_bound_pct")
_INT_COLUMNS = {"size", "run", "solver_seed", "num_iterations", "seed"}
_FLOAT_COLUMNS = {
    "total_distance_m",
    "travel_time_s",
    "makespan_s",
    "runtime_s",
    "mean_delivery_time_s",
    "objective_value",
}
_OPTIONAL_COLUMNS = {"lower_bound", "gap_to_opt_pct", "gap_to_bound_pct"}
#: Columns a CSV may lack (written by an older version), with the text they then take.
_DEFAULTED_COLUMNS = {
    "metric": "euclidean",
    "objective": "distance",
    "seed": "0",
    "instance_hash": "",
    "params": "",
    "mean_delivery_time_s": "",
    "objective_value": "",
    "gap_to_bound_pct": "",
}


def instance_hash(problem: Problem) -> str:
    """Hash of the robots and tasks of ``problem`` (not its name): 16 hex digits.

    Examples
    --------
    >>> from mrta.generate import paper_scenario
    >>> instance_hash(paper_scenario(3, 0)) == instance_hash(paper_scenario(3, 0))
    True
    """
    data = problem_to_dict(problem)
    data.pop("name", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def params_text(params: Mapping[str, Any]) -> str:
    """``{"iterations": 7, "ants": 3}`` -> ``"ants=3;iterations=7"`` (the ``params`` column)."""
    return ";".join(f"{k}={params[k]}" for k in sorted(params))


RowKey = tuple[str, str, str, int, str]


def row_key(row: BenchRow) -> RowKey:
    """What identifies a solve for ``--resume``.

    (instance hash, solver, objective, seed, parameters).
    """
    return (row.instance_hash, row.solver, row.objective, row.seed, row.params)


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, str):
        return " ".join(value.splitlines())  # one CSV record per text line
    return str(value)


def _cells(row: BenchRow, extras: Sequence[str]) -> list[str]:
    return [_cell(getattr(row, c)) for c in CSV_COLUMNS] + [
        _cell(row.extra.get(name)) for name in extras
    ]


def _csv_text(rows: Iterable[Sequence[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def _write_atomic(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` at once: a reader (or a crash) sees the old or the new file."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_results_csv(rows: Sequence[BenchRow], path: str | Path) -> None:
    """Write every row to ``path`` at once (floats at full precision; empty = unknown)."""
    extras = extra_columns(rows)
    _write_atomic(
        Path(path), _csv_text([[*CSV_COLUMNS, *extras], *(_cells(r, extras) for r in rows)])
    )


def _parse_row(rec: Mapping[str, str | None], header: Sequence[str]) -> BenchRow:
    kw: dict[str, Any] = {}
    for c in CSV_COLUMNS:
        text = rec.get(c) if c in header else _DEFAULTED_COLUMNS[c]
        if text is None:
            raise ValueError(f"too few values (no {c!r})")
        if c in _INT_COLUMNS:
            kw[c] = int(text)
        elif c in _FLOAT_COLUMNS:
            kw[c] = float(text) if text else math.nan
        elif c in _OPTIONAL_COLUMNS or c == "instance_seed":
            kw[c] = (int(text) if c == "instance_seed" else float(text)) if text else None
        else:
            kw[c] = text
    kw["extra"] = {c: float(v) for c in header if c not in CSV_COLUMNS and (v := rec.get(c))}
    return BenchRow(**kw)


def _read(path: Path, text: str) -> tuple[list[str], list[BenchRow]]:
    reader = csv.DictReader(io.StringIO(text, newline=""))
    header = list(reader.fieldnames or [])
    missing = [c for c in CSV_COLUMNS if c not in header and c not in _DEFAULTED_COLUMNS]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    rows = []
    for rec in reader:
        try:
            rows.append(_parse_row(rec, header))
        except (TypeError, ValueError) as exc:
            raise InputError(f"{path}, line {reader.line_num}: {exc}") from None
    return header, rows


def read_results_csv(path: str | Path) -> list[BenchRow]:
    """Read a ``results.csv`` written by :func:`write_results_csv` or a sweep.

    Raises
    ------
    InputError
        If a column is missing or a value does not parse.
    """
    path = Path(path)
    return _read(path, path.read_text(encoding="utf-8"))[1]


class ResultsLog:
    """``results.csv`` as a journal: every row appended at once, durable before the next.

    Parameters
    ----------
    path
        The CSV file.
    resume
        Keep the rows already in ``path`` (a line cut short by a crash is
        dropped); otherwise start an empty file.
    extras
        Extra columns known in advance (a row with a new one rewrites the
        file with the wider header, atomically).

    Raises
    ------
    InputError
        If ``resume`` and the file is not a results file.
    """

    def __init__(self, path: str | Path, *, resume: bool, extras: Sequence[str] = ()) -> None:
        self.path = Path(path)
        self.rows: list[BenchRow] = []
        self._extras = list(extras)
        if resume and self.path.exists():
            text = self.path.read_text(encoding="utf-8")
            if text and not text.endswith("\n"):  # the last line was being written at a crash
                text = text[: text.rfind("\n") + 1]
            if text:
                header, self.rows = _read(self.path, text)
                self._extras = [c for c in header if c not in CSV_COLUMNS]
                self._extras += [c for c in extras if c not in self._extras]
        self._rewrite()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)

    def _rewrite(self) -> None:
        header = [*CSV_COLUMNS, *self._extras]
        _write_atomic(self.path, _csv_text([header, *(_cells(r, self._extras) for r in self.rows)]))

    def append(self, row: BenchRow) -> None:
        """Add ``row`` to the file now (one ``write`` call, then ``fsync``)."""
        self.rows.append(row)
        new = [name for name in row.extra if name not in self._extras]
        if new:
            os.close(self._fd)
            self._extras += new
            self._rewrite()
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            return
        data = _csv_text([_cells(row, self._extras)]).encode("utf-8")
        written = os.write(self._fd, data)
        while written < len(data):  # a regular file takes it whole; be safe all the same
            written += os.write(self._fd, data[written:])
        os.fsync(self._fd)

    def close(self) -> None:
        """Close the file (the rows stay in it)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> ResultsLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
