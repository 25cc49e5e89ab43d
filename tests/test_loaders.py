"""The command line's loaders: one-line errors naming the file, and one rule for plans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mrta.errors import InputError
from mrta.loaders import (
    load_free_space,
    load_grid,
    load_instance,
    load_plan_data,
    load_plan_for,
)
from mrta.maps import DEFAULT_ROBOT_RADIUS, OccupancyGrid
from mrta.plan import Plan
from mrta.problem import Problem

ROUTES = {"r0": ["t0", "t1"], "r1": ["t2", "t3"], "r2": ["t4"]}  # fits paper5


def _plan_file(tmp_path: Path, content: object) -> Path:
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(content))
    return path


def test_unreadable_files_are_named(data_dir: Path, paper5: Problem, tmp_path: Path) -> None:
    """A missing or malformed file: one line naming what it is and its path."""
    missing = tmp_path / "nope.json"
    cases = [
        (lambda: load_instance(missing), f"instance {str(missing)!r}"),
        (lambda: load_plan_for(paper5, missing), f"plan {str(missing)!r}"),
        (lambda: load_grid(str(tmp_path / "nope.yaml")), "nope.yaml"),
    ]
    broken = data_dir / "bad" / "malformed_json.json"
    cases.append((lambda: load_instance(broken), f"instance {str(broken)!r}"))
    for load, words in cases:
        with pytest.raises(InputError) as info:
            load()
        assert words in str(info.value) and "\n" not in str(info.value)


def test_matrices_too_large_are_refused_before_the_tasks_are_checked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With matrices=True the size is checked on the counts first; without, the tasks are."""
    path = tmp_path / "inst.json"
    path.write_text(json.dumps({"robots": [{"id": "r0", "start": [0, 0]}], "tasks": [1, 2, 3]}))
    # S, L: 8 * (1 * 3 + 3) bytes; T: 1.5 * 8 * 3 * 3 bytes; 156 in all, over 100
    monkeypatch.setenv("MRTA_MAX_MEMORY_GB", "1e-7")
    with pytest.raises(InputError, match=r"3 tasks x 1 robots .* 156 bytes"):
        load_instance(path, matrices=True)
    with pytest.raises(InputError, match=r"tasks\[0\]: expected an object"):
        load_instance(path)


def test_a_plan_of_another_instance_is_refused(paper5: Problem, tmp_path: Path) -> None:
    """Even when its ids fit, a plan naming another instance is refused, naming both."""
    path = _plan_file(tmp_path, {"instance": "paper-5-s0", "routes": ROUTES})
    with pytest.raises(InputError) as info:
        load_plan_data(paper5, path)
    message = str(info.value)
    assert f"plan {str(path)!r} was made for instance 'paper-5-s0', not 'paper5'" in message
    assert "'instance' field" in message


@pytest.mark.parametrize("made_for", [{"instance": "paper5"}, {}])
def test_a_plan_of_this_instance_or_of_none_is_loaded(
    paper5: Problem, tmp_path: Path, made_for: dict[str, str]
) -> None:
    """A plan naming the instance, or naming none (by hand), is loaded if it fits."""
    content = {**made_for, "routes": ROUTES, "note": "kept"}
    path = _plan_file(tmp_path, content)
    plan, data = load_plan_data(paper5, path)
    assert plan == Plan({r: tuple(ts) for r, ts in ROUTES.items()})
    assert data == content
    assert load_plan_for(paper5, path) == plan


@pytest.mark.parametrize(
    ("routes", "words"),
    [
        ({**ROUTES, "r9": []}, "unknown robot 'r9'"),
        ({**ROUTES, "r2": ["t4", "t0"]}, "task 't0' is done twice"),
        ({**ROUTES, "r2": []}, "misses task(s) 't4'"),
    ],
)
def test_a_plan_that_does_not_fit_is_refused(
    paper5: Problem, tmp_path: Path, routes: dict[str, list[str]], words: str
) -> None:
    """A plan without an instance name must still fit the instance."""
    with pytest.raises(InputError) as info:
        load_plan_for(paper5, _plan_file(tmp_path, {"routes": routes}))
    assert words in str(info.value)


def test_no_map_means_no_grid_and_no_inflation_options() -> None:
    """Without --map there is no grid; a radius or margin without a map is an error."""
    assert load_grid(None) is None
    assert load_free_space(None, None, None) is None
    for radius, margin in ((0.2, None), (None, 0.0)):
        with pytest.raises(InputError, match="--robot-radius and --safety-margin need --map"):
            load_free_space(None, radius, margin)


def test_the_default_map_inflated_as_asked() -> None:
    """'default' is the warehouse; radius by default the Burger's; more inflation frees less."""
    grid = load_grid("default")
    assert isinstance(grid, OccupancyGrid)
    plain = load_free_space("default", None, None)
    wide = load_free_space("default", 0.3, 0.1)
    assert plain is not None and wide is not None
    assert (plain.robot_radius, plain.safety_margin) == (DEFAULT_ROBOT_RADIUS, 0.0)
    assert (wide.robot_radius, wide.safety_margin) == (0.3, 0.1)
    x0, x1, y0, y1 = grid.bounds
    xs, ys = np.meshgrid(np.linspace(x0, x1, 60), np.linspace(y0, y1, 60))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    free_plain, free_wide = plain.free_mask(pts), wide.free_mask(pts)
    assert not (free_wide & ~free_plain).any()
    assert free_wide.sum() < free_plain.sum()
