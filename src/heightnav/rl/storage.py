"""Rollout storage of recurrent PPO and generalized advantage estimation."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


def compute_gae(rewards: Tensor, values: Tensor, dones: Tensor, last_value: Tensor,
                gamma: float, gae_lambda: float) -> tuple[Tensor, Tensor]:
    """Advantages and returns, (T, B) each.

    ``dones[t]`` is True when the episode ended at step t (terminated or truncated;
    with same-step autoreset the next value then belongs to a new episode). A
    time-out's bootstrap value is folded into ``rewards[t]`` by the caller.
    """
    t_len = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(last_value)
    not_done = 1.0 - dones.to(rewards.dtype)
    for t in reversed(range(t_len)):
        next_value = last_value if t == t_len - 1 else values[t + 1]
        delta = rewards[t] + gamma * next_value * not_done[t] - values[t]
        last = delta + gamma * gae_lambda * not_done[t] * last
        adv[t] = last
    return adv, adv + values


class RolloutBuffer:
    """(T, B, ...) tensors of one rollout, plus the recurrent state before step 0."""

    def __init__(self, obs_shapes: dict[str, tuple[tuple[int, ...], np.dtype]], t_len: int,
                 num_envs: int, hidden_size: int,
                 device: torch.device | str | None = None) -> None:
        self.t_len, self.num_envs = t_len, num_envs
        dev = {"device": device}
        self.obs = {k: torch.zeros((t_len, num_envs, *shape),
                                   dtype=torch.bool if dt == np.bool_ else torch.float32, **dev)
                    for k, (shape, dt) in obs_shapes.items()}
        self.actions = torch.zeros(t_len, num_envs, dtype=torch.long, **dev)
        self.log_probs = torch.zeros(t_len, num_envs, **dev)
        self.values = torch.zeros(t_len, num_envs, **dev)
        self.rewards = torch.zeros(t_len, num_envs, **dev)
        self.dones = torch.zeros(t_len, num_envs, dtype=torch.bool, **dev)
        self.episode_starts = torch.zeros(t_len, num_envs, dtype=torch.bool, **dev)
        self.initial_state = torch.zeros(num_envs, hidden_size, **dev)
        self.advantages = torch.zeros(t_len, num_envs, **dev)
        self.returns = torch.zeros(t_len, num_envs, **dev)

    def minibatches(self, num_minibatches: int, generator: torch.Generator):
        """Whole env sequences: a random split of the B envs into equal groups."""
        perm = torch.randperm(self.num_envs, generator=generator, device=generator.device)
        for idx in perm.chunk(num_minibatches):
            yield idx, {k: v[:, idx] for k, v in self.obs.items()}
