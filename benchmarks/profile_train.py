"""Where a PPO update's time goes, for one training config (as it runs by default).

    python benchmarks/profile_train.py [configs/height.yaml] [updates]

A thin front of ``heightnav.bench.time_train`` (``heightnav bench train`` also measures
the single-process fp32 baseline and the reference sizes in the same run).
"""

from __future__ import annotations

import sys

import yaml

from heightnav.bench import time_train


def main() -> None:
    config = sys.argv[1] if len(sys.argv) > 1 else "configs/height.yaml"
    updates = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    with open(config) as f:
        data = yaml.safe_load(f) or {}
    r = time_train(data, updates)
    print(f"{config}: {r['fps']:,.0f} env-steps/s end to end (workers {r['workers']}, bf16 "
          f"{'on' if r['bf16'] else 'off'}, {r['threads']} torch threads)")
    for key, label in (("sim_us", "sim step"), ("forward_us", "rollout forwards"),
                       ("update_us", "PPO update"), ("other_us", "rest")):
        print(f"  {label:18s} {r[key]:8.1f} us per env-step")


if __name__ == "__main__":
    main()
