"""``mrta bench paper`` on a map (geodesic costs) and with simulation in the fleet simulator."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from helpers import fmt_mean_std, read_csv, run_cli, table_cells
from PIL import Image

import mrta.bench.simulation as bench_sim
import mrta.geodesic
from mrta.bench import read_results_csv, run_paper_bench
from mrta.bench.simulation import SIM_COLUMNS, SimTotals, sim_totals
from mrta.generate import paper_scenario
from mrta.maps import OccupancyGrid, as_free_space, default_map
from mrta.plan import Plan
from mrta.problem import Problem
from mrta.result import solve

#: Two solvers keep the simulated runs few (each plan is driven, about 1 s).
SOLVERS = "aco-paper,milp"


def tiny(out: Path, *extra: str) -> list[str]:
    """The tiny setting: sizes 3, runs 2, one worker."""
    return [
        "bench", "paper", "--sizes", "3", "--runs", "2", "--solvers", SOLVERS,
        "--workers", "1", "--out", str(out), *extra,
    ]  # fmt: skip


@pytest.mark.slow
def test_map_bench_simulates_and_the_table_matches_the_csv(tmp_path: Path, capsys: Any) -> None:
    """--map default: geodesic rows with sim columns, a sim box plot, and table == CSV."""
    out = tmp_path / "bench"
    assert run_cli(tiny(out, "--map", "default")) == 0
    printed = capsys.readouterr()
    rows = read_csv(out / "results.csv")
    assert len(rows) == 2 * 2
    for r in rows:
        assert r["metric"] == "geodesic" and r["instance"].endswith("-map")
        assert set(SIM_COLUMNS) <= set(r)
        assert r["sim_collisions"] == "0.0" and r["sim_stuck"] == "0.0"
        # driving (turning, slowing at stops) takes at least the planned travel time
        assert float(r["sim_time_s"]) >= float(r["travel_time_s"]) - 1e-6
        assert float(r["sim_makespan_s"]) <= float(r["sim_time_s"]) + 1e-9
    for png in ("distance_boxplot_3_tasks.png", "sim_time_boxplot_3_tasks.png"):
        with Image.open(out / png) as img:
            assert img.format == "PNG" and img.size[0] > 100
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "--map default --simulate --dwell 0" in summary
    assert "Distances are geodesic" in summary and "Distances are geodesic" in printed.out
    assert "0 collisions, 0 robots stuck" in summary and "0 collisions" in printed.out
    assert "solve + simulate" in printed.err  # the progress bar counts the simulations
    for text in (printed.out, summary):
        cells = table_cells(text)
        assert set(cells) == {("3", "aco-paper"), ("3", "milp")}
        assert "sim_waiting_s" not in next(iter(cells.values()))  # summed below instead
        for (size, solver), cell in cells.items():
            mine = [r for r in rows if r["size"] == size and r["solver"] == solver]
            distances = [float(r["total_distance_m"]) for r in mine]
            assert cell["Distance (m)"] == fmt_mean_std(distances)
            assert cell["Sim time (s)"] == fmt_mean_std([float(r["sim_time_s"]) for r in mine])
            assert cell["Sim makespan (s)"] == fmt_mean_std(
                [float(r["sim_makespan_s"]) for r in mine]
            )


def test_map_instances_lie_in_free_space_and_solvers_plan_on_geodesic_costs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Tasks come from the map's free space; costs are computed once per instance, geodesic."""
    calls: list[str] = []
    real = mrta.geodesic.geodesic_costs

    def counting(problem: Problem, grid: Any, **kw: Any) -> Any:
        calls.append(problem.name)
        return real(problem, grid, **kw)

    monkeypatch.setattr(mrta.geodesic, "geodesic_costs", counting)
    res = run_paper_bench(
        sizes=[3], runs=2, solvers=["aco-paper", "milp"], map_spec="default", simulate=False
    )
    assert len(calls) == 2 and len(set(calls)) == 2  # one per instance, shared by both solvers
    space = as_free_space(default_map())
    for r in res.rows:
        assert r.metric == "geodesic" and not r.extra
        problem = paper_scenario(3, r.instance_seed, space)
        assert problem.name == r.instance
        for t in problem.tasks:
            assert space.is_free(*t.pickup) and space.is_free(*t.dropoff)
        if r.solver == "milp":
            optimum = solve(problem, "milp", costs=real(problem, space)).cost
            assert r.total_distance_m == pytest.approx(optimum)
            assert r.total_distance_m > solve(problem, "milp").cost  # Euclidean is shorter here


def test_no_simulate_on_a_map_skips_the_simulation(tmp_path: Path, capsys: Any) -> None:
    """--no-simulate with a map: geodesic distances, no sim columns, no sim box plot."""
    assert run_cli(tiny(tmp_path, "--map", "default", "--no-simulate")) == 0
    printed = capsys.readouterr().out
    rows = read_csv(tmp_path / "results.csv")
    assert {r["metric"] for r in rows} == {"geodesic"}
    assert not any(name in rows[0] for name in SIM_COLUMNS)
    assert not list(tmp_path.glob("sim_time_boxplot_*.png"))
    assert "Sim time (s)" not in printed and "Simulation:" not in printed
    assert "--no-simulate" in (tmp_path / "summary.md").read_text(encoding="utf-8")


def test_simulate_without_a_map_drives_straight_lines(tmp_path: Path) -> None:
    """--simulate without a map: Euclidean rows, sim columns, a sim box plot; dwell counts."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert run_cli(tiny(a, "--solvers", "milp", "--simulate")) == 0
    assert run_cli(tiny(b, "--solvers", "milp", "--simulate", "--dwell", "2")) == 0
    plain, dwell = read_csv(a / "results.csv"), read_csv(b / "results.csv")
    assert (a / "sim_time_boxplot_3_tasks.png").is_file()
    for r, d in zip(plain, dwell, strict=True):
        assert r["metric"] == "euclidean" and not r["instance"].endswith("-map")
        assert float(r["sim_time_s"]) >= float(r["travel_time_s"]) - 1e-6
        assert float(r["sim_collisions"]) == 0 and float(r["sim_stuck"]) == 0
        assert r["total_distance_m"] == d["total_distance_m"]  # same plan
        # each of the 3 tasks has 2 stops of 2 s on some robot's route: at least 12 s in all
        assert float(d["sim_time_s"]) >= float(r["sim_time_s"]) + 12.0 - 1.0
    # default (no map) bench: no simulation
    c = tmp_path / "c"
    assert run_cli(tiny(c, "--solvers", "milp")) == 0
    assert "sim_time_s" not in read_csv(c / "results.csv")[0]


def test_results_csv_round_trip_with_sim_columns(tmp_path: Path) -> None:
    """read_results_csv gives back metric and sim columns; an older CSV without metric reads."""
    res = run_paper_bench(sizes=[3], runs=2, solvers=["milp"], simulate=True, out_dir=tmp_path)
    assert read_results_csv(tmp_path / "results.csv") == res.rows
    assert res.sim is not None and res.sim.num_runs == 2 and res.sim.is_clean
    old = tmp_path / "old.csv"
    lines = (tmp_path / "results.csv").read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    k = header.index("metric")
    old.write_text(
        "\n".join(",".join(c for j, c in enumerate(ln.split(",")) if j != k) for ln in lines),
        encoding="utf-8",
    )
    assert [r.metric for r in read_results_csv(old)] == ["euclidean", "euclidean"]


def colliding_run(
    problem: Problem, plan: Plan, grid: Any = None, *, config: Any = None
) -> dict[str, float]:
    """A stand-in simulation in which every run touches a wall once and one robot is stuck."""
    return {
        "sim_time_s": 100.0,
        "sim_makespan_s": 50.0,
        "sim_waiting_s": 0.0,
        "sim_collisions": 1.0,
        "sim_stuck": 1.0,
        "sim_warnings": 0.0,
    }


def test_a_collision_is_reported_loudly_with_exit_code_1(
    tmp_path: Path, capsys: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Collisions or stuck robots: a WARNING in the output and summary, and exit code 1."""
    monkeypatch.setattr(bench_sim, "simulate_run", colliding_run)
    assert run_cli(tiny(tmp_path, "--solvers", "milp", "--simulate")) == 1
    printed = capsys.readouterr()
    assert "WARNING: the simulation is not clean: 2 collision(s) and 2 robot(s) stuck" in (
        printed.out
    )
    assert "3 tasks, run 0, milp: 1 collision(s), 1 robot(s) stuck" in printed.out
    assert "mrta: warning: the simulation is not clean" in printed.err
    assert "WARNING" in (tmp_path / "summary.md").read_text(encoding="utf-8")


def test_sim_totals_add_up_the_runs() -> None:
    """sim_totals sums collisions, stuck robots and waiting; None when nothing was simulated."""
    res = run_paper_bench(sizes=[3], runs=1, solvers=["milp"])
    assert sim_totals(res.rows) is None and res.sim is None
    totals = SimTotals(4, 0, 0, 1, 2.5, ())
    assert totals.is_clean and "WARNING" not in totals.describe()
    assert not SimTotals(4, 0, 1, 0, 0.0, ("x",)).is_clean


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--robot-radius", "0.2"], "--robot-radius and --safety-margin need --map"),
        (["--safety-margin", "0.1"], "--robot-radius and --safety-margin need --map"),
        (["--dwell", "2"], "--dwell applies only with simulation"),
        (["--map", "default", "--no-simulate", "--dwell", "1"], "--dwell applies only with"),
        (["--dwell", "-1"], "must be a number >= 0"),
        (["--map", "default", "--robot-radius", "x"], "'x' is not a number"),
        (["--map", "missing.yaml"], "missing.yaml"),
        (["--map", "default", "--safety-margin", "3"], "robot 'r0': start (0, 0) lies in"),
    ],
)
def test_bad_map_and_simulation_options_exit_2(
    tmp_path: Path, capsys: Any, options: list[str], message: str
) -> None:
    """Bad --map / --simulate options: exit 2, one 'mrta: error:' line, nothing written."""
    argv = ["bench", "paper", "--solvers", "milp", "--workers", "1", "--out", str(tmp_path / "o")]
    assert run_cli([*argv, *options]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mrta: error:")
    assert message in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_two_workers_simulate_the_same_runs_as_one() -> None:
    """With two workers, preparation and simulation run in them and give the same rows as one."""
    kw: dict[str, Any] = {"sizes": [2], "runs": 2, "solvers": ["milp"], "map_spec": "default"}
    one = run_paper_bench(workers=1, **kw)
    two = run_paper_bench(workers=2, **kw)
    assert [r.extra for r in one.rows] == [r.extra for r in two.rows]
    assert [r.total_distance_m for r in one.rows] == [r.total_distance_m for r in two.rows]
    assert all(math.isfinite(r.extra["sim_time_s"]) for r in two.rows)


def test_the_simulator_gets_the_map_itself_and_the_robot_radius(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The sim routes on the raw map (its own inflation), with --robot-radius as body radius."""
    seen: list[tuple[Any, Any]] = []

    def recording(problem: Problem, plan: Plan, grid: Any = None, *, config: Any = None) -> Any:
        seen.append((grid, config))
        return colliding_run(problem, plan) | {"sim_collisions": 0.0, "sim_stuck": 0.0}

    monkeypatch.setattr(bench_sim, "simulate_run", recording)
    res = run_paper_bench(
        sizes=[2], runs=1, solvers=["milp"], map_spec="default", robot_radius=0.12,
        safety_margin=0.05, dwell=1.5,
    )  # fmt: skip
    assert res.sim is not None and res.sim.is_clean
    ((grid, config),) = seen
    assert isinstance(grid, OccupancyGrid)
    assert (config.radius, config.dwell_pickup, config.dwell_dropoff) == (0.12, 1.5, 1.5)
    assert "inflated by 0.17 m" in res.metric_line()
