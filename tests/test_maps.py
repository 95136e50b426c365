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


def test_a_huge_map_is_refused_from_its_header_and_a_speckled_one_by_its_cover(tmp_path):
    """Beyond MAX_MAP_CELLS the image is refused before its pixels are decoded, with how
    to downsample; a map whose cover needs more than MAX_MAP_RECTS rectangles is refused
    with what to do; both in bounded time."""
    import time

    import imageio.v3 as iio

    from heightnav.maps import io

    side = 5001  # 25,010,001 cells: one row over the limit
    big = tmp_path / "big.pgm"
    iio.imwrite(big, np.full((side, side), 254, np.uint8), plugin="pillow")
    (tmp_path / "big.yaml").write_text("image: big.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    t0 = time.monotonic()
    with pytest.raises(io.MapError, match=r"25,010,001 cells.*downsample"):
        io.load_map(tmp_path / "big.yaml")
    assert time.monotonic() - t0 < 5
    specks = np.zeros((300, 300), bool)
    specks[::2, ::2] = True  # 22,500 isolated cells: one rectangle each
    grid = io.OccupancyMap(specks, 0.05, (0.0, 0.0))
    t0 = time.monotonic()
    with pytest.raises(io.MapError, match="more than 20000 rectangles.*min_blob_cells"):
        io.occupancy_to_rects(grid)
    assert time.monotonic() - t0 < 10
    assert io.clean_occupancy(specks, 2).sum() == 0  # what min_blob_cells would do


def test_clean_occupancy_equals_a_flood_fill_on_random_grids():
    from heightnav.maps.io import clean_occupancy

    def flood_fill(occ, min_cells):
        out, seen = occ.copy(), np.zeros_like(occ)
        rows, cols = occ.shape
        for r0, c0 in zip(*np.nonzero(occ), strict=True):
            if seen[r0, c0]:
                continue
            blob, stack = [], [(r0, c0)]
            seen[r0, c0] = True
            while stack:
                r, c = stack.pop()
                blob.append((r, c))
                for dr in (-1, 0, 1):
                    for dc in (-1, 0, 1):
                        nr, nc = r + dr, c + dc
                        if 0 <= nr < rows and 0 <= nc < cols and occ[nr, nc] \
                                and not seen[nr, nc]:
                            seen[nr, nc] = True
                            stack.append((nr, nc))
            if len(blob) < min_cells:
                for r, c in blob:
                    out[r, c] = False
        return out

    rng = np.random.default_rng(3)
    for k in range(20):
        occ = rng.random((rng.integers(1, 40), rng.integers(1, 40))) < rng.uniform(0.05, 0.6)
        for min_cells in (1, 2, 5, 12):
            np.testing.assert_array_equal(clean_occupancy(occ, min_cells),
                                          flood_fill(occ, min_cells), err_msg=f"{k} {min_cells}")


def test_the_shipped_maps_are_what_dev_draw_maps_draws(tmp_path):
    import runpy
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    runpy.run_path(str(root / "dev" / "draw_maps.py"))["main"](tmp_path)
    for name in ("hallway", "lounge", "atrium"):
        for suffix in (".yaml", ".pgm"):
            shipped = root / "src" / "heightnav" / "maps" / f"{name}{suffix}"
            assert (tmp_path / f"{name}{suffix}").read_bytes() == shipped.read_bytes(), name
