"""Pictures of a run: the final PNG and the animated GIF (headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from mrta.errors import InputError
from mrta.sim import SimObstacles, simulate
from mrta.sim.render import animate, plot_final


def test_final_png_and_gif(crossing, tmp_path: Path) -> None:
    """A PNG and a GIF of at most max_frames frames are written."""
    problem, plan = crossing
    result = simulate(problem, plan)
    png, gif = tmp_path / "final.png", tmp_path / "run.gif"
    plot_final(problem, result, png)
    frames = animate(problem, result, gif, max_frames=25)
    with Image.open(png) as im:
        assert im.size[0] > 400 and im.size[1] > 400
    with Image.open(gif) as im:
        assert im.n_frames == frames == 25
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, last)  # the robots moved
    assert gif.stat().st_size < 400_000


def test_pictures_with_a_map(dead_end, tmp_path: Path) -> None:
    """The map is drawn under the paths."""
    problem, plan, obstacles = dead_end
    result = simulate(problem, plan, obstacles=obstacles)
    png = tmp_path / "map.png"
    plot_final(problem, result, png, obstacles=obstacles)
    with Image.open(png) as im:
        rgb = np.asarray(im.convert("RGB"))
    # a good share of the picture is the grey of walls
    grey = (np.abs(rgb[..., 0].astype(int) - rgb[..., 2]) < 8) & (rgb[..., 0] < 200)
    assert grey.mean() > 0.05
    assert isinstance(obstacles, SimObstacles)


def test_animation_needs_two_frames(crossing, tmp_path: Path) -> None:
    """max_frames below 2 is refused."""
    problem, plan = crossing
    with pytest.raises(InputError, match="max_frames"):
        animate(problem, simulate(problem, plan), tmp_path / "x.gif", max_frames=1)
