"""BatchedNavEnv: B crowded-and-constrained navigation environments stepped together.

Autoreset is explicit and happens in the same step ("same-step" semantics): when
env b ends at a step, that step returns ``terminated[b]`` or ``truncated[b]``, its
reward, the *first* observation of env b's next episode, and in ``info`` the
terminal observation (``info["final_obs"]``, rows where ``info["done"]``) and the
episode record (``info["episodes"]``). With ``autoreset=False`` a finished env is
left as it is (its rows keep the terminal observation) until :meth:`reset`.

Seeds: ``reset(seed=s)`` starts env b with episode seed ``s + b``; each later episode
(autoreset) takes the next unused seed ``s + B, s + B + 1, ...`` in env order.
``reset(seeds=[...])`` sets the B seeds explicitly. An episode is a pure function of
(scenario, episode seed, actions): it does not depend on B or on the other envs.
"""

from __future__ import annotations

import contextlib
import math
from typing import Any

import numpy as np
from numba import njit

from .._numba_cache import compile_notice
from ..config import ScenarioConfig
from ..maps.layout import MapLayout
from ..seeds import SEED_LIMIT
from .actions import N_ACTIONS
from .dynamics import step_dynamics
from .geometry import ray_table
from .placement import reset_envs
from .replay import ReplayArrays, replay_arrays
from .rng import seed_state
from .sensors import observe
from .state import (
    FALLBACK_NAMES,
    OUTCOME_NAMES,
    REWARD_TERMS,
    SO_CONTACT_HUMAN,
    SO_CONTACT_ROBOT,
    SO_D0,
    SO_HEAD0,
    SO_INTRUSION,
    SO_JERK,
    SO_JERK_N,
    SO_PERSONAL,
    SO_REVERSE,
    SO_ROT,
    SUCCESS,
    Params,
    State,
    allocate_state,
)
from .world import World, build_world

STEP_OK, STEP_BAD_ACTION, STEP_ENDED = range(3)


@njit(cache=True)
def _step_kernel(state_fields, params, layout, replay, actions, new_vel, rewards, terminated,
                 truncated, obs_args):
    """Check the actions, advance every env, observe: one compiled call per step.
    Returns STEP_OK, or an error code before anything changed.

    Calling a compiled function costs time per argument, far more for a named tuple
    (~10 us for State or Params) than for a plain tuple, as much as a few envs' work at
    every step: State, Params and the map layout come as plain tuples and are rebuilt
    here. (A structured array would be cheaper to pass, but its fields are memory loads
    the compiler cannot keep in registers: 19% slower steps.)"""
    S = State(*state_fields)
    P = Params(*params)
    L = MapLayout(*layout)
    R = ReplayArrays(*replay)
    for b in range(actions.shape[0]):
        if actions[b] < 0 or actions[b] >= N_ACTIONS:
            return STEP_BAD_ACTION
        if S.outcome[b] != 0:
            return STEP_ENDED
    step_dynamics(S, P, L, R, actions, new_vel, rewards, terminated, truncated)
    observe(S, P, *obs_args)
    return STEP_OK


@njit(cache=True)
def _reset_kernel(state_fields, params, layout, replay, mask, seeds, seed_rng, obs_args):
    """New episodes in the envs with ``mask``, and their first observation."""
    S = State(*state_fields)
    P = Params(*params)
    L = MapLayout(*layout)
    R = ReplayArrays(*replay)
    reset_envs(S, P, L, R, mask, seeds, seed_rng)
    observe(S, P, *obs_args)


def social_metrics(acc: np.ndarray, steps: int, path_length: float) -> dict[str, float]:
    """Episode values of the accumulators in ``State.social`` (see docs/metrics.md)."""
    n = max(steps, 1)
    extra_turn = max(0.0, acc[SO_ROT] - acc[SO_HEAD0])
    return {
        "intrusion_ratio": float(acc[SO_INTRUSION] / n),
        "personal_space_ratio": float(acc[SO_PERSONAL] / n),
        "mean_jerk": float(acc[SO_JERK] / acc[SO_JERK_N]) if acc[SO_JERK_N] else 0.0,
        "path_irregularity": float(extra_turn / path_length) if path_length > 1e-9 else 0.0,
        "start_goal_dist": float(acc[SO_D0]),
        "reverse_fraction": float(acc[SO_REVERSE] / n),
        "contact_robot_speed": float(acc[SO_CONTACT_ROBOT]),
        "contact_human_speed": float(acc[SO_CONTACT_HUMAN]),
    }


def observation_shapes(world: World) -> dict[str, tuple[tuple[int, ...], Any]]:
    """Observation key -> (per-env shape, dtype) of a world's observations."""
    s = world.cfg.sensors
    m = world.max_humans
    shapes: dict[str, tuple[tuple[int, ...], Any]] = {
        "robot": ((7,), np.float32),
        "point_cloud": ((s.num_rays,), np.float32),
        "humans": ((m, 4), np.float32),
        "human_mask": ((m,), np.bool_),
    }
    if s.lidar_with_humans:
        shapes["lidar"] = ((s.num_rays,), np.float32)
    if s.obstacle_circles:
        c = world.max_obstacle_circles
        shapes["obstacle_circles"] = ((c, 2), np.float32)
        shapes["obstacle_circle_mask"] = ((c,), np.bool_)
    if s.obstacle_edges:
        v = 4 * world.max_obstacles + 4
        shapes["obstacle_edges"] = ((v, 4), np.float32)
        shapes["obstacle_edge_mask"] = ((v,), np.bool_)
    if s.obstacle_vertices:
        shapes["obstacle_vertices"] = ((world.max_obstacles, 8), np.float32)
        shapes["obstacle_vertex_mask"] = ((world.max_obstacles,), np.bool_)
    if s.occupancy_grid:
        g = s.grid_size
        shapes["human_grid"] = ((3, g, g) if s.grid_velocity else (g, g), np.float32)
    return shapes


_NO_NOTICE = contextlib.nullcontext()


def _check_seed_range(low: int, high: int, what: str) -> None:
    if low < 0 or high >= SEED_LIMIT:
        raise ValueError(f"{what}: episode seeds must lie in [0, 2**63) (env b of a "
                         f"batch gets seed + b), got {low} .. {high}")


def reset_arrays(num_envs: int, mask: Any, seeds: Any) -> tuple[np.ndarray, np.ndarray]:
    """``reset_envs``'s mask and seeds as arrays, each of shape (num_envs,) or refused."""
    mask = np.asarray(mask, np.bool_)
    seeds = np.asarray(seeds, np.int64)
    if mask.shape != (num_envs,) or seeds.shape != (num_envs,):
        raise ValueError(f"mask and seeds must have shape ({num_envs},), got "
                         f"{mask.shape} and {seeds.shape}")
    return mask, seeds


class BatchedNavEnv:
    """``num_envs`` environments of one scenario in structure-of-arrays form.

    ``scenario``: a :class:`~heightnav.sim.world.World` (shared, not rebuilt), or a
    scenario name, YAML path or config that :func:`~heightnav.sim.world.build_world`
    compiles (with ``overrides``)."""

    def __init__(
        self,
        scenario: str | ScenarioConfig | World = "train",
        num_envs: int = 1,
        overrides: dict[str, Any] | list[str] | None = None,
        autoreset: bool = True,
    ) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs={num_envs!r}: must be >= 1")
        self.world = build_world(scenario, overrides)
        """The compiled scenario every consumer of this env reads."""
        self.cfg = self.world.cfg
        self.num_envs = int(num_envs)
        self.autoreset = autoreset
        self.params = self.world.params
        self.layout = self.world.layout
        """The map's obstacles and regions (empty arrays for the random arena)."""
        self.state: State = allocate_state(self.world, self.num_envs)
        self.num_actions = N_ACTIONS
        self.max_humans = self.world.human_capacity
        """Human slots of the simulator (the most humans an episode can hold)."""
        self.obs_shapes = observation_shapes(self.world)
        b = self.num_envs
        self._obs = {k: np.zeros((b, *shape), dtype) for k, (shape, dtype) in
                     self.obs_shapes.items()}
        # the observation kernel computes in float64 and stores straight into these
        self._empty2 = np.zeros((b, 0, 2), np.float32)
        self._empty4 = np.zeros((b, 0, 4), np.float32)
        self._empty8 = np.zeros((b, 0, 8), np.float32)
        self._emptyg = np.zeros((b, 0, 0), np.float32)
        self._emptym = np.zeros((b, 0), np.bool_)
        self._ray_table = ray_table(self.cfg.sensors.num_rays)
        self._new_vel = np.zeros_like(self.state.vel)
        self.detected = np.zeros((b, self.max_humans), np.bool_)
        """Which humans (simulator index) the current observation contains."""
        self._rewards = np.zeros(b)
        self._terminated = np.zeros(b, np.bool_)
        self._truncated = np.zeros(b, np.bool_)
        self._next_seed: int | None = None
        self._needs_reset = True
        self._called: set[str] = set()  # kernels called once (see _compile_notice)
        self._obs_args_all = self._observe_args(np.ones(b, np.bool_))
        self._state_fields = tuple(self.state)
        self._params_fields = tuple(self.params)
        self._layout_fields = tuple(self.layout)
        self.replay = self.world.replay
        """The recorded people (an empty table without ``humans.replay``)."""
        self._replay_fields = tuple(replay_arrays(self.replay, self.cfg))

    # ------------------------------------------------------------------ api

    def observation_shapes(self) -> dict[str, tuple[tuple[int, ...], Any]]:
        """Observation key -> (per-env shape, dtype)."""
        return dict(self.obs_shapes)

    def reset(self, seed: int | None = None, seeds: np.ndarray | list[int] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a new episode in every env; returns (obs, info)."""
        b = self.num_envs
        if seeds is not None:
            given = np.asarray(seeds)
            if given.dtype.kind not in "iuO" or given.shape != (b,):
                raise ValueError(f"seeds must be {b} integers, got {given.dtype} of shape "
                                 f"{given.shape}")
            # as Python ints: uint64 or huge object values must not wrap before the check
            _check_seed_range(int(given.min()), int(given.max()), "seeds")
            seeds = given.astype(np.int64)
            self._next_seed = int(seeds.max()) + 1
        else:
            if seed is None:
                seed = int(np.random.SeedSequence().generate_state(1, np.uint32)[0])
            # env b gets seed + b: the last one must be a seed too (int64 would wrap)
            _check_seed_range(int(seed), int(seed) + b - 1, f"seed={seed} with {b} envs")
            seeds = np.arange(b, dtype=np.int64) + int(seed)
            self._next_seed = int(seed) + b
        self._reset_masked(np.ones(b, np.bool_), seeds)
        return self._copy_obs(), {"seeds": seeds.copy(), "fallbacks": self.fallbacks()}

    def reset_envs(self, mask: np.ndarray, seeds: np.ndarray) -> dict[str, np.ndarray]:
        """Start new episodes only in the envs with ``mask`` (B,) from ``seeds`` (B,)."""
        mask, seeds = reset_arrays(self.num_envs, mask, seeds)
        self._reset_masked(mask, seeds)
        return self._copy_obs()

    def _reset_masked(self, mask: np.ndarray, seeds: np.ndarray) -> None:
        with self._compile_notice("reset"):
            _reset_kernel(self._state_fields, self._params_fields, self._layout_fields,
                          self._replay_fields, mask, seeds,
                          seed_state(seeds), self._observe_args(mask))
        self._needs_reset = False

    def _compile_notice(self, kernel: str):
        """Around the first call of ``kernel`` (reset or step) of this env: announced if
        it is still running after a while (numba compiling); later calls: nothing."""
        if kernel in self._called:
            return _NO_NOTICE
        self._called.add(kernel)
        return compile_notice(f"scenario {self.cfg.name!r} ({kernel})")

    def step(self, actions: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                  np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply one action per env: (obs, reward, terminated, truncated, info)."""
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {actions.shape}")
        if actions.dtype != np.int64:
            if not np.issubdtype(actions.dtype, np.integer) and not np.all(
                    np.equal(np.mod(actions, 1), 0)):
                raise ValueError(f"actions must be integers in [0, {N_ACTIONS})")
            actions = actions.astype(np.int64)
        s = self.state
        with self._compile_notice("step"):
            status = _step_kernel(self._state_fields, self._params_fields,
                                  self._layout_fields, self._replay_fields, actions,
                                  self._new_vel, self._rewards, self._terminated,
                                  self._truncated, self._obs_args_all)
        if status == STEP_BAD_ACTION:
            raise ValueError(f"actions must be in [0, {N_ACTIONS}), got {actions}")
        if status == STEP_ENDED:
            raise RuntimeError(
                f"envs {np.flatnonzero(s.outcome != 0).tolist()} ended and autoreset is off: "
                "call reset()")
        done = self._terminated | self._truncated
        info: dict[str, Any] = {
            "reward_terms": {name: s.reward_terms[:, k].copy()
                             for k, name in enumerate(REWARD_TERMS)},
            "done": done.copy(),
            "episodes": [],
        }
        if done.any():
            info["final_obs"] = self._copy_obs()
            info["episodes"] = [self.episode_record(int(b)) for b in np.flatnonzero(done)]
            if self.autoreset:
                idx = np.flatnonzero(done)
                seeds = s.seed.copy()
                seeds[idx] = self._next_seed + np.arange(len(idx))
                self._next_seed += len(idx)
                self._reset_masked(done, seeds)
        return (self._copy_obs(), self._rewards.copy(), self._terminated.copy(),
                self._truncated.copy(), info)

    # ------------------------------------------------------------------ helpers

    def episode_record(self, b: int) -> dict[str, Any]:
        """Statistics of env b's current (just finished) episode."""
        s = self.state
        outcome = int(s.outcome[b])
        min_d = float(s.min_human_dist[b])
        return {
            "env": b,
            "seed": int(s.seed[b]),
            "outcome": OUTCOME_NAMES[outcome],
            "success": outcome == SUCCESS,
            "steps": int(s.step[b]),
            "nav_time": float(s.step[b]) * self.cfg.world.time_step,
            "path_length": float(s.path_length[b]),
            "return": float(s.episode_return[b]),
            "min_human_dist": min_d if math.isfinite(min_d) else float("nan"),
            "near_human_steps": int(s.near_human_steps[b]),
            "fallbacks": {name: int(s.fallbacks[b, k]) for k, name in
                          enumerate(FALLBACK_NAMES)},
            **social_metrics(s.social[b], int(s.step[b]), float(s.path_length[b])),
        }

    def fallbacks(self) -> dict[str, np.ndarray]:
        return {name: self.state.fallbacks[:, k].copy() for k, name in
                enumerate(FALLBACK_NAMES)}

    def _observe_args(self, mask: np.ndarray) -> tuple:
        """The arguments of :func:`~heightnav.sim.sensors.observe` after (S, P)."""
        buf = self._obs
        sc = self.cfg.sensors
        return (
            self._ray_table, mask, buf["robot"],
            buf["point_cloud"], buf["humans"], buf["human_mask"], self.detected,
            buf.get("lidar", self._empty2[:, :, 0]), sc.lidar_with_humans,
            buf.get("obstacle_circles", self._empty2),
            buf.get("obstacle_circle_mask", self._emptym),
            buf.get("obstacle_edges", self._empty4),
            buf.get("obstacle_edge_mask", self._emptym),
            buf.get("obstacle_vertices", self._empty8),
            buf.get("obstacle_vertex_mask", self._emptym),
            self._grid_rows(buf), sc.grid_resolution,
        )

    def _grid_rows(self, buf: dict[str, np.ndarray]) -> np.ndarray:
        """The human grid as the kernel fills it, (B, C * G, G): a view of the
        observation's (B, G, G) or (B, 3, G, G) array."""
        grid = buf.get("human_grid")
        if grid is None:
            return self._emptyg
        return grid.reshape(grid.shape[0], -1, grid.shape[-1])

    def _observe(self, mask: np.ndarray) -> None:
        observe(self.state, self.params, *self._observe_args(mask))

    def _copy_obs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()}

    # ------------------------------------------------------------------ views

    @property
    def robot_position(self) -> np.ndarray:
        return self.state.pos[:, -1]

    @property
    def human_positions(self) -> np.ndarray:
        return self.state.pos[:, :-1]
