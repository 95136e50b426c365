"""Seeded episodes: any :class:`~heightnav.core.protocols.VectorEnv` driven by any
:class:`~heightnav.core.protocols.Policy` through a fixed list of episode seeds.

Each env takes the next unused seed when its episode ends; when the list is used up
the env keeps running on a throw-away seed whose episode is not recorded, so results
are a function of (scenario, seeds, policy) only: the same for every batch size.
``heightnav.policies.episodes.run_episodes`` builds the env and the policy's driver for
a scenario and calls :func:`run_seeded`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .protocols import Policy, VectorEnv

FILLER_SEED_BASE = 9_000_000_000_000
"""Seeds of the unrecorded episodes: never a train, validation or test seed
(:mod:`heightnav.seeds`)."""


def run_seeded(env: VectorEnv, policy: Policy, seeds: Sequence[int],
               on_episode: Callable[[dict[str, Any]], None] | None = None,
               on_start: Callable[[int, int], None] | None = None,
               allow_interrupt: bool = False) -> list[dict[str, Any]]:
    """The episode records of ``seeds`` (in seed order, each seed once) of ``policy``
    stepping ``env`` (not auto-resetting). ``on_start(b, seed)`` is called when env ``b``
    starts a wanted seed's episode, ``on_episode(record)`` when one ends. With
    ``allow_interrupt``, Ctrl-C returns the episodes finished so far."""
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    n = env.num_envs
    wanted = set(seeds)
    queue = list(dict.fromkeys(seeds))
    filler = FILLER_SEED_BASE
    current = np.empty(n, np.int64)
    for b in range(n):
        if queue:
            current[b] = queue.pop(0)
        else:
            current[b], filler = filler, filler + 1
    obs, _ = env.reset(seeds=current)
    started = set()

    def announce(envs: Any) -> None:
        for b in envs:
            seed = int(current[b])
            if on_start is not None and seed in wanted and seed not in started:
                started.add(seed)
                on_start(int(b), seed)

    announce(range(n))
    state = policy.initial_state(n)
    start = np.ones(n, np.bool_)
    records: dict[int, dict[str, Any]] = {}
    try:
        while len(records) < len(wanted):
            actions, state = policy.act(obs, state, start)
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
                    current[b], filler = filler, filler + 1
            obs = env.reset_envs(done, current)
            announce(np.flatnonzero(done))
    except KeyboardInterrupt:
        if not allow_interrupt:
            raise
        print(f"\ninterrupted: keeping the {len(records)} finished episodes")
    return [records[s] for s in seeds if s in records]
