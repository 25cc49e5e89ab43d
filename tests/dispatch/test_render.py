"""The GIF of a dispatch run: frame count, size, motion, the map under it."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from mrta.dispatch import Dispatcher, KinematicFleet
from mrta.dispatch.render import animate_run
from mrta.dispatch.run import RunResult, run_dispatch
from mrta.dispatch.scenario import DynamicInstance
from mrta.errors import InputError
from mrta.maps import OccupancyGrid
from mrta.problem import Problem, Robot, Task


@pytest.fixture(scope="module")
def one_task() -> tuple[Problem, RunResult]:
    """One robot driving one task in 9 s, a snapshot every second."""
    problem = Problem((Robot("r0", (0, 0), speed=1.0),), (Task("t0", (3, 4), (3, 0)),), "one")
    d = Dispatcher(problem.robots, policy="insertion")
    run = run_dispatch(DynamicInstance(problem, ()), d, KinematicFleet(d), snapshot_every=1.0)
    return problem, run


def _frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")).copy())
        return out


@pytest.mark.parametrize("max_frames", [4, 1000])
def test_gif_has_the_frames_and_size_asked_for(
    one_task: tuple[Problem, RunResult], max_frames: int, tmp_path: Path
) -> None:
    """At most max_frames frames of figsize (5, 6.8) x dpi pixels, 1/fps s each.

    All snapshots fit in 1000 frames; two equal ones in a row (the last
    periodic one and the final one, both at 9 s) make one frame.
    """
    problem, run = one_task
    snaps = run.snapshots
    assert [s.time for s in snaps] == [*range(10), 9.0]
    distinct = 1 + sum(a != b for a, b in itertools.pairwise(snaps))
    gif = tmp_path / "run.gif"
    n = animate_run(problem, run, gif, max_frames=max_frames, fps=5, dpi=30)
    assert n == min(max_frames, distinct)
    with Image.open(gif) as im:
        assert (im.n_frames, im.size) == (n, (150, 204))
        assert im.info["duration"] == 200


def test_robot_moves_between_frames(one_task: tuple[Problem, RunResult], tmp_path: Path) -> None:
    """The first frame (robot at its start, task waiting) and the last differ."""
    problem, run = one_task
    gif = tmp_path / "run.gif"
    animate_run(problem, run, gif, max_frames=3, dpi=30)
    first, *_, last = _frames(gif)
    assert (first != last).any(axis=2).mean() > 0.001


def test_map_is_drawn_under_the_run(one_task: tuple[Problem, RunResult], tmp_path: Path) -> None:
    """With a map, its walls (grey) fill a good share of each frame."""
    problem, run = one_task
    blocked = np.zeros((100, 100), bool)
    blocked[:, :50] = True  # the left half of a 5 m x 5 m map is wall
    space = OccupancyGrid.from_blocked(blocked, 0.05).inflate()

    def grey_share(grid: object) -> float:
        gif = tmp_path / "run.gif"
        animate_run(problem, run, gif, grid=grid, max_frames=2, dpi=30)  # type: ignore[arg-type]
        rgb = _frames(gif)[0].astype(int)
        grey = (np.ptp(rgb, axis=2) < 12) & (rgb[..., 0] < 200) & (rgb[..., 0] > 40)
        return float(grey.mean())

    assert grey_share(space) > grey_share(None) + 0.15


def test_a_run_without_snapshots_is_refused(
    one_task: tuple[Problem, RunResult], tmp_path: Path
) -> None:
    """Only a run recorded with snapshot_every can be animated; nothing is written."""
    problem, _ = one_task
    d = Dispatcher(problem.robots, policy="insertion")
    run = run_dispatch(DynamicInstance(problem, ()), d, KinematicFleet(d))
    with pytest.raises(InputError, match="no snapshots"):
        animate_run(problem, run, tmp_path / "run.gif")
    assert not list(tmp_path.iterdir())
