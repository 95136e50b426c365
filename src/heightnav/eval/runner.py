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
from ..policies.protocol import as_policy, is_network
from ..sim.env import BatchedNavEnv

# seeds that never collide with train / validation / test seeds (see heightnav.config)
_FILLER_SEED_BASE = 9_000_000_000_000


def bind_to_env(policy: Any, env: Any) -> Any:
    """Make ``policy`` ready to drive ``env``; returns the env to step. A network sizes its
    per-slot states for the world (DS-RNN) and gets the planner inputs it reads
    (waypoints, sub-goal) in a wrapped env; a map-based planner reads this env's
    obstacles."""
    from ..policies.astar import PlannerObservations

    if is_network(policy):
        if hasattr(policy, "fit_scenario"):
            policy.fit_scenario(env.cfg)
        return PlannerObservations.for_policy(env, policy)
    if hasattr(policy, "bind"):
        policy.bind(env)
    return env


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
    env = BatchedNavEnv(scenario, num_envs, overrides=overrides, autoreset=False)
    env = bind_to_env(policy, env)
    driver = as_policy(policy, deterministic, bf16)
    state = driver.initial_state(num_envs)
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
            actions, state = driver.act(obs, state, start)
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
