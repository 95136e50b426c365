"""A policy (network, NumPy runtime or planner) on seeded episodes of a scenario.

:func:`run_episodes` builds the batch of envs, binds the policy to it
(:func:`bind_to_env`), wraps it as a :class:`~heightnav.core.protocols.Policy` and runs
:func:`heightnav.core.runner.run_seeded`; each record also gets the episode's A*
start-goal length on the static map (``shortest_path``, for SPL). Evaluation, validation
during training and the benchmarks use it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..config import ScenarioConfig
from ..core.runner import run_seeded
from ..sim.env import BatchedNavEnv
from .protocol import as_policy, is_network


def bind_to_env(policy: Any, env: Any) -> Any:
    """Make ``policy`` ready to drive ``env``; returns the env to step. A network sizes its
    per-slot states for the world (DS-RNN) and gets the planner inputs it reads
    (waypoints, sub-goal) in a wrapped env; a map-based planner reads this env's
    obstacles."""
    from .astar import PlannerObservations

    if is_network(policy):
        if hasattr(policy, "fit_scenario"):
            policy.fit_scenario(env.world)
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
    """Episode records (in seed order) of ``policy`` on ``seeds`` of ``scenario``.

    ``policy`` is a network (a torch :class:`RecurrentActorCritic` or a NumPy
    runtime) or a planner callable ``policy(obs) -> actions``. ``shortest_paths`` adds
    each episode's A* start-goal length on the static map (``shortest_path``, for SPL).
    With ``allow_interrupt``, Ctrl-C returns the episodes finished so far (seed order,
    missing ones left out).
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    num_envs = max(1, min(int(num_envs), len(seeds)))
    env = BatchedNavEnv(scenario, num_envs, overrides=overrides, autoreset=False)
    stepped = bind_to_env(policy, env)
    driver = as_policy(policy, deterministic, bf16)
    shortest: dict[int, float] = {}
    on_start = None
    if shortest_paths:
        from .astar import GridPlanner

        grid = GridPlanner(env.world.arena_half, env.world.robot.radius)

        def on_start(b: int, seed: int) -> None:
            # geodesic start-goal length on the static map, for SPL
            s = env.state
            res = grid.plan(s.rects[b], int(s.n_rects[b]), tuple(s.pos[b, -1]),
                            tuple(s.goal[b, -1]))
            if res.found:
                shortest[seed] = float(np.linalg.norm(np.diff(res.points, axis=0),
                                                      axis=1).sum())

    def ended(rec: dict[str, Any]) -> None:
        if rec["seed"] in shortest:
            rec["shortest_path"] = shortest[rec["seed"]]
        if on_episode is not None:
            on_episode(rec)

    return run_seeded(stepped, driver, seeds, ended, on_start, allow_interrupt)
