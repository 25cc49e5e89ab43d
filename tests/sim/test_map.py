"""Simulation on a ROS map: routes around walls, real-body contacts, and the CLI --map."""

from __future__ import annotations

import itertools
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from mrta.cli import main
from mrta.errors import InputError, MrtaWarning
from mrta.generate import paper_scenario
from mrta.geodesic import geodesic_costs
from mrta.maps import OccupancyGrid, as_free_space, default_map
from mrta.plan import Plan
from mrta.problem import Problem, Robot, Task
from mrta.result import solve
from mrta.sim import SimConfig, SimObstacles, simulate
from mrta.sim.engine import map_waypoints, obstacles_from_grid
from mrta.sim.world import cell_rectangles


@pytest.fixture(scope="module")
def warehouse() -> OccupancyGrid:
    """The embedded warehouse map."""
    return default_map()


def _clearance(obstacles: SimObstacles, x: float, y: float) -> float:
    """Distance (m) from ``(x, y)`` to the nearest wall face, by bisection."""
    lo, hi = 0.0, 1.0
    for _ in range(25):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if obstacles.is_free(x, y, mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("seed", [0, 3])
def test_no_collisions_on_the_default_map(warehouse: OccupancyGrid, seed: int) -> None:
    """A geodesic plan on the warehouse map is driven around the racks without contact.

    Tasks keep a 5 cm safety margin (the map's inflation is measured between
    cell centres, so without it a stop can sit within a robot radius of a wall face).
    """
    problem = paper_scenario(6, seed, warehouse, safety_margin=0.05)
    costs = geodesic_costs(problem, as_free_space(warehouse, None, None))
    plan = solve(problem, "greedy", seed=seed, costs=costs).plan
    result = simulate(problem, plan, grid=warehouse)
    assert result.collisions == 0 and result.all_done
    geodesic = costs.total_cost(plan.to_indices(problem))
    assert result.planned_distance >= geodesic - 1e-6  # the route keeps a margin: not shorter
    for robot in problem.robots:
        s = result.robots[robot.id]
        assert s.completion_time >= s.planned_distance / robot.speed
        assert s.distance >= s.planned_distance - 2 * 0.05 * 2 * s.num_tasks - 1e-9
    assert result.map_name is None and result.obstacles is not None


def test_routes_keep_the_margin_away_from_stops(warehouse: OccupancyGrid) -> None:
    """Away from the stops, the simulator's routes stay radius + margin from wall faces."""
    problem = paper_scenario(6, 1, warehouse, safety_margin=0.05)
    costs = geodesic_costs(problem, as_free_space(warehouse, None, None))
    plan = solve(problem, "greedy", seed=1, costs=costs).plan
    cfg = SimConfig()
    wps = map_waypoints(problem, plan, warehouse, cfg)
    walls = obstacles_from_grid(warehouse)
    worst = 1.0
    for pts in wps.values():
        for a, b in itertools.pairwise(pts):
            for f in np.linspace(0.1, 0.9, 9):
                x, y = a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f
                worst = min(worst, _clearance(walls, x, y))
    # cells of 5 cm: centre-based inflation by r + margin leaves r + margin - half a cell
    assert worst >= cfg.radius + cfg.path_margin - warehouse.resolution / 2 - 1e-6


def test_stop_closer_than_a_radius_to_a_wall_warns() -> None:
    """A stop whose robot would overlap a wall is announced before the run."""
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 20:] = True  # wall face at x = 1.0
    grid = OccupancyGrid.from_blocked(occ, 0.05)
    problem = Problem((Robot("r0", (0.3, 1.0)),), (Task("a", (0.91, 1.0), (0.3, 0.5)),))
    with pytest.warns(MrtaWarning, match="closer to a wall than the robot radius"):
        simulate(problem, Plan({"r0": ["a"]}), obstacles=obstacles_from_grid(grid))


def test_grid_and_obstacles_are_exclusive(warehouse: OccupancyGrid) -> None:
    """Giving a map and an obstacle grid at once is refused."""
    problem = paper_scenario(1, 0, warehouse, safety_margin=0.05)
    plan = Plan({"r0": ["t0"]})
    with pytest.raises(InputError, match="not both"):
        simulate(problem, plan, grid=warehouse, obstacles=obstacles_from_grid(warehouse))


def test_cell_rectangles_cover_the_walls_exactly(warehouse: OccupancyGrid) -> None:
    """The rectangles handed to ir-sim cover every blocked cell once and nothing else."""
    rects = cell_rectangles(warehouse.blocked)
    cover = np.zeros(warehouse.blocked.shape, dtype=int)
    for r0, r1, c0, c1 in rects:
        cover[r0:r1, c0:c1] += 1
    assert np.array_equal(cover, warehouse.blocked.astype(int))
    assert len(rects) < 100


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run ``mrta args``; return exit code, stdout, stderr."""
    try:
        code = main(args)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_simulate_and_export_with_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """generate/solve/simulate/export with --map default work end to end."""
    inst, plan, sim = tmp_path / "i.json", tmp_path / "p.json", tmp_path / "s.json"
    code, _, err = run(
        ["generate", "--tasks", "3", "--seed", "2", "--map", "default", "--safety-margin", "0.05",
         "--out", str(inst)],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    code, _, err = run(
        ["solve", str(inst), "--map", "default", "--solver", "greedy", "--out", str(plan)], capsys
    )
    assert code == 0, err
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, out, err = run(
            ["simulate", str(inst), str(plan), "--map", "default", "--out", str(sim),
             "--png", str(tmp_path / "f.png")],
            capsys,
        )  # fmt: skip
    assert code == 0, err
    assert "walls" in out
    data = json.loads(sim.read_text())
    assert data["map"] == "default" and data["collisions"] == 0
    code, _, err = run(
        ["export", "nav2", str(inst), str(plan), "--map", "default", "--with-via", "--out",
         str(tmp_path / "n")],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    code, _, err = run(
        [
            "export",
            "rosbag",
            str(inst),
            str(plan),
            "--map",
            "default",
            "--out",
            str(tmp_path / "b"),
        ],
        capsys,
    )
    assert code == 0, err


def test_cli_simulate_with_missing_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A --map that does not exist is a one-line error."""
    inst = tmp_path / "i.json"
    run(["generate", "--tasks", "2", "--out", str(inst)], capsys)
    plan = tmp_path / "p.json"
    run(["solve", str(inst), "--solver", "greedy", "--out", str(plan)], capsys)
    code, _, err = run(
        ["simulate", str(inst), str(plan), "--map", str(tmp_path / "nope.yaml")], capsys
    )
    assert code == 2 and err.startswith("mrta: error:") and "nope.yaml" in err
