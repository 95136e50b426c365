"""A short fixed-seed training run in this tree and in another checkout, compared bit for
bit: to show that a refactor of the trainer changes nothing it learns.

    git worktree add /tmp/before <commit>
    python dev/train_parity.py /tmp/before            # exit 1 on any difference

Each tree trains HEIGHT for 10 updates of 16 envs x 16 steps (fp32, one worker, one
thread, validation every 4 updates) with its own code (``PYTHONPATH=<tree>/src``); then
``progress.csv`` and ``eval.csv`` (timing columns aside) and the final checkpoint's
weights, optimizer state and counters (wall time aside) must be equal.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
SETTINGS = ["num_envs=16", "rollout_steps=16", "total_steps=2560", "bf16=off", "workers=1",
            "torch_threads=1", "device=cpu", "eval_every=4", "eval_episodes=8",
            "checkpoint_every=4", "log_every=1", "seed=3"]
TIMING = {"fps", "wall_time", "rollout_s", "update_s"}


def train(tree: Path, out: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "heightnav.cli", "train", "--config", "height", "--out",
           str(out), "--no-progress", "--set", *SETTINGS]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=out.parent)
    if done.returncode != 0:
        sys.exit(f"training in {tree} failed:\n{done.stderr[-2000:]}")


def rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("other", type=Path, help="the other checkout (its src/ is imported)")
    args = ap.parse_args()
    import torch

    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for label, tree in (("other", args.other.resolve()), ("this", HERE)):
            runs[label] = Path(tmp) / label
            train(tree, runs[label])
        bad = []
        for name in ("progress.csv", "eval.csv"):
            a, b = rows(runs["other"] / name), rows(runs["this"] / name)
            print(f"{name}: {len(a)} rows, {'identical' if a == b else 'DIFFERENT'}")
            bad += [] if a == b else [name]
        ca, cb = (torch.load(runs[k] / "checkpoints" / "latest.pt", weights_only=False)
                  for k in ("other", "this"))
        same_w = ca["model"].keys() == cb["model"].keys() and all(
            torch.equal(ca["model"][k], cb["model"][k]) for k in ca["model"])
        oa, ob = ca["optimizer"]["state"], cb["optimizer"]["state"]
        same_w = same_w and oa.keys() == ob.keys() and all(
            torch.equal(oa[i][k], ob[i][k]) if torch.is_tensor(oa[i][k])
            else oa[i][k] == ob[i][k] for i in oa for k in oa[i])
        counters = {k for k in ca["counters"] if k != "wall_time"
                    and ca["counters"][k] != cb["counters"].get(k)}
        print(f"weights and optimizer state: {'identical' if same_w else 'DIFFERENT'}; "
              f"counters: "
              f"{'identical' if not counters else sorted(counters)}")
        bad += [] if same_w and not counters else ["checkpoint"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
