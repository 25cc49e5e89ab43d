"""Random instances: the paper's scenario and the uniform one."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.errors import InputError
from mrta.generate import PAPER_SIZE, PAPER_STARTS, check_seed, paper_scenario, random_scenario
from mrta.maps import as_free_space, default_map


def _points(problem) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.array([p for t in problem.tasks for p in (t.pickup, t.dropoff)])


def test_paper_scenario_has_the_papers_robots_and_area() -> None:
    """Three robots at the paper's starts, every point inside 10 m x 15 m, ids in order."""
    problem = paper_scenario(40, seed=2)
    assert [r.start for r in problem.robots] == [tuple(map(float, s)) for s in PAPER_STARTS]
    pts = _points(problem)
    assert pts.min() >= 0
    assert (pts[:, 0] <= PAPER_SIZE[0]).all() and (pts[:, 1] <= PAPER_SIZE[1]).all()
    assert [t.id for t in problem.tasks] == [f"t{j}" for j in range(40)]
    assert problem.name == "paper-40-s2"


def test_same_seed_same_instance_other_seed_other_tasks() -> None:
    """A seed fixes the instance; another seed moves the tasks."""
    assert paper_scenario(10, 5) == paper_scenario(10, 5)
    assert paper_scenario(10, 5).tasks != paper_scenario(10, 6).tasks
    assert random_scenario(4, 6, 20, 30, 1) == random_scenario(4, 6, 20, 30, 1)


def test_random_scenario_fills_its_area() -> None:
    """Robots and tasks lie in the W x H area; points are rounded to millimetres."""
    problem = random_scenario(5, 50, 20.0, 30.0, 9)
    starts = np.array([r.start for r in problem.robots])
    pts = np.vstack([starts, _points(problem)])
    assert (pts >= 0).all() and (pts[:, 0] <= 20).all() and (pts[:, 1] <= 30).all()
    assert np.allclose(pts, np.round(pts, 3))
    assert problem.num_robots == 5 and problem.name == "random-5x50-20x30-s9"


def test_tasks_on_a_map_lie_in_reachable_free_space() -> None:
    """On the default map every pickup and drop-off is in the inflated free space."""
    grid = default_map()
    problem = paper_scenario(30, seed=4, grid=grid)
    space = as_free_space(grid, None, None)
    assert space.free_mask(_points(problem)).all()
    assert problem.name.endswith("-map")
    assert paper_scenario(30, seed=4, grid=grid) == problem


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: paper_scenario(-1, 0), "number of tasks must be >= 0"),
        (lambda: paper_scenario(3, -2), "seed must be an integer >= 0"),
        (lambda: paper_scenario(3, 0, robot_radius=0.2), "apply only with a map"),
        (lambda: random_scenario(0, 3, 1, 1, 0), "at least 1 robot"),
        (lambda: random_scenario(1, 3, 0, 1, 0), "area must be positive"),
        (lambda: random_scenario(1, 3, float("inf"), 1, 0), "area must be positive"),
    ],
)
def test_bad_arguments_are_one_line_input_errors(call, message: str) -> None:  # type: ignore[no-untyped-def]
    """Counts, seeds and areas are checked with a message naming the problem."""
    with pytest.raises(InputError, match=message):
        call()


def test_check_seed_accepts_numpy_integers_and_rejects_bools() -> None:
    """numpy integers are seeds; True is not, nor are floats."""
    assert check_seed(np.int64(7)) == 7
    for bad in (True, 1.5, "3"):
        with pytest.raises(InputError):
            check_seed(bad)
