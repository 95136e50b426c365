"""An upper bound on the success any policy can reach among replayed people.

Recorded people do not react to the robot, so an episode's people are known in advance:
the recording's rows from the episode's start row on. Whether *any* robot motion reaches
the goal without touching anybody is then a reachability question in space and time,
answered here on a grid, optimistically at every approximation, so that "infeasible"
is certain and "feasible" may not be:

- the robot is holonomic, may move ``max_speed * time_step`` along each axis per step
  (8-connected cells of that side: diagonal moves are faster than the robot), and has no
  acceleration limit, wheel limit or command delay (only the start delay: it stands
  still for ``robot.start_delay_steps`` steps, as the simulator has it);
- a cell is blocked only when all of it is within contact distance of a person (robot
  and human radii) or outside the arena's free band; the goal counts as reached from any
  cell that comes within ``goal_radius`` of it, before that step's collisions are tested
  (the simulator tests the goal first too).

An episode the simulator's robot succeeds in is always feasible here
(``tests/test_replay_bound.py`` checks it on a trained policy's episodes), so the
feasible share is an upper bound on the success rate of every policy for this robot on
those episodes. ``dev/replay_bound.py`` writes the table.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _dilate(reach: np.ndarray) -> np.ndarray:
    """Cells within one 8-connected move of a reachable one."""
    out = reach.copy()
    out[1:] |= reach[:-1]
    out[:-1] |= reach[1:]
    rows = out.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


def feasible(people: np.ndarray, present: np.ndarray, start: np.ndarray, goal: np.ndarray,
             *, step_length: float, half: float, robot_radius: float, contact: float,
             goal_radius: float, frozen_steps: int = 0) -> bool:
    """Whether a robot moving at most ``step_length`` per axis and step can go from
    ``start`` to within ``goal_radius`` of ``goal`` while staying more than ``contact``
    (m, centre to centre) from every present person and ``robot_radius`` inside the
    arena [-half, half]^2. ``people`` (T + 1, N, 2) and ``present`` (T + 1, N): where the
    people are after each of the episode's T steps (row 0: at the start)."""
    if step_length <= 0:
        raise ValueError(f"step_length={step_length}: must be > 0")
    cell = step_length
    n = max(1, math.ceil(2 * half / cell))
    centres = -half + (np.arange(n) + 0.5) * cell
    slack = cell * math.sqrt(0.5)  # a cell's half diagonal: the optimistic margin
    band = half - robot_radius + 0.5 * cell
    inside = np.abs(centres) < band
    free_band = inside[:, None] & inside[None, :]
    gx, gy = goal
    near_goal = ((centres[:, None] - gx) ** 2 + (centres[None, :] - gy) ** 2
                 <= (goal_radius + slack) ** 2)
    if math.hypot(start[0] - gx, start[1] - gy) <= goal_radius:
        return True
    reach = np.zeros((n, n), bool)
    i, j = (int(min(n - 1, max(0, (c + half) // cell))) for c in start)
    reach[i, j] = True
    blocked_within = contact - slack
    stamp = int(math.ceil(max(blocked_within, 0.0) / cell)) + 1
    for k in range(1, people.shape[0]):
        if k > frozen_steps:
            reach = _dilate(reach)
        if (reach & near_goal).any():
            return True
        reach &= free_band
        if blocked_within > 0:
            for x, y in people[k][present[k]]:
                ci, cj = int((x + half) // cell), int((y + half) // cell)
                lo_i, hi_i = max(0, ci - stamp), min(n, ci + stamp + 1)
                lo_j, hi_j = max(0, cj - stamp), min(n, cj + stamp + 1)
                if lo_i >= hi_i or lo_j >= hi_j:
                    continue
                dx = centres[lo_i:hi_i, None] - x
                dy = centres[None, lo_j:hi_j] - y
                reach[lo_i:hi_i, lo_j:hi_j] &= dx * dx + dy * dy > blocked_within ** 2
        if not reach.any():
            return False
    return False


def episode_people(env: Any, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Env ``b``'s recorded people over its whole episode, right after its reset:
    positions (T + 1, N, 2) and presence (T + 1, N), T = ``world.max_steps``."""
    s = env.state
    if not env.cfg.humans.replay.scenes:
        raise ValueError(f"scenario {env.cfg.name!r} replays no recording: the bound "
                         "holds for recorded (non-reactive) people only")
    if int(s.n_rects[b]) > 0 or env.cfg.map.file:
        raise ValueError(f"scenario {env.cfg.name!r}: static obstacles are not modelled "
                         "by the replay bound")
    table = env.replay
    row0 = int(s.replay_row[b])
    rows = slice(row0, row0 + env.cfg.world.max_steps + 1)
    keep = s.replay_keep[b, :table.present.shape[1]]
    return table.xy[rows], table.present[rows] & keep[None, :]


def success_bound(scenario: str, seeds: list[int], overrides: list[str] | None = None,
                  num_envs: int = 50) -> np.ndarray:
    """Per seed, whether the episode of ``scenario`` from that seed is feasible."""
    from ..sim.env import BatchedNavEnv
    from ..sim.world import build_world

    world = build_world(scenario, overrides or [])
    cfg, r = world.cfg, world.robot
    env = BatchedNavEnv(world, num_envs=num_envs)
    out = []
    h = env.state.pos.shape[1] - 1
    for first in range(0, len(seeds), num_envs):
        chunk = list(seeds[first:first + num_envs])
        padded = chunk + [chunk[-1]] * (num_envs - len(chunk))
        env.reset(seeds=np.array(padded, np.int64))
        for b in range(len(chunk)):
            people, present = episode_people(env, b)
            out.append(feasible(
                people, present, env.state.pos[b, h].copy(), env.state.goal[b, h].copy(),
                step_length=r.max_speed * cfg.world.time_step, half=world.arena_half,
                robot_radius=r.radius, contact=r.radius + cfg.humans.radius,
                goal_radius=r.goal_radius, frozen_steps=cfg.robot.start_delay_steps))
    return np.array(out, bool)
