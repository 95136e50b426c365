"""The recurrent core over a PPO minibatch: autograd through the T steps against the
hand-written back-propagation of ``policies/gru.py``, forward + backward, one thread,
measured alternately in one process.

    python benchmarks/gru_core.py [T] [B] [hidden]

Defaults: T = 16 rollout steps, B = 32 envs per minibatch and worker, hidden = 128
(configs/height.yaml). Prints the best of 5 rounds of 20 calls each.
"""

from __future__ import annotations

import sys
import time

import torch

from heightnav.policies import make
from heightnav.policies.gru import masked_gru_sequence


def main() -> None:
    t_len = int(sys.argv[1]) if len(sys.argv) > 1 else 16
    batch = int(sys.argv[2]) if len(sys.argv) > 2 else 32
    hidden = int(sys.argv[3]) if len(sys.argv) > 3 else 128
    torch.set_num_threads(1)
    torch.manual_seed(0)
    net = make("height", scenario="train", hidden_size=hidden)
    features = torch.randn(t_len * batch, net.gru_input.in_features, requires_grad=True)
    h0 = torch.zeros(batch, hidden)
    keep = (torch.rand(t_len, batch, 1) > 0.02).float()  # ~2% episode starts

    def steps() -> torch.Tensor:
        x = net.gru_input(features).view(t_len, batch, -1)
        h, states = h0, []
        for t in range(t_len):
            h = net._gru_step(x[t], h * keep[t])
            states.append(h)
        return torch.stack(states)

    def by_hand() -> torch.Tensor:
        x = net.gru_input(features).view(t_len, batch, -1)
        return masked_gru_sequence(x, h0, keep, net.gru_hidden.weight, net.gru_hidden.bias)

    best = {"autograd through the steps": float("inf"), "policies/gru.py": float("inf")}
    for _ in range(5):
        for label, fn in zip(best, (steps, by_hand), strict=True):
            for _ in range(3):
                fn().sum().backward()
            t0 = time.perf_counter()
            for _ in range(20):
                fn().sum().backward()
            best[label] = min(best[label], (time.perf_counter() - t0) / 20)
    print(f"GRU core, T={t_len} B={batch} H={hidden}, forward + backward, one thread:")
    for label, secs in best.items():
        print(f"  {label:28s} {secs * 1e3:6.2f} ms")
    print(f"  ratio {best['autograd through the steps'] / best['policies/gru.py']:.2f}x")


if __name__ == "__main__":
    main()
