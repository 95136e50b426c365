"""Where a PPO update's time goes: simulator, rollout forwards, GAE, update passes.

    python benchmarks/profile_train.py [configs/height.yaml] [updates]

Runs a few updates of the trainer with the given config (in a temp folder) and prints
the time per env-step of each part, measured in the same run.
"""

from __future__ import annotations

import sys
import tempfile
import time

import torch

from heightnav.config import load_train_config
from heightnav.rl import ppo


def main() -> None:
    config = sys.argv[1] if len(sys.argv) > 1 else "configs/height.yaml"
    updates = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    cfg = load_train_config(config, ["eval_every=0", "checkpoint_every=100000"])
    with tempfile.TemporaryDirectory() as tmp:
        trainer = ppo.Trainer(cfg, tmp, progress=False)
        parts = {"sim step": 0.0, "policy forward (rollout)": 0.0}
        env_step, net_call = trainer.env.step, trainer.net.forward

        def timed_step(*a, **k):
            t0 = time.perf_counter()
            out = env_step(*a, **k)
            parts["sim step"] += time.perf_counter() - t0
            return out

        def timed_forward(*a, **k):
            t0 = time.perf_counter()
            out = net_call(*a, **k)
            if not torch.is_grad_enabled():
                parts["policy forward (rollout)"] += time.perf_counter() - t0
            return out

        update_call = trainer._update

        def timed_update(*a, **k):
            t0 = time.perf_counter()
            out = update_call(*a, **k)
            parts["PPO update (fwd + bwd + Adam)"] += time.perf_counter() - t0
            return out

        parts["PPO update (fwd + bwd + Adam)"] = 0.0
        trainer.env.step = timed_step
        trainer.net.forward = timed_forward
        trainer._update = timed_update
        trainer.train(max_updates=1)  # warm-up (compilation, allocation)
        for k in parts:
            parts[k] = 0.0
        t0 = time.perf_counter()
        trainer.train(max_updates=updates)
        total = time.perf_counter() - t0
    steps = updates * trainer.batch_steps
    print(f"{updates} updates x {trainer.batch_steps} env-steps, {torch.get_num_threads()} "
          f"torch threads: {steps / total:,.0f} env-steps/s end to end")
    other = total - sum(parts.values())
    for name, sec in [*parts.items(), ("rest (buffer, GAE, logging)", other)]:
        print(f"  {name:30s} {sec / steps * 1e6:8.1f} us/env-step  ({100 * sec / total:4.1f}%)")


if __name__ == "__main__":
    main()
