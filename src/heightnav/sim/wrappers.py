"""Vector-env wrappers (Gymnasium's idea on :class:`~heightnav.core.protocols.VectorEnv`).

:class:`ObservationWrapper` adds observation keys made outside the simulator (the A*
planner's waypoints and sub-goal, :class:`heightnav.policies.astar.PlannerInputs`) to
``reset``, ``reset_envs`` and ``step``, and to the ``final_obs`` of ended episodes. Every
other attribute is the wrapped env's (``state``, ``cfg``, ``num_envs``, ...);
``unwrapped`` is the innermost env.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class ObservationInputs(Protocol):
    keys: tuple[str, ...]
    """The observation keys it adds."""
    shapes: dict[str, tuple[tuple[int, ...], Any]]
    """(shape without the batch axis, dtype) of each added key."""

    def __call__(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``obs`` with the keys added (after a reset)."""

    def after_step(self, obs: dict[str, np.ndarray], info: dict[str, Any]
                   ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The keys added to a step's observation and to its ``info["final_obs"]``."""


class ObservationWrapper:
    """``env`` whose observations also carry ``inputs.keys``."""

    def __init__(self, env: Any, inputs: ObservationInputs) -> None:
        self.env = env
        self.inputs = inputs

    def __getattr__(self, name: str) -> Any:
        if name in ("env", "inputs"):  # not set yet (e.g. while unpickling)
            raise AttributeError(name)
        return getattr(self.env, name)

    @property
    def unwrapped(self) -> Any:
        return getattr(self.env, "unwrapped", self.env)

    @property
    def keys(self) -> tuple[str, ...]:
        return self.inputs.keys

    def observation_shapes(self) -> dict[str, tuple[tuple[int, ...], Any]]:
        """The env's observation shapes plus those of the added keys."""
        shapes = self.env.observation_shapes()
        shapes.update({k: self.inputs.shapes[k] for k in self.keys})
        return shapes

    def reset(self, *args: Any, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict]:
        obs, info = self.env.reset(*args, **kwargs)
        return self.inputs(obs), info

    def reset_envs(self, mask: np.ndarray, seeds: np.ndarray) -> dict[str, np.ndarray]:
        return self.inputs(self.env.reset_envs(mask, seeds))

    def step(self, actions: np.ndarray) -> tuple:
        obs, reward, term, trunc, info = self.env.step(actions)
        obs, info = self.inputs.after_step(obs, info)
        bonus = info.pop("planner_reward", None)  # e.g. reward.waypoint_reward
        if bonus is not None:
            reward = reward + bonus.astype(reward.dtype)
        return obs, reward, term, trunc, info
