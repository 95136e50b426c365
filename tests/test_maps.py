"""map_server maps: loading, clean-up, exact rectangle cover."""

import numpy as np
import pytest

from heightnav.maps.io import (
    MapError,
    OccupancyMap,
    clean_occupancy,
    load_map,
    occupancy_to_rects,
    save_map,
)
from heightnav.sim.geometry import rect_signed_distance


def _hallway(rows=40, cols=60):
    occ = np.zeros((rows, cols), bool)
    occ[:3], occ[-3:] = True, True  # walls
    occ[:, 28:31] = True  # a wall across ...
    occ[15:23, 28:31] = False  # ... with a doorway
    occ[8:12, 45:50] = True  # furniture
    occ[30, 10] = True  # a speck
    return occ


def test_save_and_load_round_trip(tmp_path):
    occ = _hallway()
    path = save_map(occ, 0.05, (-1.5, -1.0), tmp_path / "hall.yaml")
    grid = load_map(path)
    assert grid.occupied.shape == occ.shape and np.array_equal(grid.occupied, occ)
    assert grid.resolution == 0.05 and grid.origin == (-1.5, -1.0)


@pytest.mark.parametrize("seed", range(5))
def test_rectangles_cover_exactly_the_occupied_cells(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((23, 31)) < 0.35
    grid = OccupancyMap(occ, 0.1, (-1.0, 2.0))
    rects = occupancy_to_rects(grid)
    centres_y = 2.0 + (np.arange(23) + 0.5) * 0.1
    centres_x = -1.0 + (np.arange(31) + 0.5) * 0.1
    inside = np.zeros(occ.shape, int)
    for cx, cy, hw, hh, ang in rects:
        for r, y in enumerate(centres_y):
            for c, x in enumerate(centres_x):
                inside[r, c] += rect_signed_distance(x, y, cx, cy, hw, hh, ang) < 0
    assert np.array_equal(inside, occ.astype(int))  # covered once, free cells never


def test_clean_up_removes_specks_only():
    occ = _hallway()
    cleaned = clean_occupancy(occ, min_cells=4)
    assert not cleaned[30, 10] and cleaned[8:12, 45:50].all()
    assert (occ & ~cleaned).sum() == 1


def test_bad_map_files_name_the_problem(tmp_path):
    with pytest.raises(MapError, match="no such file"):
        load_map(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: x.pgm\nresolution: -1\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match="resolution"):
        load_map(bad)
    bad.write_text("image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match="does not exist"):
        load_map(bad)


def _good_map(tmp_path):
    return save_map(_hallway(), 0.05, (-1.5, -1.0), tmp_path / "hall.yaml")


@pytest.mark.parametrize("line, why", [
    ("resolution: .nan", "resolution"),
    ("resolution: .inf", "resolution"),
    ("resolution: true", "resolution"),
    ("resolution: '0.05'", "resolution"),
    ("origin: [0, .nan, 0]", "origin"),
    ("origin: [0, zero, 0]", "origin"),
    ("origin: [0]", "origin"),
    ("occupied_thresh: -1", "occupied_thresh"),
    ("occupied_thresh: 1.5", "occupied_thresh"),
    ("occupied_thresh: .nan", "occupied_thresh"),
    ("free_thresh: high", "free_thresh"),
    ("negate: 2", "negate"),
    ("mode: weird", "mode"),
    ("image: [a, b]", "image"),
    ("image: ''", "image"),
])
def test_bad_map_fields_are_named_not_loaded(tmp_path, line, why):
    import yaml

    path = _good_map(tmp_path)
    meta = yaml.safe_load(path.read_text())
    meta.update(yaml.safe_load(line))
    path.write_text(yaml.safe_dump(meta))
    with pytest.raises(MapError, match=why):
        load_map(path)


@pytest.mark.parametrize("damage", ["truncated", "random bytes", "empty", "text"])
def test_damaged_map_images_give_a_clear_error(tmp_path, damage):
    path = _good_map(tmp_path)
    image = path.with_suffix(".pgm")
    data = image.read_bytes()
    rng = np.random.default_rng(0)
    image.write_bytes({"truncated": data[: len(data) // 3],
                       "random bytes": rng.integers(0, 256, 5000, np.uint8).tobytes(),
                       "empty": b"",
                       "text": b"this is not an image\n"}[damage])
    with pytest.raises(MapError, match="cannot be read|not a 2D"):
        load_map(path)


def test_a_map_with_no_free_cell_is_refused(tmp_path):
    path = save_map(np.ones((20, 30), bool), 0.05, (0.0, 0.0), tmp_path / "full.yaml")
    with pytest.raises(MapError, match="every cell is occupied"):
        load_map(path)
    # the usual cause: an image drawn with the other convention; negate says which
    path = _good_map(tmp_path)
    path.write_text(path.read_text().replace("negate: 0", "negate: 1"))
    grid = load_map(path)  # a hallway inverted still has free cells: loads
    assert grid.occupied.any() and not grid.occupied.all()
