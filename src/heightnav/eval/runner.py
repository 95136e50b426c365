"""Run a policy (network or planner) on a fixed list of seeded episodes, batched.

Each env takes the next unused seed when its episode ends; when the list is used up
the env keeps running on a throw-away seed whose episode is not recorded, so results
are a function of (scenario, seeds, policy) only: the same for every batch size.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..config import ScenarioConfig
from ..extras import is_torch_module
from ..sim.env import BatchedNavEnv

# seeds that never collide with train / validation / test seeds (see heightnav.config)
_FILLER_SEED_BASE = 9_000_000_000_000


class NetworkDriver:
    """Adapts a recurrent network to ``driver(obs, episode_start) -> actions``."""

    def __init__(self, net: Any, num_envs: int, deterministic: bool = True,
                 bf16: bool = False, scenario: ScenarioConfig | None = None) -> None:
        if scenario is not None and hasattr(net, "fit_scenario"):
            net.fit_scenario(scenario)  # per-slot recurrent states (DS-RNN) for this world
        self.net = net.eval()
        # the network's device (a GPU-trained one evaluates where it lives)
        self.device = next(net.parameters()).device
        self.state = net.initial_state(num_envs, self.device)
        self.deterministic = deterministic
        self.bf16 = bf16
        self.last_value = np.zeros(num_envs, np.float32)
        """The value estimates of the last call's observations (for viewers)."""

    def __call__(self, obs: dict[str, np.ndarray], episode_start: np.ndarray) -> np.ndarray:
        import torch

        from ..policies.base import obs_to_tensors

        o = obs_to_tensors(obs, self.net.obs_keys, self.device)
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            actions, _, values, self.state = self.net.act(
                o, self.state, torch.as_tensor(episode_start, device=self.device),
                self.deterministic)
        self.last_value = values.float().reshape(-1).cpu().numpy()
        return actions.cpu().numpy()


class RuntimeDriver:
    """Adapts a NumPy runtime (:mod:`heightnav.policies.numpy_nets`) to
    ``driver(obs, episode_start) -> actions``, as :class:`NetworkDriver` does a torch
    network: greedy, or sampled from ``rng`` (seed 0 unless given)."""

    def __init__(self, runtime: Any, num_envs: int, deterministic: bool = True,
                 scenario: ScenarioConfig | None = None,
                 rng: np.random.Generator | None = None) -> None:
        if scenario is not None and hasattr(runtime, "fit_scenario"):
            runtime.fit_scenario(scenario)
        self.net = runtime
        self.state = runtime.initial_state(num_envs)
        self.deterministic = deterministic
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.last_value = np.zeros(num_envs, np.float32)

    def __call__(self, obs: dict[str, np.ndarray], episode_start: np.ndarray) -> np.ndarray:
        out = self.net.step(obs, self.state, np.asarray(episode_start, bool))
        self.state = out.state
        if out.value is not None:
            self.last_value = np.asarray(out.value, np.float32).reshape(-1)
        if self.deterministic:
            return out.logits.argmax(-1)
        return sample_actions(out.logits, self.rng)


def sample_actions(logits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row, drawn from the softmax of ``logits`` (B, A)."""
    z = np.asarray(logits, np.float64)
    p = np.exp(z - z.max(-1, keepdims=True))
    cdf = np.cumsum(p / p.sum(-1, keepdims=True), axis=-1)
    u = rng.random((len(z), 1))
    return np.minimum((u > cdf).sum(-1), z.shape[-1] - 1)


def is_network(policy: Any) -> bool:
    """A learned network (torch or NumPy runtime), as opposed to a planner callable."""
    return hasattr(policy, "obs_keys") and hasattr(policy, "initial_state")


def network_driver(policy: Any, num_envs: int, deterministic: bool = True,
                   bf16: bool = False, scenario: ScenarioConfig | None = None) -> Any:
    """The driver of a network: :class:`NetworkDriver` for torch, else
    :class:`RuntimeDriver`."""
    if is_torch_module(policy):
        return NetworkDriver(policy, num_envs, deterministic, bf16, scenario=scenario)
    if bf16:
        raise ValueError("bf16: a torch network's option; the NumPy runtime runs float32")
    return RuntimeDriver(policy, num_envs, deterministic, scenario=scenario)


def run_episodes(
    policy: Any,
    scenario: str | ScenarioConfig,
    seeds: Sequence[int],
    num_envs: int = 32,
    overrides: dict[str, Any] | list[str] | None = None,
    deterministic: bool = True,
    bf16: bool = False,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
    shortest_paths: bool = True,
    allow_interrupt: bool = False,
) -> list[dict[str, Any]]:
    """Episode records (in seed order) of ``policy`` on ``seeds``.

    ``policy`` is a network (a torch :class:`RecurrentActorCritic` or a NumPy
    runtime) or a planner callable
    ``policy(obs) -> actions``. ``shortest_paths`` adds each episode's A* start-goal
    length on the static map (``shortest_path``, for SPL). With ``allow_interrupt``,
    Ctrl-C returns the episodes finished so far (seed order, missing ones left out).
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    num_envs = max(1, min(int(num_envs), len(seeds)))
    from ..policies.astar import PlannerObservations

    env = BatchedNavEnv(scenario, num_envs, overrides=overrides, autoreset=False)
    if is_network(policy):
        drive = network_driver(policy, num_envs, deterministic, bf16, scenario=env.cfg)
        env = PlannerObservations.for_policy(env, policy)  # the inputs it reads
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
    shortest: dict[int, float] = {}
    grid = None
    if shortest_paths:
        from ..policies.astar import GridPlanner

        grid = GridPlanner(env.cfg.world.arena_size / 2, env.cfg.robot.radius)

    def plan_new(envs):
        # geodesic start-goal length on the static map, for SPL
        if grid is None:
            return
        s = env.state
        for b in envs:
            seed = int(current[b])
            if seed in wanted and seed not in shortest:
                res = grid.plan(s.rects[b], int(s.n_rects[b]), tuple(s.pos[b, -1]),
                                tuple(s.goal[b, -1]))
                if res.found:
                    shortest[seed] = float(np.linalg.norm(np.diff(res.points, axis=0),
                                                          axis=1).sum())

    plan_new(range(num_envs))
    start = np.ones(num_envs, np.bool_)
    records: dict[int, dict[str, Any]] = {}
    try:
        while len(records) < len(wanted):
            actions = drive(obs, start)
            obs, _, term, trunc, info = env.step(actions)
            done = term | trunc
            start = done.copy()
            if not done.any():
                continue
            for rec in info["episodes"]:
                if rec["seed"] in wanted and rec["seed"] not in records:
                    if rec["seed"] in shortest:
                        rec["shortest_path"] = shortest[rec["seed"]]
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
            plan_new(np.flatnonzero(done))
    except KeyboardInterrupt:
        if not allow_interrupt:
            raise
        print(f"\ninterrupted: keeping the {len(records)} finished episodes")
    return [records[s] for s in seeds if s in records]
