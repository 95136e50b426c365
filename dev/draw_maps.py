"""Draw heightnav's shipped maps: ``python dev/draw_maps.py [OUT_DIR]`` (default: the
package's ``src/heightnav/maps/``; a test checks the shipped files are what this draws).

All are drawn by us in the spirit of the HEIGHT paper's real-world maps (Sec. VI and
its appendix):

* ``hallway``: 12 m x 8 m. A 2.2 m corridor along the top, a room below it, joined by a
  single 1.2 m doorway; a pillar and a cabinet in the room.
* ``lounge``: 12 m x 10 m. One room with furniture: two seating groups (sofas, coffee
  tables, an armchair), a bar counter, a bookshelf, a pillar and plants.
* ``atrium``: 16 m x 14 m. A large open hall (the Jackal's atrium): four entrances, one
  in the middle of each wall, framed by short wall stubs; four pillars; four benches
  and a planter in the middle.

Boxes are in metres in the map frame (origin at the lower-left corner of the image).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from heightnav.maps.io import save_map

RESOLUTION = 0.05
WALL = 0.2

HALLWAY_SIZE = (12.0, 8.0)
HALLWAY_BOXES = [
    (0.0, 5.0, 5.4, 5.2),  # wall between room and corridor, left of the doorway
    (6.6, 5.0, 12.0, 5.2),  # ... right of the doorway
    (0.0, 7.4, 12.0, 8.0),  # above the corridor: 2.2 m between y = 5.2 and 7.4
    (3.0, 2.3, 3.4, 2.7),  # pillar
    (8.4, 0.2, 9.6, 0.8),  # cabinet against the bottom wall
]

LOUNGE_SIZE = (12.0, 10.0)
LOUNGE_BOXES = [
    (7.0, 8.6, 11.0, 9.2),  # bar counter
    (1.2, 3.0, 3.2, 3.8),  # seating group 1: sofa
    (1.7, 4.6, 2.7, 5.2),  # coffee table
    (3.8, 4.5, 4.6, 5.3),  # armchair
    (7.5, 3.6, 9.5, 4.4),  # seating group 2: sofa
    (8.0, 5.2, 9.0, 5.8),  # coffee table
    (7.5, 6.6, 9.5, 7.4),  # sofa
    (5.6, 5.8, 6.2, 6.4),  # pillar
    (0.2, 6.0, 0.6, 9.0),  # bookshelf on the left wall
    (5.6, 0.6, 6.0, 1.0),  # plant
    (11.2, 5.0, 11.6, 5.4),  # plant
]


ATRIUM_SIZE = (16.0, 14.0)
ATRIUM_BOXES = [
    # entrance frames: stubs 0.8 m into the hall on both sides of each 2.4 m entrance
    (0.0, 5.6, 1.0, 5.8), (0.0, 8.2, 1.0, 8.4),  # left entrance, y 5.8-8.2
    (15.0, 5.6, 16.0, 5.8), (15.0, 8.2, 16.0, 8.4),  # right entrance
    (6.6, 0.0, 6.8, 1.0), (9.2, 0.0, 9.4, 1.0),  # bottom entrance, x 6.8-9.2
    (6.6, 13.0, 6.8, 14.0), (9.2, 13.0, 9.4, 14.0),  # top entrance
    # pillars (0.6 m square)
    (3.7, 3.7, 4.3, 4.3), (3.7, 9.7, 4.3, 10.3), (11.7, 3.7, 12.3, 4.3), (11.7, 9.7, 12.3, 10.3),
    # benches (1.6 m x 0.45 m) and the central planter
    (2.2, 6.8, 3.8, 7.25), (12.2, 6.8, 13.8, 7.25), (7.2, 2.6, 8.8, 3.05), (7.2, 10.95, 8.8, 11.4),
    (7.3, 6.4, 8.7, 7.6),
]


def draw(size: tuple[float, float], boxes: list[tuple[float, float, float, float]]
         ) -> np.ndarray:
    """Occupancy grid (row 0 at the bottom): outer walls plus the boxes."""
    cols, rows = round(size[0] / RESOLUTION), round(size[1] / RESOLUTION)
    occ = np.zeros((rows, cols), bool)
    w = round(WALL / RESOLUTION)
    occ[:w], occ[-w:], occ[:, :w], occ[:, -w:] = True, True, True, True
    for x0, y0, x1, y1 in boxes:
        occ[round(y0 / RESOLUTION):round(y1 / RESOLUTION),
            round(x0 / RESOLUTION):round(x1 / RESOLUTION)] = True
    return occ


SHIPPED = Path(__file__).resolve().parents[1] / "src" / "heightnav" / "maps"


def main(out_dir: str | Path = SHIPPED) -> None:
    out_dir = Path(out_dir)
    for name, size, boxes in (("hallway", HALLWAY_SIZE, HALLWAY_BOXES),
                              ("lounge", LOUNGE_SIZE, LOUNGE_BOXES),
                              ("atrium", ATRIUM_SIZE, ATRIUM_BOXES)):
        path = save_map(draw(size, boxes), RESOLUTION, (0.0, 0.0), out_dir / f"{name}.yaml")
        print(f"wrote {path}")


if __name__ == "__main__":
    main(*sys.argv[1:])
