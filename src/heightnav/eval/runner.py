"""Run a policy (network or planner) on a fixed list of seeded episodes, batched.

Each env takes the next unused seed when its episode ends; when the list is used up
the env keeps running on a throw-away seed whose episode is not recorded, so results
are a function of (scenario, seeds, policy) only: the same for every batch size.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from ..config import ScenarioConfig
from ..sim.env import BatchedNavEnv

# seeds that never collide with train / validation / test seeds (see heightnav.config)
_FILLER_SEED_BASE = 9_000_000_000_000


class NetworkDriver:
    """Adapts a recurrent network to ``driver(obs, episode_start) -> actions``."""

    def __init__(self, net: Any, num_envs: int, deterministic: bool = True,
                 bf16: bool = False) -> None:
        self.net = net.eval()
        self.state = net.initial_state(num_envs)
        self.deterministic = deterministic
        self.bf16 = bf16

    def __call__(self, obs: dict[str, np.ndarray], episode_start: np.ndarray) -> np.ndarray:
        from ..policies.base import obs_to_tensors

        o = obs_to_tensors(obs, self.net.obs_keys)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
            actions, _, _, self.state = self.net.act(
                o, self.state, torch.as_tensor(episode_start), self.deterministic)
        return actions.numpy()


def run_episodes(
    policy: Any,
    scenario: str | ScenarioConfig,
    seeds: Sequence[int],
    num_envs: int = 32,
    overrides: dict[str, Any] | list[str] | None = None,
    deterministic: bool = True,
    bf16: bool = False,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Episode records (in seed order) of ``policy`` on ``seeds``.

    ``policy`` is a network (:class:`RecurrentActorCritic`) or a planner callable
    ``policy(obs) -> actions``.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    num_envs = max(1, min(int(num_envs), len(seeds)))
    env = BatchedNavEnv(scenario, num_envs, overrides=overrides, autoreset=False)
    if hasattr(policy, "obs_keys") and isinstance(policy, torch.nn.Module):
        drive = NetworkDriver(policy, num_envs, deterministic, bf16)
    else:
        if hasattr(policy, "bind"):
            policy.bind(env)  # map-based planners read the obstacles of this env

        def drive(obs, episode_start):
            return policy(obs)
    wanted = set(seeds)
    queue = list(seeds)
    filler = _FILLER_SEED_BASE
    current = np.array(queue[:num_envs], np.int64)
    del queue[:num_envs]
    obs, _ = env.reset(seeds=current)
    start = np.ones(num_envs, np.bool_)
    records: dict[int, dict[str, Any]] = {}
    while len(records) < len(wanted):
        actions = drive(obs, start)
        obs, _, term, trunc, info = env.step(actions)
        done = term | trunc
        start = done.copy()
        if not done.any():
            continue
        for rec in info["episodes"]:
            if rec["seed"] in wanted and rec["seed"] not in records:
                records[rec["seed"]] = rec
                if on_episode is not None:
                    on_episode(rec)
        for b in np.flatnonzero(done):
            if queue:
                current[b] = queue.pop(0)
            else:
                current[b] = filler
                filler += 1
        obs = env.reset_envs(done, current)
    return [records[s] for s in seeds]
