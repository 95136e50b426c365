"""The two interfaces the layers above meet: a batch of envs and a policy that drives it.

    obs, info = env.reset(seeds=seeds)                 # (B, ...) arrays per key
    state = policy.initial_state(env.num_envs)
    actions, state = policy.act(obs, state, episode_start)
    obs, reward, terminated, truncated, info = env.step(actions)
    obs = env.reset_envs(done, new_seeds)              # the envs that ended, re-seeded

``BatchedNavEnv``, ``MixedNavEnv`` and the observation wrappers (``sim.wrappers``) are
``VectorEnv``; every network (through its driver in ``policies.protocol``) and every
planner is a ``Policy``.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Policy(Protocol):
    obs_keys: tuple[str, ...]
    """The observation keys it reads (planners: none; they read the env they are bound to)."""

    def initial_state(self, batch: int) -> Any:
        """The recurrent state before the first step of ``batch`` envs (None: stateless)."""

    def act(self, obs: dict[str, np.ndarray], state: Any,
            episode_start: np.ndarray) -> tuple[np.ndarray, Any]:
        """Actions (B,) int and the state after this step; ``episode_start`` (B,) bool
        zeroes a recurrent state before the step consumes it."""


@runtime_checkable
class VectorEnv(Protocol):
    num_envs: int

    def reset(self, seed: int | None = None, seeds: Any = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Every env reset: ``seeds`` (B,) one per env, or ``seed + arange(B)``."""

    def reset_envs(self, mask: np.ndarray, seeds: np.ndarray) -> dict[str, np.ndarray]:
        """The envs where ``mask`` holds reset with ``seeds``; the whole observation."""

    def step(self, actions: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                 np.ndarray, np.ndarray, dict[str, Any]]:
        """One step of every env: obs, reward, terminated, truncated, info (``info
        ["episodes"]``: the records of the episodes that ended)."""
