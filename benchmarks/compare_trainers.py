"""The trainer of an older source tree against this one, measured in the same run.

    python benchmarks/compare_trainers.py OLD_SOURCE_TREE [updates] [rounds]

OLD_SOURCE_TREE is e.g. ``git worktree add /tmp/old 94a2075``. Each measurement is a
fresh interpreter running ``updates`` PPO updates of configs/height.yaml's settings after
2 warm-up updates (end-to-end env-steps/s from the run's own progress.csv, so start-up and
compilation are left out); the two trainers alternate for ``rounds`` rounds, at the tuned
and at the reference network sizes. Each trainer runs with its own defaults (the old one:
one process, fp32; this one: workers, bf16 and threads chosen on this machine).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SNIPPET = r"""
import csv, json, sys, tempfile
try:
    from heightnav.rl.config import load_train_config
except ImportError:  # trees before e81df38 kept the training schema in heightnav.config
    from heightnav.config import load_train_config
try:
    from heightnav.rl.trainer import Trainer
except ImportError:  # trees before the PPO split kept the loop in heightnav.rl.ppo
    from heightnav.rl.ppo import Trainer
data, updates = json.loads(sys.argv[1]), int(sys.argv[2])
cfg = load_train_config({**data, "eval_every": 0, "checkpoint_every": 10**6,
                         "total_steps": 10**9})
with tempfile.TemporaryDirectory() as tmp:
    trainer = Trainer(cfg, tmp, progress=False)
    trainer.train(max_updates=2 + updates)
    rows = list(csv.DictReader(open(tmp + "/progress.csv")))[2:]
secs = sum(float(r["rollout_s"]) + float(r["update_s"]) for r in rows)
print(json.dumps({"fps": updates * trainer.batch_steps / secs}))
"""

TUNED = {"policy": "height", "num_envs": 256, "rollout_steps": 16,
         "policy_kwargs": {"human_embed_size": 64, "hh_heads": 4,
                           "attention_out_proj": False, "head_sizes": [128, 128]},
         "ppo": {"epochs": 1, "num_minibatches": 4, "normalize_rewards": True}}


def measure(tree: Path | None, data: dict, updates: int) -> float:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree / "src")
    out = subprocess.run([sys.executable, "-c", SNIPPET, json.dumps(data), str(updates)],
                         env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])["fps"]


def main() -> None:
    old = Path(sys.argv[1]).resolve()
    updates = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    results = {}
    for size, data in (("tuned", TUNED), ("reference", {**TUNED, "policy_kwargs": {}})):
        runs: dict[str, list[float]] = {"previous": [], "new": []}
        for _ in range(rounds):
            runs["previous"].append(measure(old, data, updates))
            runs["new"].append(measure(None, data, updates))
        best = {k: max(v) for k, v in runs.items()}
        results[size] = {**runs, "ratio_of_best": best["new"] / best["previous"]}
        print(f"{size:9s} previous {', '.join(f'{x:,.0f}' for x in runs['previous'])}  "
              f"new {', '.join(f'{x:,.0f}' for x in runs['new'])} env-steps/s  "
              f"best/best {results[size]['ratio_of_best']:.2f}x", flush=True)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
