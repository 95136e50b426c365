"""Several worlds in one batch: a training mix (``TrainConfig.mix``).

:class:`MixedNavEnv` puts sub-batches side by side, each a batched env of its own
scenario (a :class:`~heightnav.sim.env.BatchedNavEnv`, or a wrapper of one with the same
``reset`` / ``reset_envs`` / ``step`` contract), and is seen as one batch: env ``b`` of the
mix is env ``b - offset[k]`` of sub-batch ``k``. Each sub-batch keeps its own kernels,
parameters and seed stream, so episode ``(scenario, seed)`` is the same in a mix as alone.

Every world must give the same observation shapes (the networks and the rollout storage
hold one shape): a recorded crowd of 41 people beside a simulated one of 11 differs in
the human axis; ``sensors.max_humans`` caps the observed set to the nearest ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .env import reset_arrays


class MixedNavEnv:
    """Sub-batches of envs of different scenarios stepped as one batch (autoreset as
    each sub-batch does). ``cfg`` and ``world`` are the first sub-batch's."""

    def __init__(self, envs: Sequence[Any]) -> None:
        if not envs:
            raise ValueError("a mix needs at least one env")
        self.envs = list(envs)
        self.names = [e.cfg.name for e in self.envs]
        first = self.envs[0].observation_shapes()
        for env in self.envs[1:]:
            shapes = env.observation_shapes()
            if shapes.keys() != first.keys():
                raise ValueError(
                    f"worlds {self.names[0]!r} and {env.cfg.name!r} observe different keys: "
                    f"{sorted(first)} vs {sorted(shapes)}")
            for key, (shape, dtype) in first.items():
                if shapes[key] != (shape, dtype):
                    hint = (f"; give both sensors.max_humans={first[key][0][0]} (the "
                            "nearest humans)" if key in ("humans", "human_mask") else "")
                    raise ValueError(
                        f"worlds {self.names[0]!r} and {env.cfg.name!r} observe {key!r} "
                        f"with shape {shape} vs {shapes[key][0]}: a mix needs one "
                        f"observation shape{hint}")
        self._shapes = first
        self.offsets = np.cumsum([0, *(e.num_envs for e in self.envs)])
        self.num_envs = int(self.offsets[-1])
        self.num_actions = self.envs[0].num_actions
        self.cfg = self.envs[0].cfg
        self.world = self.envs[0].world

    def observation_shapes(self) -> dict[str, tuple[tuple[int, ...], Any]]:
        return dict(self._shapes)

    def _parts(self, x: np.ndarray) -> list[np.ndarray]:
        return [x[self.offsets[k]:self.offsets[k + 1]] for k in range(len(self.envs))]

    def _concat(self, obs: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        return {k: np.concatenate([o[k] for o in obs]) for k in obs[0]}

    def reset(self, seed: int | None = None, seeds: np.ndarray | list[int] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """A new episode in every env; ``seeds`` (B,) are split among the sub-batches in
        order (``seed``: seeds ``seed, seed+1, ...``)."""
        if seeds is None:
            if seed is None:
                seed = int(np.random.SeedSequence().generate_state(1, np.uint32)[0])
            seeds = np.arange(self.num_envs, dtype=np.int64) + int(seed)
        seeds = np.asarray(seeds, np.int64)
        if seeds.shape != (self.num_envs,):
            raise ValueError(f"seeds must have shape ({self.num_envs},), got {seeds.shape}")
        results = [env.reset(seeds=s) for env, s in zip(self.envs, self._parts(seeds),
                                                         strict=True)]
        info = {"seeds": seeds.copy(),
                "fallbacks": {k: np.concatenate([i["fallbacks"][k] for _, i in results])
                              for k in results[0][1]["fallbacks"]}}
        return self._concat([o for o, _ in results]), info

    def reset_envs(self, mask: np.ndarray, seeds: np.ndarray) -> dict[str, np.ndarray]:
        mask, seeds = reset_arrays(self.num_envs, mask, seeds)
        return self._concat([env.reset_envs(m, s) for env, m, s in zip(
            self.envs, self._parts(mask), self._parts(seeds), strict=True)])

    def step(self, actions: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                  np.ndarray, np.ndarray, dict[str, Any]]:
        """One action per env of the mix: (obs, reward, terminated, truncated, info) as a
        single env's, with each episode record's ``env`` the mix's index and its
        ``scenario`` named."""
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {actions.shape}")
        results = [env.step(a) for env, a in zip(self.envs, self._parts(actions), strict=True)]
        obs = self._concat([r[0] for r in results])
        reward, term, trunc = (np.concatenate([r[i] for r in results]) for i in (1, 2, 3))
        infos = [r[4] for r in results]
        info: dict[str, Any] = {
            "reward_terms": {k: np.concatenate([i["reward_terms"][k] for i in infos])
                             for k in infos[0]["reward_terms"]},
            "done": np.concatenate([i["done"] for i in infos]),
            "episodes": [],
        }
        for k, i in enumerate(infos):
            for rec in i["episodes"]:
                info["episodes"].append({**rec, "env": int(rec["env"]) + int(self.offsets[k]),
                                         "scenario": self.names[k]})
        if any("final_obs" in i for i in infos):
            # a sub-batch where nothing ended: its final observation is its observation
            info["final_obs"] = self._concat([i.get("final_obs", r[0])
                                              for i, r in zip(infos, results, strict=True)])
        return obs, reward, term, trunc, info
