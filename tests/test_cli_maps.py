"""The command line with maps: ``--map`` on solve, generate, demo and evaluate (in-process)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_mrta as run

from mrta.costs import euclidean_costs
from mrta.geodesic import geodesic_costs
from mrta.maps import default_map
from mrta.plan import evaluate, read_plan
from mrta.problem import read_instance

DATA = Path(__file__).parent / "data"


def test_generate_on_map_draws_free_tasks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """generate --scenario paper --map default puts every task in free space."""
    inst = tmp_path / "i.json"
    code, out, _ = run(
        [
            "generate",
            "--scenario",
            "paper",
            "--map",
            "default",
            "--tasks",
            "12",
            "--out",
            str(inst),
        ],
        capsys,
    )
    assert code == 0 and "paper-12-s0-map" in out
    p = read_instance(inst)
    space = default_map().inflate()
    assert space.free_mask(np.vstack([p.pickups(), p.dropoffs()])).all()


def test_solve_and_evaluate_on_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """solve --map plans on geodesic costs; evaluate --map prints both scores."""
    inst, plan, png = tmp_path / "i.json", tmp_path / "p.json", tmp_path / "r.png"
    run(["generate", "--map", "default", "--tasks", "8", "--seed", "4", "--out", str(inst)], capsys)
    args = ["solve", str(inst), "--map", "default", "--solver", "greedy"]
    code, out, err = run([*args, "--out", str(plan), "--plot", str(png)], capsys)
    assert code == 0, err
    assert "geodesic" in out and "inflated by 0.105 m" in out
    data = json.loads(plan.read_text())
    assert data["metric"] == "geodesic"
    assert png.stat().st_size > 20_000
    p = read_instance(inst)
    geo = evaluate(p, read_plan(plan), geodesic_costs(p, default_map())).total_distance
    eu = evaluate(p, read_plan(plan), euclidean_costs(p)).total_distance
    assert data["total_distance"] == pytest.approx(geo)
    code, out, _ = run(["evaluate", str(inst), str(plan), "--map", "default"], capsys)
    assert code == 0
    assert f"total distance {geo:.2f} m (geodesic)" in out
    assert f"straight-line (Euclidean) distance {eu:.2f} m" in out
    assert f"adds {geo - eu:.2f} m" in out


def test_solve_map_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bigger --safety-margin shows in the report; a map file path works like 'default'."""
    inst = tmp_path / "i.json"
    run(["generate", "--map", "default", "--tasks", "5", "--out", str(inst)], capsys)
    yaml_path = str(Path(__file__).parents[1] / "src" / "mrta" / "data" / "warehouse.yaml")
    code, out, err = run(
        ["solve", str(inst), "--map", yaml_path, "--solver", "greedy", "--safety-margin", "0.01"],
        capsys,
    )
    assert code == 0, err
    assert "robot radius 0.105 m + margin 0.01 m" in out


def test_demo_on_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """demo --map default solves tasks in the map's free space and draws the map."""
    png = tmp_path / "demo.png"
    code, out, err = run(
        ["demo", "--map", "default", "--tasks", "5", "--solver", "greedy", "--plot", str(png)],
        capsys,
    )
    assert code == 0, err
    assert "free space of map 'default'" in out and "geodesic" in out
    assert png.stat().st_size > 20_000


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["solve", "{good}/paper5.json", "--map", "{bad}/map_origin_yaw_nonzero.yaml"], "yaw"),
        (["solve", "{good}/paper5.json", "--map", "{bad}/nothing_here.yaml"], "cannot read map"),
        (
            ["solve", "{bad}/on_map/task_inside_obstacle.json", "--map", "default"],
            "task 't3': pickup",
        ),
        (["solve", "{good}/paper5.json", "--robot-radius", "0.2"], "need --map"),
        (["generate", "--scenario", "random", "--map", "default"], "--scenario paper only"),
        (["solve", "{good}/paper5.json", "--map", "default", "--robot-radius", "-1"], ">= 0"),
    ],
)
def test_map_errors_are_one_line(
    args: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad maps, bad points and misplaced options exit 2 with one line on stderr."""
    args = [a.format(good=DATA / "good", bad=DATA / "bad") for a in args]
    code, _, err = run(args, capsys)
    assert code == 2
    assert err.startswith("mrta: error:") and fragment in err and err.count("\n") == 1


def test_unreachable_task_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    """A walled-off task is reported by name, without a traceback."""
    code, _, err = run(
        [
            "solve",
            str(DATA / "bad" / "on_map" / "task_no_robot_reaches.json"),
            "--map",
            str(DATA / "good" / "map_two_rooms.yaml"),
        ],
        capsys,
    )
    assert code == 2 and "task 't7': no robot can reach" in err and err.count("\n") == 1
