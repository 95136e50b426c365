"""ROS map_server maps: read, clean up, cover with rectangles, write; the shipped maps.

A map is a YAML file (``image``, ``resolution``, ``origin``, ``occupied_thresh``,
``free_thresh``, ``negate``, ``mode``) plus a PGM/PNG image, as written by
nav2_map_server / map_saver. :func:`load_map` reads it into an occupancy grid;
:func:`clean_occupancy` removes specks (connected blobs smaller than a given area);
:func:`occupancy_to_rects` covers the occupied cells exactly with non-overlapping
axis-aligned rectangles, the obstacle form the simulator's collision test, raycaster and
ORCA polygons use (``(cx, cy, half_w, half_h, angle)`` rows). This module lives beside
the map data and depends on numpy, numba, yaml and imageio only; the layout of map-based
scenarios in the simulator frame is :mod:`heightnav.maps.layout`.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numba import njit


class MapError(ValueError):
    """A map file is missing, malformed or inconsistent; the message says which field."""


MAX_MAP_CELLS = 25_000_000
"""Largest map image read (cells): 5000 x 5000, 250 m square at 0.05 m per cell."""
MAX_MAP_RECTS = 20_000
"""Most rectangles a map's obstacles may need (the simulator tests each every step)."""
_ANNOUNCE_CELLS = 4_000_000


@dataclass
class OccupancyMap:
    occupied: np.ndarray
    """(rows, cols) bool, row 0 at the *bottom* (world y grows with the row index)."""
    resolution: float
    """Cell side (m)."""
    origin: tuple[float, float]
    """World position of the lower-left corner of cell (0, 0) (m)."""

    @property
    def size(self) -> tuple[float, float]:
        rows, cols = self.occupied.shape
        return cols * self.resolution, rows * self.resolution


def load_map(path: str | Path) -> OccupancyMap:
    """Read a map_server YAML and its image (trinary / scale modes: occupied where the
    occupancy probability exceeds ``occupied_thresh``; unknown counts as free)."""
    import imageio.v3 as iio

    path = Path(path)
    if not path.exists():
        raise MapError(f"map {str(path)!r}: no such file")
    try:
        meta = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise MapError(f"map {str(path)!r}: invalid YAML: {err}") from None
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise MapError(f"map {str(path)!r}: missing {key!r}")
    name = f"map {str(path)!r}"
    if not isinstance(meta, dict):
        raise MapError(f"{name}: expected a mapping of map_server keys, got "
                       f"{type(meta).__name__}")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise MapError(f"{name}: missing {key!r}")
    resolution = meta["resolution"]
    if not _finite_number(resolution) or resolution <= 0:
        raise MapError(f"{name}: resolution={resolution!r} must be a finite number > 0")
    origin = meta["origin"]
    if not (isinstance(origin, list) and len(origin) in (2, 3)
            and all(_finite_number(v) for v in origin)):
        raise MapError(f"{name}: origin={origin!r} must be [x, y, yaw] (finite numbers)")
    if len(origin) > 2 and origin[2]:
        raise MapError(f"{name}: rotated maps (origin yaw != 0) are not supported")
    occ_t = meta.get("occupied_thresh", 0.65)
    free_t = meta.get("free_thresh", 0.196)
    for key, value in (("occupied_thresh", occ_t), ("free_thresh", free_t)):
        if not _finite_number(value) or not 0.0 <= value <= 1.0:
            raise MapError(f"{name}: {key}={value!r} must be a number in [0, 1]")
    negate = meta.get("negate", 0)
    if negate not in (0, 1):  # True / False compare equal to 1 / 0
        raise MapError(f"{name}: negate={negate!r} must be 0 or 1")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapError(f"{name}: mode={mode!r} (trinary, scale or raw)")
    if not isinstance(meta["image"], str) or not meta["image"]:
        raise MapError(f"{name}: image={meta['image']!r} must be a file name")
    image = path.parent / meta["image"]
    if not image.is_file():
        raise MapError(f"{name}: image {str(image)!r} does not exist")
    cells = _image_cells(image)
    if cells is not None and cells > MAX_MAP_CELLS:
        raise MapError(f"{name}: image {str(image)!r} has {cells:,} cells, more than "
                       f"{MAX_MAP_CELLS:,} (5000 x 5000): downsample it to a coarser "
                       "resolution, e.g. half the cells each way with resolution x 2 "
                       "(ImageMagick: convert in.pgm -sample 50% out.pgm)")
    try:
        # Pillow reads every image kind map_server does (PGM, PNG, BMP, ...); naming it
        # keeps imageio from trying its deprecated plugins on a damaged file
        pixels = np.asarray(iio.imread(image, plugin="pillow"))
    except Exception as err:  # imageio raises many types for a bad file; say it plainly
        raise MapError(f"{name}: image {str(image)!r} cannot be read (truncated, corrupt "
                       f"or not an image): {type(err).__name__}: {err}") from None
    if pixels.ndim == 3:
        pixels = pixels[..., :3].mean(axis=2)
    if pixels.ndim != 2 or pixels.size == 0 or not np.issubdtype(pixels.dtype, np.number):
        raise MapError(f"{name}: image {str(image)!r} is not a 2D grey or colour image "
                       f"(shape {pixels.shape})")
    pixels = pixels.astype(np.float64)
    if mode == "raw":
        occupied = pixels >= occ_t * 100
    else:
        p = pixels / 255.0 if not negate else 1.0 - pixels / 255.0
        occupancy = 1.0 - p  # dark = occupied
        occupied = occupancy > occ_t
    if occupied.all():
        raise MapError(f"{name}: every cell is occupied (occupied_thresh={occ_t}, "
                       f"negate={negate}, mode={mode}): nowhere for a robot to be; check "
                       "negate and the thresholds")
    # image row 0 is the top of the map; flip so row 0 is the bottom (world y up)
    return OccupancyMap(np.ascontiguousarray(occupied[::-1]), float(resolution),
                        (float(origin[0]), float(origin[1])))


def _image_cells(image: Path) -> int | None:
    """Width x height from the image's header, before its pixels are decoded (None if
    Pillow cannot tell: the full read then says what is wrong)."""
    try:
        from PIL import Image

        with Image.open(image) as img:
            return int(img.size[0]) * int(img.size[1])
    except Exception:  # noqa: BLE001 - any unreadable header is reported by the read
        return None


def _finite_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value)


def clean_occupancy(occupied: np.ndarray, min_cells: int) -> np.ndarray:
    """Drop occupied blobs (8-connected) with fewer than ``min_cells`` cells."""
    occ = np.ascontiguousarray(occupied, dtype=np.bool_)
    if occ.ndim != 2:
        raise MapError(f"an occupancy grid is 2-D, not {occ.ndim}-D")
    return _keep_large_blobs(occ, int(min_cells))


@njit(cache=True)
def _root(parent: np.ndarray, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # path halving
        x = parent[x]
    return x


@njit(cache=True)
def _keep_large_blobs(occ: np.ndarray, min_cells: int) -> np.ndarray:
    """Union-find over the occupied cells, each joined to its occupied neighbours left,
    up-left, up and up-right (8-connectivity); cells of blobs >= min_cells are kept."""
    rows, cols = occ.shape
    parent = np.arange(rows * cols, dtype=np.int32)
    for r in range(rows):
        for c in range(cols):
            if not occ[r, c]:
                continue
            here = _root(parent, r * cols + c)
            for dr, dc in ((0, -1), (-1, -1), (-1, 0), (-1, 1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr and 0 <= cc < cols and occ[rr, cc]:
                    other = _root(parent, rr * cols + cc)
                    if other != here:
                        lo, hi = min(here, other), max(here, other)
                        parent[hi] = lo
                        here = lo
    size = np.zeros(rows * cols, np.int32)
    for r in range(rows):
        for c in range(cols):
            if occ[r, c]:
                size[_root(parent, r * cols + c)] += 1
    keep = np.zeros((rows, cols), np.bool_)
    for r in range(rows):
        for c in range(cols):
            if occ[r, c] and size[_root(parent, r * cols + c)] >= min_cells:
                keep[r, c] = True
    return keep


def occupancy_to_rects(grid: OccupancyMap, occupied: np.ndarray | None = None) -> np.ndarray:
    """Non-overlapping axis-aligned rectangles covering exactly the occupied cells:
    greedy, each grows right along its row and then up while the whole span is occupied.
    Returns (K, 5) rows ``(cx, cy, half_w, half_h, 0)`` in world coordinates."""
    occ = (grid.occupied if occupied is None else occupied).copy()
    rows, cols = occ.shape
    res = grid.resolution
    ox, oy = grid.origin
    rects = []
    announce = occ.size >= _ANNOUNCE_CELLS
    if announce:
        print(f"heightnav: covering a {cols} x {rows}-cell map with rectangles...",
              file=sys.stderr, flush=True)
    for r in range(rows):
        # the runs of occupied cells of this row, left to right: a rectangle started in
        # the row clears only its own run in it, so the runs can be found at once
        edges = np.flatnonzero(np.diff(np.concatenate(([0], occ[r].view(np.int8), [0]))))
        for c, end in zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True):
            c1 = end - 1
            r1 = r
            while r1 + 1 < rows and occ[r1 + 1, c:c1 + 1].all():
                r1 += 1
            occ[r:r1 + 1, c:c1 + 1] = False
            w, h = (c1 - c + 1) * res, (r1 - r + 1) * res
            rects.append((ox + c * res + w / 2, oy + r * res + h / 2, w / 2, h / 2, 0.0))
            if len(rects) > MAX_MAP_RECTS:
                raise MapError(
                    f"the map's obstacles need more than {MAX_MAP_RECTS} rectangles (row "
                    f"{r} of {rows}): every simulated step would test them all. Remove "
                    "specks (map.min_blob_cells), or downsample the image to a coarser "
                    "resolution (e.g. half the cells each way, resolution x 2)")
    if announce:
        print(f"heightnav: {len(rects)} rectangles", file=sys.stderr, flush=True)
    return np.array(rects, dtype=np.float64).reshape(-1, 5)


def save_map(occupied: np.ndarray, resolution: float, origin: tuple[float, float],
             yaml_path: str | Path) -> Path:
    """Write a map_server map (PGM + YAML) from a bool grid (row 0 at the bottom)."""
    import imageio.v2 as imageio

    yaml_path = Path(yaml_path)
    yaml_path.parent.mkdir(parents=True, exist_ok=True)
    image = yaml_path.with_suffix(".pgm")
    pixels = np.where(occupied[::-1], 0, 254).astype(np.uint8)
    imageio.imwrite(image, pixels, format="PGM")
    yaml_path.write_text(yaml.safe_dump({
        "image": image.name, "resolution": float(resolution),
        "origin": [float(origin[0]), float(origin[1]), 0.0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}, sort_keys=False))
    return yaml_path


MAP_DIR = Path(__file__).resolve().parent
"""Maps shipped with heightnav (``hallway.yaml``, ``lounge.yaml``)."""


def shipped_maps() -> list[str]:
    """Names of the maps shipped with heightnav."""
    return sorted(p.stem for p in MAP_DIR.glob("*.yaml"))


def resolve_map_file(file: str, base_dir: str | Path | None = None) -> Path:
    """A map as a scenario names it: a shipped map's name without suffix (``hallway``),
    or a path to a map YAML, absolute or relative to the scenario file's directory."""
    path = Path(file)
    if not path.suffix and len(path.parts) == 1:
        return MAP_DIR / f"{file}.yaml"
    if path.is_absolute() or base_dir is None:
        return path.resolve()
    return (Path(base_dir) / path).resolve()
