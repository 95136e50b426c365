"""``dsrnn_circles`` (DS-RNN as the paper's text describes it): its encoder on real
observations with and without skipping the obstacle-circle slots that are padding in
every row of the batch (``DSRNNCircles.trim_padding``), one thread, measured
alternately in one process.

    python benchmarks/dsrnn_padding.py [T] [B]

Defaults: a PPO minibatch of T = 16 rollout steps x B = 32 envs (configs/height.yaml per
worker), from the `train` scenario with random actions. Times the forward (a rollout
step's encoder at B = 256) and forward + backward (the minibatch); prints the best of 5
rounds and checks that both paths give the same numbers.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch

from heightnav.policies import make, sensor_overrides
from heightnav.sim.env import BatchedNavEnv


def _observations(num_envs: int, steps: int, seed: int) -> dict[str, torch.Tensor]:
    net_keys = make("dsrnn_circles").obs_keys
    env = BatchedNavEnv("train", num_envs, overrides=sensor_overrides("dsrnn_circles"))
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames = []
    for _ in range(steps):
        frames.append({k: torch.from_numpy(obs[k].copy()) for k in net_keys})
        obs, *_ = env.step(rng.integers(0, 9, num_envs))
    return {k: torch.cat([f[k] for f in frames]) for k in net_keys}


def _best(fn, calls: int = 5, rounds: int = 5) -> float:
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main() -> None:
    t_len = int(sys.argv[1]) if len(sys.argv) > 1 else 16
    batch = int(sys.argv[2]) if len(sys.argv) > 2 else 32
    torch.set_num_threads(1)
    torch.manual_seed(0)
    net = make("dsrnn_circles")
    minibatch = _observations(batch, t_len, seed=0)
    rollout = _observations(256, 1, seed=1)
    mask = minibatch["obstacle_circle_mask"]
    print(f"circle slots: {mask.shape[1]} padded, {int(mask.sum(1).max())} at most used "
          f"in the minibatch, {float(mask.sum(1).float().mean()):.0f} on average")

    def run(trim: bool, obs: dict[str, torch.Tensor], backward: bool) -> torch.Tensor:
        net.trim_padding = trim
        if not backward:
            with torch.no_grad():
                return net.encode(obs)
        net.zero_grad()
        out = net.encode(obs)
        out.square().sum().backward()
        return out

    with torch.no_grad():
        same = torch.equal(run(True, minibatch, False), run(False, minibatch, False))
    print(f"identical encoder output: {same}")
    rows = []
    for label, obs, backward in (("rollout forward, B=256", rollout, False),
                                 (f"minibatch fwd+bwd, {t_len}x{batch}", minibatch, True)):
        full = trimmed = float("inf")
        for _ in range(2):  # alternate, so drift hits both
            full = min(full, _best(lambda o=obs, b=backward: run(False, o, b)))
            trimmed = min(trimmed, _best(lambda o=obs, b=backward: run(True, o, b)))
        rows.append((label, full, trimmed))
    net.trim_padding = True
    for label, full, trimmed in rows:
        print(f"{label:32s} all slots {full * 1e3:8.2f} ms   trimmed {trimmed * 1e3:8.2f} ms"
              f"   {full / trimmed:5.2f}x")


if __name__ == "__main__":
    main()
