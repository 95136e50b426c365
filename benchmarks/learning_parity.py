"""Does the faster trainer learn the same? Seeded short runs of the previous trainer (a
source checkout of an older commit) and of this one, greedy validation success of each
final policy on the same episodes.

    python benchmarks/learning_parity.py OLD_SOURCE_TREE OUT_DIR [steps] [seeds...]

OLD_SOURCE_TREE is e.g. ``git worktree add /tmp/old 94a2075``. Runs are sequential
(each trainer gets the whole machine); OUT_DIR/parity.json gets one row per run:
trainer, seed, wall seconds, env-steps/s, validation success with its Wilson interval.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

VALIDATION_EPISODES = 300


def _train(tree: Path | None, out: Path, steps: int, seed: int) -> float:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree / "src")
    cmd = [sys.executable, "-m", "heightnav.cli", "train", "--config", "configs/height.yaml",
           "--out", str(out), "--no-progress", "--set", f"total_steps={steps}",
           f"seed={seed}", "eval_every=0", "checkpoint_every=100000"]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, cwd=tree or Path.cwd())
    return time.perf_counter() - t0


def _validate(run: Path) -> dict:
    from heightnav.core.metrics import summarize, wilson_interval
    from heightnav.policies.episodes import run_episodes
    from heightnav.policies.spec import load_policy
    from heightnav.seeds import VALIDATION_SEED_BASE

    net, scenario = load_policy(run)
    seeds = VALIDATION_SEED_BASE + 10_000 + __import__("numpy").arange(VALIDATION_EPISODES)
    s = summarize(run_episodes(net, scenario, seeds, num_envs=50, shortest_paths=False))
    lo, hi = wilson_interval(round(s["success_rate"] * s["episodes"]), s["episodes"])
    return {"success_rate": s["success_rate"], "interval": [lo, hi],
            "collision_rate": s["collision_rate"], "episodes": s["episodes"]}


def main() -> None:
    old = Path(sys.argv[1]).resolve()
    out = Path(sys.argv[2]).resolve()
    steps = int(float(sys.argv[3])) if len(sys.argv) > 3 else 3_000_000
    seeds = [int(s) for s in sys.argv[4:]] or [0, 1]
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in seeds:
        for name, tree in (("previous", old), ("new", None)):
            run = out / f"{name}_seed{seed}"
            wall = _train(tree, run, steps, seed)
            import csv

            last = list(csv.DictReader(open(run / "progress.csv")))[-1]
            train_s = float(last["wall_time"])  # without start-up and compilation
            row = {"trainer": name, "seed": seed, "steps": steps, "wall_s": round(wall, 1),
                   "train_s": round(train_s, 1), "env_steps_per_s": round(steps / train_s),
                   **_validate(run)}
            rows.append(row)
            print(json.dumps(row), flush=True)
            (out / "parity.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
