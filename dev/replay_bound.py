"""The replay bound's table: per recorded scene, the share of its test episodes in which
some collision-free motion reaches the goal (heightnav.eval.replay_bound: an optimistic
holonomic robot that knows where everybody will walk), an upper bound on any policy's
success there.

    python dev/replay_bound.py [--episodes 500] [--out FILE]   # FILE: the table alone
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from heightnav.eval.replay_bound import success_bound
from heightnav.seeds import TEST_SEED_BASE

SCENES = ("replay_eth", "replay_hotel", "replay_univ", "replay_zara1", "replay_zara2")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    seeds = [TEST_SEED_BASE + k for k in range(args.episodes)]
    lines = ["| scene | episodes | feasible (upper bound on success) | seconds |",
             "|---|---|---|---|"]
    for scene in SCENES:
        t0 = time.perf_counter()
        ok = success_bound(scene, seeds)
        lines.append(f"| {scene} | {len(ok)} | {ok.mean():.3f} | "
                     f"{time.perf_counter() - t0:.0f} |")
        print(lines[-1], flush=True)
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
