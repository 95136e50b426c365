"""The layout of a map-based scenario in the simulator frame: a map (read by
:mod:`heightnav.maps.io`) padded to the square arena and centred, and its regions shifted
with it. It depends on the map alone and sits below the config, whose validation checks
the scenario's regions against it and derives the arena's size from it.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .io import OccupancyMap, clean_occupancy, load_map, occupancy_to_rects, resolve_map_file


class MapLayout(NamedTuple):
    """The static part of a map-based scenario, in the simulator frame.

    The simulator's arena is a square centred on the origin; a map is placed in it by
    padding its grid with occupied cells to a square and shifting it by ``offset``:
    simulator position = map position - offset.
    """

    rects: np.ndarray  # (K, 5) obstacles (cx, cy, half_w, half_h, angle)
    robot_start: np.ndarray  # (R, 4) regions x_min, y_min, x_max, y_max
    robot_goal: np.ndarray  # (R, 4)
    human_regions: np.ndarray  # (R, 4)
    offset: np.ndarray  # (2,) map frame -> simulator frame: subtract this
    arena_size: float


NO_LAYOUT = MapLayout(np.zeros((0, 5)), np.zeros((0, 4)), np.zeros((0, 4)), np.zeros((0, 4)),
                      np.zeros(2), 0.0)


@lru_cache(maxsize=16)
def _map_rects(path: str, min_blob_cells: int) -> tuple[np.ndarray, np.ndarray, float]:
    grid = load_map(path)
    occ = clean_occupancy(grid.occupied, min_blob_cells) if min_blob_cells else grid.occupied
    rows, cols = occ.shape
    side = max(rows, cols)
    # pad to a square of occupied cells, the map in the middle (outside is not navigable)
    square = np.ones((side, side), bool)
    r0, c0 = (side - rows) // 2, (side - cols) // 2
    square[r0:r0 + rows, c0:c0 + cols] = occ
    res = grid.resolution
    origin = (grid.origin[0] - c0 * res, grid.origin[1] - r0 * res)
    offset = np.array([origin[0] + side * res / 2, origin[1] + side * res / 2])
    padded = OccupancyMap(square, res, (origin[0] - offset[0], origin[1] - offset[1]))
    rects = occupancy_to_rects(padded)
    rects.setflags(write=False)
    offset.setflags(write=False)
    return rects, offset, side * res


def _regions(rows: list[list[float]], offset: np.ndarray) -> np.ndarray:
    out = np.array(rows, np.float64).reshape(-1, 4)
    return out - np.concatenate([offset, offset])


def map_arena_size(file: str, min_blob_cells: int = 0) -> float:
    """Side (m) of the square arena a map is padded to."""
    return float(_map_rects(str(resolve_map_file(file)), int(min_blob_cells))[2])


def scenario_layout(cfg) -> MapLayout:
    """The :class:`MapLayout` of a scenario (``NO_LAYOUT`` for the random arena)."""
    m = cfg.map
    if not m.file:
        return NO_LAYOUT
    rects, offset, side = _map_rects(str(resolve_map_file(m.file)), int(m.min_blob_cells))
    return MapLayout(rects, _regions(m.robot_start_regions, offset),
                     _regions(m.robot_goal_regions, offset),
                     _regions(m.human_regions, offset), offset, side)
