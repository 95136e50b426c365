"""Size of a viewer page, and the README's screenshot of it.

    python benchmarks/viewer_page.py --episodes 50 --out results/viewer/

records the shipped HEIGHT on ``--episodes`` train seeds (and the goal seeker on the
first, for the side-by-side view), writes the page, reports its size per recorded
step and extrapolated to 50 episodes of 500 steps, and (with Chromium installed)
writes ``viewer.png``: the HEIGHT episode of seed 1 at step 60 beside the goal seeker's.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from heightnav.core.checkpoint import shipped_checkpoint
from heightnav.viz import viewer

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--out", default="results/viewer")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    eps = viewer.record(str(shipped_checkpoint("height")), "train", range(args.episodes))
    eps += viewer.record("goal_seeker", "train", [1])
    record_s = time.perf_counter() - t0
    page = viewer.write_page(eps, out / "viewer_page.html", "HEIGHT on train")
    steps = sum(e["num_steps"] + 1 for e in eps)
    size = page.stat().st_size
    report = {"episodes": len(eps), "recorded_states": steps, "page_bytes": size,
              "bytes_per_state": size / steps,
              "estimated_mb_50_episodes_of_500_steps": size / steps * 50 * 501 / 1e6,
              "record_seconds": record_s}
    print(json.dumps(report, indent=1))
    (out / "page_size.json").write_text(json.dumps(report, indent=1))
    page.unlink()  # the numbers are the result; the page is regenerated in seconds
    from chromium import Browser, find_chromium

    exe = find_chromium()
    if exe is None:
        print("no Chromium: no screenshot")
        return
    small = viewer.write_page([eps[1], eps[-1]], out / "viewer_shot.html", "heightnav")
    with Browser(exe, 1400, 820) as b:
        b.navigate(small.resolve().as_uri())
        b.evaluate("window.heightnavViewer.ready")
        b.evaluate("window.heightnavViewer.select(0).then(() => "
                   "window.heightnavViewer.setCompare(1)).then(() => "
                   "window.heightnavViewer.setStep(60))")
        Path("docs/viewer.png").write_bytes(b.screenshot())
    small.unlink()
    print("docs/viewer.png written")


if __name__ == "__main__":
    main()
