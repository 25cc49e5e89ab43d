"""Occupancy grids: map_server YAML/image conventions, round trips, inflation, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from mrta.errors import InputError, MrtaWarning
from mrta.generate import PAPER_STARTS, paper_scenario
from mrta.maps import (
    DEFAULT_MAP_PATH,
    OCCUPIED,
    UNKNOWN,
    OccupancyGrid,
    default_map,
    inflate,
    load_map,
    read_map,
    write_map,
)

DATA = Path(__file__).parent / "data"


def write_yaml(path: Path, image: str, **fields: object) -> Path:
    """A map YAML with map_server's required fields, overridden by ``fields``."""
    doc = {
        "image": image,
        "resolution": 0.5,
        "origin": "[2.0, -1.0, 0.0]",
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    doc.update(fields)
    path.write_text("".join(f"{k}: {v}\n" for k, v in doc.items()))
    return path


def pixel_map(tmp_path: Path, pixels: np.ndarray, **fields: object) -> Path:
    """Save ``pixels`` (image order; grey, RGB or RGBA by shape) and a YAML beside it."""
    suffix = "pgm" if pixels.ndim == 2 else "png"
    Image.fromarray(pixels.astype(np.uint8)).save(tmp_path / f"m.{suffix}")
    return write_yaml(tmp_path / "m.yaml", f"m.{suffix}", **fields)


def test_pixel_lands_at_known_world_coordinate(tmp_path: Path) -> None:
    """A black pixel at image row 1, column 7 is the cell centred at (5.75, 1.25)."""
    img = np.full((6, 10), 254)
    img[1, 7] = 0  # second row from the TOP of the image
    grid = read_map(pixel_map(tmp_path, img))
    assert (grid.width, grid.height) == (10, 6)
    # Origin (2, -1) is the lower-left corner; 0.5 m cells; row 1 from the top = row 4.
    assert grid.bounds == (2.0, 7.0, -1.0, 2.0)
    assert np.argwhere(grid.occupied).tolist() == [[4, 7]]
    assert grid.cell_of(5.75, 1.25) == (4, 7)
    assert grid.cell_centre(4, 7) == (5.75, 1.25)
    space = grid.inflate(0.0)
    assert not space.is_free(5.75, 1.25)
    assert space.is_free(5.75, 0.75) and space.is_free(5.25, 1.25)


def test_lower_left_pixel_is_at_origin(tmp_path: Path) -> None:
    """The bottom-left image pixel covers the square starting at the origin."""
    img = np.full((4, 5), 254)
    img[-1, 0] = 0
    grid = read_map(pixel_map(tmp_path, img))
    assert grid.occupied[0, 0] and grid.occupied.sum() == 1
    assert grid.cell_of(2.0, -1.0) == (0, 0)
    assert grid.cell_of(2.49, -0.51) == (0, 0)
    assert grid.cell_of(2.5, -1.0) == (0, 1)


# Pixel values and their cell value with thresholds 0.65 / 0.196, occupancy = 1 - p/255.
TRINARY = {0: 100, 50: 100, 89: 100, 90: -1, 150: -1, 205: -1, 206: 0, 230: 0, 254: 0, 255: 0}


def test_trinary_thresholds(tmp_path: Path) -> None:
    """Trinary mode: occupied above occupied_thresh, free below free_thresh, else unknown."""
    values = np.array(list(TRINARY), dtype=np.uint8)[None, :]
    grid = read_map(pixel_map(tmp_path, values))
    assert grid.data[0].tolist() == list(TRINARY.values())


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    """With negate 1 the occupancy is p/255: white is occupied, black free."""
    values = np.array([0, 40, 100, 200, 255], dtype=np.uint8)[None, :]
    grid = read_map(pixel_map(tmp_path, values, negate=1))
    # p/255: 0, 0.157, 0.392, 0.784, 1.0
    assert grid.data[0].tolist() == [0, 0, -1, 100, 100]


def test_scale_mode_maps_between_values_linearly(tmp_path: Path) -> None:
    """Scale mode: in-between occupancies scale to rint((occ - free) / (occ_t - free) * 100)."""
    values = np.array([0, 127, 150, 200, 254], dtype=np.uint8)[None, :]
    grid = read_map(pixel_map(tmp_path, values, mode="scale"))
    # 127: occ 0.50196 -> 0.30596 / 0.454 = 0.6739 -> 67; 150: occ 0.41176 -> 47.5 -> 48;
    # 200: occ 0.21569 -> 4.3 -> 4.
    assert grid.data[0].tolist() == [100, 67, 48, 4, 0]


def test_scale_mode_transparent_pixel_is_unknown(tmp_path: Path) -> None:
    """Scale mode: a pixel that is not fully opaque is unknown, whatever its colour."""
    rgba = np.zeros((1, 3, 4), dtype=np.uint8)
    rgba[0, :, :3] = 254
    rgba[0, :, 3] = [255, 128, 0]
    grid = read_map(pixel_map(tmp_path, rgba, mode="scale"))
    assert grid.data[0].tolist() == [0, -1, -1]


def test_trinary_mode_averages_alpha_in(tmp_path: Path) -> None:
    """Trinary mode with an alpha channel averages opacity with the colours (nav2_map_server)."""
    rgba = np.full((1, 2, 4), 254, dtype=np.uint8)
    rgba[0, 1, 3] = 0  # transparent white: shade (3 * 254 + 0) / 4 / 255 = 0.747 -> unknown
    grid = read_map(pixel_map(tmp_path, rgba))
    assert grid.data[0].tolist() == [0, -1]


def test_raw_mode_keeps_values(tmp_path: Path) -> None:
    """Raw mode: pixel values 0..100 are the cell values, anything else unknown."""
    values = np.array([0, 1, 42, 100, 101, 255], dtype=np.uint8)[None, :]
    grid = read_map(pixel_map(tmp_path, values, mode="raw"))
    assert grid.data[0].tolist() == [0, 1, 42, 100, -1, -1]
    assert grid.blocked[0].tolist() == [False, False, False, True, True, True]


def test_colour_channels_are_averaged(tmp_path: Path) -> None:
    """An RGB pixel's brightness is the mean of its channels (map_server)."""
    rgb = np.zeros((1, 2, 3), dtype=np.uint8)
    rgb[0, 0] = (255, 255, 0)  # mean 170 -> occupancy 0.333 -> unknown
    rgb[0, 1] = (255, 255, 240)  # mean 250 -> free
    grid = read_map(pixel_map(tmp_path, rgb))
    assert grid.data[0].tolist() == [-1, 0]


@pytest.mark.parametrize("image_format", ["pgm", "png"])
def test_trinary_round_trip(tmp_path: Path, image_format: str) -> None:
    """write_map then read_map gives back the same cells, resolution and origin."""
    rng = np.random.default_rng(3)
    data = rng.choice(np.array([0, 100, -1], dtype=np.int8), size=(17, 23))
    grid = OccupancyGrid(data, 0.05, (-1.25, 3.5))
    image = write_map(grid, tmp_path / "m.yaml", image_format=image_format)
    assert image.name == f"m.{image_format}"
    back = read_map(tmp_path / "m.yaml")
    assert np.array_equal(back.data, grid.data)
    assert back.resolution == grid.resolution and back.origin == grid.origin


def test_raw_round_trip_keeps_in_between_values(tmp_path: Path) -> None:
    """A grid with occupancies between 0 and 100 is written in raw mode and read back exactly."""
    data = np.array([[0, 37, 100], [-1, 99, 1]], dtype=np.int8)
    write_map(OccupancyGrid(data, 0.1), tmp_path / "m.yaml")
    assert "mode: raw" in (tmp_path / "m.yaml").read_text()
    assert np.array_equal(read_map(tmp_path / "m.yaml").data, data)


def test_written_yaml_is_map_server_format(tmp_path: Path) -> None:
    """The YAML has every map_server field and names the image relative to itself."""
    import yaml

    write_map(
        OccupancyGrid.from_blocked(np.eye(3, dtype=bool), 0.2, (1.0, 2.0)), tmp_path / "a.yaml"
    )
    doc = yaml.safe_load((tmp_path / "a.yaml").read_text())
    assert doc == {
        "image": "a.pgm",
        "mode": "trinary",
        "resolution": 0.2,
        "origin": [1.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    pixels = np.asarray(Image.open(tmp_path / "a.pgm"))
    assert pixels.tolist() == [[254, 254, 0], [254, 0, 254], [0, 254, 254]]


def test_small_map_file() -> None:
    """The small test map: 4 m x 3 m, a wall x 0.9..1.1 m, an unknown corner."""
    grid = read_map(DATA / "good" / "map_small.yaml")
    assert grid.bounds == (-1.0, 3.0, -0.5, 2.5)
    assert grid.occupied.sum() == 40 and grid.unknown.sum() == 25
    assert grid.data[grid.cell_of(1.0, 0.0)] == OCCUPIED
    assert grid.data[grid.cell_of(2.75, 2.25)] == UNKNOWN


BAD_MAPS = {
    "map_image_missing.yaml": "image file",
    "map_image_not_an_image.yaml": "cannot read image",
    "map_missing_image.yaml": "missing field 'image'",
    "map_missing_resolution.yaml": "missing field 'resolution'",
    "map_missing_origin.yaml": "missing field 'origin'",
    "map_missing_negate.yaml": "missing field 'negate'",
    "map_missing_free_thresh.yaml": "missing field 'free_thresh'",
    "map_resolution_negative.yaml": "'resolution' must be positive",
    "map_resolution_not_number.yaml": "'resolution' must be a number",
    "map_origin_two_values.yaml": "'origin' must be [x, y, yaw]",
    "map_origin_yaw_nonzero.yaml": "origin yaw 0.3 rad is not supported",
    "map_origin_not_finite.yaml": "'origin' must be finite",
    "map_negate_not_boolean.yaml": "'negate' must be 0 or 1",
    "map_thresholds_swapped.yaml": "must be below 'occupied_thresh'",
    "map_threshold_above_one.yaml": "'occupied_thresh' must lie in [0, 1]",
    "map_mode_unknown.yaml": "'mode' must be one of trinary, scale, raw",
    "map_malformed_yaml.yaml": "is not valid YAML",
    "map_not_mapping.yaml": "expected a YAML mapping",
    "map_not_utf8.yaml": "is not UTF-8 text",
    "map_origin_huge.yaml": "beyond the largest coordinate",
    "map_resolution_huge_int.yaml": "too large for a float",
    "map_duplicate_key.yaml": "key 'resolution' appears twice",
    "map_nested_deep.yaml": "nested",
    "map_image_too_many_pixels.yaml": "pixels, more than the limit of 25000000",
}


@pytest.mark.parametrize(("name", "fragment"), sorted(BAD_MAPS.items()))
def test_bad_map_gives_clear_error(name: str, fragment: str) -> None:
    """Every deliberately broken map file raises a one-line InputError naming the defect."""
    with pytest.raises(InputError) as info:
        read_map(DATA / "bad" / name)
    msg = str(info.value)
    assert fragment in msg and name in msg and "\n" not in msg


def test_every_bad_map_file_is_tested() -> None:
    """No bad map file lies in tests/data/bad without a test case."""
    files = {p.name for p in (DATA / "bad").glob("map_*.yaml")}
    assert files == set(BAD_MAPS) | {"map_unknown_key.yaml"}


def test_missing_yaml_file() -> None:
    """A map path that does not exist is an InputError, not a traceback."""
    with pytest.raises(InputError, match="cannot read map"):
        read_map(DATA / "bad" / "no_such_map.yaml")


def test_unknown_key_warns() -> None:
    """An unknown YAML key is ignored with a warning; the map still loads."""
    with pytest.warns(MrtaWarning, match="ignoring unknown key"):
        grid = read_map(DATA / "bad" / "map_unknown_key.yaml")
    assert grid.width == 40


@pytest.mark.parametrize(
    ("data", "resolution", "fragment"),
    [
        (np.zeros(5, dtype=np.int8), 0.1, "2-D"),
        (np.zeros((2, 2)), 0.1, "integer"),
        (np.full((2, 2), 101), 0.1, "0..100"),
        (np.zeros((2, 2), dtype=int), 0.0, "positive"),
        (np.zeros((2, 2), dtype=int), float("nan"), "positive"),
    ],
)
def test_grid_validation(data: np.ndarray, resolution: float, fragment: str) -> None:
    """Bad grid data or resolution is rejected when the grid is built."""
    with pytest.raises(InputError, match=fragment):
        OccupancyGrid(data, resolution)


def test_grid_arrays_are_read_only() -> None:
    """A grid and its inflated free space cannot be changed in place."""
    grid = OccupancyGrid.from_blocked(np.eye(4, dtype=bool), 0.1)
    with pytest.raises(ValueError, match="read-only"):
        grid.data[0, 1] = 100
    with pytest.raises(ValueError, match="read-only"):
        grid.inflate().blocked[0, 1] = True


def test_inflation_by_radius_and_margin() -> None:
    """One occupied cell blocks the cells whose squares come within radius + margin of it."""
    blocked = np.zeros((21, 21), dtype=bool)
    blocked[10, 10] = True
    grid = OccupancyGrid.from_blocked(blocked, 0.05)
    # Cells (di, dj) away are hypot(a, b) cells apart, a = max(|di| - 1, 0), b likewise.
    # 0.105 m = 2.1 cells: (a, b) in (0,0) 9 cells, (0,1)/(1,0) 12, (1,1) 4, (0,2)/(2,0) 12.
    assert inflate(grid).blocked.sum() == 37
    # +0.05 m margin, 3.1 cells: also (1,2)/(2,1) 8, (2,2) 4 and (0,3)/(3,0) 12.
    space = inflate(grid, safety_margin=0.05)
    assert space.blocked.sum() == 61
    assert space.inflation == pytest.approx(0.155)
    assert inflate(grid, robot_radius=0.0).blocked.sum() == 1


def test_inflation_at_exactly_the_radius_is_free() -> None:
    """A cell exactly radius away (0.10 m, a gap of 2 cells) is free: touching counts as clear."""
    blocked = np.zeros((1, 9), dtype=bool)
    blocked[0, 4] = True
    row = inflate(OccupancyGrid.from_blocked(blocked, 0.05), 0.1).blocked[0]
    assert row.astype(int).tolist() == [0, 0, 1, 1, 1, 1, 1, 0, 0]
    row = inflate(OccupancyGrid.from_blocked(blocked, 0.05), 0.1001).blocked[0]
    assert row.astype(int).tolist() == [0, 1, 1, 1, 1, 1, 1, 1, 0]


def _square_gaps(blocked: np.ndarray, res: float) -> np.ndarray:
    """Brute force: distance from each cell's square to the nearest blocked cell's square."""
    rows, cols = np.indices(blocked.shape)
    br, bc = np.nonzero(blocked)
    di = np.maximum(np.abs(rows[..., None] - br) - 1, 0)
    dj = np.maximum(np.abs(cols[..., None] - bc) - 1, 0)
    gap = np.hypot(di, dj).min(axis=-1) * res
    gap[blocked] = 0.0
    out: np.ndarray = gap
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_inflation_matches_brute_force_square_distances(seed: int) -> None:
    """Free cells are exactly those whose square keeps radius + margin from all obstacle squares."""
    rng = np.random.default_rng(seed)
    blocked = rng.random((30, 40)) < 0.03
    grid = OccupancyGrid.from_blocked(blocked, 0.05, (-0.7, 0.3))
    gap = _square_gaps(blocked, 0.05)
    for radius, margin in ((0.105, 0.0), (0.105, 0.05), (0.2, 0.013), (0.03, 0.0)):
        space = inflate(grid, radius, margin)
        assert np.array_equal(space.blocked, gap < radius + margin - 1e-9), (radius, margin)


def test_free_cells_give_real_clearance_everywhere() -> None:
    """A robot centred at any point of a free cell is radius + margin from every wall square."""
    rng = np.random.default_rng(4)
    blocked = rng.random((40, 40)) < 0.02
    blocked[:, 18:20] = True  # a wall
    grid = OccupancyGrid.from_blocked(blocked, 0.05)
    space = inflate(grid, 0.105, 0.02)
    br, bc = np.nonzero(blocked)
    pts = rng.random((4000, 2)) * 2.0
    # Plus points on cell edges and corners, where a free cell comes nearest to a wall.
    pts = np.vstack([pts, np.round(pts / 0.025) * 0.025])
    free = space.free_mask(pts)
    assert 1000 < free.sum() < len(pts)
    p = pts[free]
    dx = np.maximum(np.maximum(bc * 0.05 - p[:, :1], 0.0), p[:, :1] - (bc + 1) * 0.05)
    dy = np.maximum(np.maximum(br * 0.05 - p[:, 1:], 0.0), p[:, 1:] - (br + 1) * 0.05)
    assert np.hypot(dx, dy).min() >= 0.125 - 1e-9
    # OccupancyGrid.clearance gives the same distances (capped at its limit).
    got = grid.clearance(pts, 0.3)
    dx = np.maximum(np.maximum(bc * 0.05 - pts[:, :1], 0.0), pts[:, :1] - (bc + 1) * 0.05)
    dy = np.maximum(np.maximum(br * 0.05 - pts[:, 1:], 0.0), pts[:, 1:] - (br + 1) * 0.05)
    assert np.allclose(got, np.minimum(np.hypot(dx, dy).min(axis=1), 0.3))


def test_old_centre_rule_would_leave_a_cell_too_close() -> None:
    """Why squares, not centres: a cell 2 x 1 cells off an obstacle comes within 0.05 m of it."""
    blocked = np.zeros((7, 7), dtype=bool)
    blocked[2, 2] = True
    grid = OccupancyGrid.from_blocked(blocked, 0.05)
    # Centre to centre hypot(2, 1) cells = 0.112 m > 0.105 m, but the cell's corner
    # (0.2, 0.15) is only 0.05 m from the obstacle square [0.1, 0.15]^2.
    assert grid.clearance(np.array([0.2, 0.15]), 1.0)[0] == pytest.approx(0.05)
    assert inflate(grid).blocked[3, 4]


@pytest.mark.parametrize(("radius", "margin"), [(-0.1, 0.0), (0.1, -0.01), (float("inf"), 0.0)])
def test_bad_inflation_radius(radius: float, margin: float) -> None:
    """A negative or infinite radius or margin is an InputError."""
    grid = OccupancyGrid.from_blocked(np.zeros((3, 3), bool), 0.1)
    with pytest.raises(InputError, match=">= 0 and finite"):
        inflate(grid, radius, margin)


def test_check_point_messages() -> None:
    """A point off the map, in an obstacle, in the inflation or in unknown space is named."""
    space = read_map(DATA / "good" / "map_small.yaml").inflate(0.105)
    cases = {
        (3.5, 0.0): "task 't3': pickup (3.5, 0) lies outside the map (x -1..3 m, y -0.5..2.5 m)",
        (1.0, 0.0): "task 't3': pickup (1, 0) lies in an obstacle",
        (0.82, 0.0): (
            "task 't3': pickup (0.82, 0) lies in an obstacle (inflated by 0.105 m): "
            "0.080 m from the nearest obstacle cell, less than 0.105 m"
        ),
        # Clear enough itself, but its 0.1 m cell (x 0.7..0.8) reaches to 0.1 m of the wall.
        (0.75, 0.0): (
            "task 't3': pickup (0.75, 0) lies in an obstacle (inflated by 0.105 m): at least "
            "0.105 m from every obstacle cell, but part of its 0.1 m map cell is closer"
        ),
        (2.8, 2.3): "task 't3': pickup (2.8, 2.3) lies in unknown space",
    }
    for point, message in cases.items():
        with pytest.raises(InputError) as info:
            space.check_point(point, "task 't3': pickup")
        assert str(info.value).startswith(message)
    space.check_point((0.0, 2.0), "task 't3': pickup")  # free: no error


def test_default_map() -> None:
    """The embedded map: 11 x 16 m at 0.05 m, the paper's area and robot starts free."""
    grid = default_map()
    assert DEFAULT_MAP_PATH.name == "warehouse.yaml" and DEFAULT_MAP_PATH.is_file()
    assert (grid.width, grid.height, grid.resolution) == (220, 320, 0.05)
    assert grid.bounds == (-0.5, 10.5, -0.5, 15.5)
    space = grid.inflate()
    for start in PAPER_STARTS:
        assert space.is_free(*start)
    # Shelves and walls: a good part of the paper's area is blocked, and all free cells connect.
    inner = space.blocked[10:310, 10:210]
    assert 0.15 < grid.occupied[10:310, 10:210].mean() < inner.mean() < 0.5
    labels = space.components()
    assert len(np.unique(labels[~space.blocked])) == 1
    assert load_map("default").data.tobytes() == grid.data.tobytes()


def test_paper_scenario_on_map_draws_tasks_in_free_space() -> None:
    """With a map, every pickup and drop-off is free after inflation; same seed, same tasks."""
    grid = default_map()
    space = grid.inflate()
    p = paper_scenario(40, seed=5, grid=grid)
    assert p.name == "paper-40-s5-map"
    assert [r.start for r in p.robots] == list(PAPER_STARTS)
    pts = np.vstack([p.pickups(), p.dropoffs()])
    assert space.free_mask(pts).all()
    assert (pts >= 0).all() and (pts[:, 0] <= 10).all() and (pts[:, 1] <= 15).all()
    assert paper_scenario(40, seed=5, grid=grid) == p
    assert paper_scenario(40, seed=6, grid=grid) != p
    # A larger margin keeps the points farther from the obstacles.
    wide = paper_scenario(40, seed=5, grid=grid, safety_margin=0.2)
    assert grid.inflate(safety_margin=0.2).free_mask(np.vstack([wide.pickups()])).all()


def test_paper_scenario_without_map_is_unchanged() -> None:
    """Without a map the scenario is drawn exactly as before (uniform in 10 x 15 m)."""
    rng = np.random.default_rng(7)
    pts = np.round(rng.random((3, 4)) * np.array([10.0, 15.0, 10.0, 15.0]), 3)
    p = paper_scenario(3, seed=7)
    assert [t.pickup for t in p.tasks] == [(a, b) for a, b in pts[:, :2]]
    with pytest.raises(InputError, match="only with a map"):
        paper_scenario(3, seed=7, robot_radius=0.2)


def test_paper_scenario_rejects_blocked_robot_start() -> None:
    """A map on which a paper robot start lies in an obstacle is rejected, naming the robot."""
    blocked = np.zeros((320, 220), dtype=bool)
    blocked[:20, :20] = True  # covers (0, 0) with origin (-0.5, -0.5)
    grid = OccupancyGrid.from_blocked(blocked, 0.05, (-0.5, -0.5))
    with pytest.raises(InputError, match="robot 'r0': start"):
        paper_scenario(5, seed=1, grid=grid)


def test_scientific_notation_in_yaml(tmp_path: Path) -> None:
    """Numbers like 5e-1 without a dot are numbers, as for map_server (YAML 1.2)."""
    img = np.full((6, 10), 254)
    grid = read_map(pixel_map(tmp_path, img, resolution="5e-1", origin="[2, -1, 0e0]"))
    assert grid.resolution == 0.5
    assert grid.bounds == (2.0, 7.0, -1.0, 2.0)
