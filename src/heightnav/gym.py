"""Gymnasium adapters around :class:`~heightnav.sim.env.BatchedNavEnv` (above `viz`, which
draws ``render_mode="rgb_array"`` frames).

``gymnasium.make("heightnav/CrowdNav-v0", scenario="train")`` gives :class:`CrowdNavEnv`
(a batch of one, no autoreset: call ``reset`` after an episode ends);
``gymnasium.make_vec("heightnav/CrowdNav-v0", num_envs=64,
vectorization_mode="vector_entry_point", scenario="train")`` gives
:class:`CrowdNavVectorEnv`, the batched engine itself with same-step autoreset: on the
step that ends env i, ``obs[i]`` is the first observation of its next episode and
``infos["final_obs"]`` / ``infos["final_info"]`` hold the terminal ones
(Gymnasium's ``AutoresetMode.SAME_STEP``). Observation spaces are ``Dict`` spaces with
the keys documented in :mod:`heightnav.sim.sensors`.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

ENV_ID = "heightnav/CrowdNav-v0"


def _observation_space(env) -> spaces.Dict:
    world = env.world
    cfg, half = world.cfg, world.arena_half
    out = {}
    for key, (shape, dtype) in env.obs_shapes.items():
        if dtype == np.bool_:
            # a world without humans has an empty mask, which MultiBinary cannot hold:
            # the same int8 0/1 values as a Box
            out[key] = spaces.MultiBinary(shape) if all(shape) else \
                spaces.Box(0, 1, shape=shape, dtype=np.int8)
            continue
        if key == "robot":
            low = np.array([-half, -half, -half, -half, -np.pi, -world.robot.max_speed,
                            -world.robot.max_rotation], np.float32)
            high = -low
        elif key in ("point_cloud", "lidar"):
            low = np.zeros(shape, np.float32)
            high = np.full(shape, cfg.sensors.ray_range, np.float32)
        elif key == "human_grid":
            low = np.zeros(shape, np.float32)
            high = np.ones(shape, np.float32)
            if len(shape) == 3:  # sensors.grid_velocity: velocity channels after occupancy
                low[1:], high[1:] = -4 * half, 4 * half
        else:
            # relative positions and velocities: within two arena sides (noise included)
            low = np.full(shape, -4 * half, np.float32)
            high = np.full(shape, 4 * half, np.float32)
        out[key] = spaces.Box(low=low, high=high, shape=shape, dtype=np.float32)
    return spaces.Dict(out)


def _as_space_types(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    # MultiBinary spaces hold int8 arrays
    return {k: (v.astype(np.int8) if v.dtype == np.bool_ else v) for k, v in obs.items()}


class CrowdNavEnv(gymnasium.Env):
    """One environment (a batch of one) with Gymnasium's single-env semantics."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: Any = "train", overrides: dict | list | None = None,
                 render_mode: str | None = None, **kwargs: Any) -> None:
        from .sim.env import BatchedNavEnv

        if kwargs:
            overrides = dict(overrides or {}) | kwargs if not isinstance(overrides, list) \
                else list(overrides) + [f"{k}={v}" for k, v in kwargs.items()]
        self.engine = BatchedNavEnv(scenario, num_envs=1, overrides=overrides, autoreset=False)
        self.observation_space = _observation_space(self.engine)
        self.action_space = spaces.Discrete(self.engine.num_actions)
        self.render_mode = render_mode
        self._ended = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        obs, info = self.engine.reset(seeds=[seed])
        self._ended = False
        return self._single(obs), {"seed": seed}

    def step(self, action):
        if self._ended:
            raise RuntimeError("the episode has ended: call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} not in {self.action_space}")
        obs, rew, term, trunc, info = self.engine.step(np.array([int(action)]))
        out_info: dict[str, Any] = {k: float(v[0]) for k, v in info["reward_terms"].items()}
        if info["episodes"]:
            out_info["episode"] = info["episodes"][0]
            self._ended = True
        return self._single(obs), float(rew[0]), bool(term[0]), bool(trunc[0]), out_info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .viz.render import render_frame

        return render_frame(self.engine, 0)

    @staticmethod
    def _single(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return _as_space_types({k: v[0] for k, v in obs.items()})


class CrowdNavVectorEnv(gymnasium.vector.VectorEnv):
    """The batched engine as a Gymnasium VectorEnv (same-step autoreset)."""

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP,
                "render_modes": []}

    def __init__(self, num_envs: int = 1, scenario: Any = "train",
                 overrides: dict | list | None = None, **kwargs: Any) -> None:
        from .sim.env import BatchedNavEnv

        if kwargs:
            overrides = dict(overrides or {}) | kwargs
        self.engine = BatchedNavEnv(scenario, num_envs=num_envs, overrides=overrides)
        self.num_envs = num_envs
        self.single_observation_space = _observation_space(self.engine)
        self.single_action_space = spaces.Discrete(self.engine.num_actions)
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space,
                                                               num_envs)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if isinstance(seed, (list, tuple, np.ndarray)):
            obs, info = self.engine.reset(seeds=seed)
        else:
            obs, info = self.engine.reset(seed=seed)
        return _as_space_types(obs), {"seeds": info["seeds"]}

    def step(self, actions):
        obs, rew, term, trunc, info = self.engine.step(np.asarray(actions))
        infos: dict[str, Any] = dict(info["reward_terms"])
        if info["episodes"]:
            done = info["done"]
            infos["final_obs"] = _as_space_types(info["final_obs"])
            final = np.full(self.num_envs, None, dtype=object)
            for rec in info["episodes"]:
                final[rec["env"]] = rec
            infos["final_info"] = final
            infos["_final_info"] = done
            infos["_final_obs"] = done
        return _as_space_types(obs), rew, term, trunc, infos


def register_envs() -> None:
    """Register ``heightnav/CrowdNav-v0`` (idempotent)."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="heightnav.gym:CrowdNavEnv",
        vector_entry_point="heightnav.gym:CrowdNavVectorEnv",
        disable_env_checker=False,
    )
