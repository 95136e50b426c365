"""Map clean-up and rectangle cover, this tree against an older commit's, in one run.

    python benchmarks/map_cover.py [REV]     # default e550ef4 (before scipy's labelling)

A 2000 x 2000-cell map: 5% random specks plus a block. Prints each step's seconds for
both versions and whether their outputs are equal (they must be).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from heightnav.maps.io import OccupancyMap, clean_occupancy, occupancy_to_rects

ROOT = Path(__file__).resolve().parents[1]


def old_module(rev: str):
    source = subprocess.run(["git", "show", f"{rev}:src/heightnav/maps/io.py"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout
    path = Path("/tmp") / f"heightnav_maps_io_{rev}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(f"old_io_{rev}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def main() -> None:
    rev = sys.argv[1] if len(sys.argv) > 1 else "e550ef4"
    old = old_module(rev)
    rng = np.random.default_rng(0)
    occ = rng.random((2000, 2000)) < 0.05
    occ[100:200, 100:300] = True
    clean_occupancy(occ[:10, :10], 2)  # import scipy before timing
    a, t_old = timed(old.clean_occupancy, occ, 4)
    b, t_new = timed(clean_occupancy, occ, 4)
    print(f"clean_occupancy  {rev}: {t_old:.2f} s   this tree: {t_new:.2f} s   "
          f"equal: {np.array_equal(a, b)}")
    ra, t_old = timed(old.occupancy_to_rects, old.OccupancyMap(a, 0.05, (0.0, 0.0)))
    rb, t_new = timed(occupancy_to_rects, OccupancyMap(b, 0.05, (0.0, 0.0)))
    print(f"occupancy_to_rects  {rev}: {t_old:.2f} s   this tree: {t_new:.2f} s   "
          f"equal: {np.array_equal(ra, rb)} ({len(rb)} rectangles)")


if __name__ == "__main__":
    main()
