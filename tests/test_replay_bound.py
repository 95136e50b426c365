"""The replay bound (heightnav.eval.replay_bound): optimistic wherever it approximates,
so that a scene it calls infeasible has no collision-free path."""

from __future__ import annotations

import numpy as np
import pytest

from heightnav.eval.replay_bound import feasible, success_bound
from heightnav.policies.episodes import run_episodes
from heightnav.policies.spec import resolve
from heightnav.seeds import TEST_SEED_BASE

ARENA = dict(half=6.0, robot_radius=0.2, contact=0.5, goal_radius=0.3)


def _empty(steps: int, n: int = 1) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((steps + 1, n, 2)), np.zeros((steps + 1, n), bool)


def test_an_empty_arena_needs_the_time_to_get_there():
    start, goal = np.array([-2.5, 0.0]), np.array([2.5, 0.0])  # 5 m at 0.05 m per step
    assert not feasible(*_empty(80), start, goal, step_length=0.05, **ARENA)
    assert feasible(*_empty(120), start, goal, step_length=0.05, **ARENA)
    # frozen steps count against the time
    assert not feasible(*_empty(100), start, goal, step_length=0.05, frozen_steps=20, **ARENA)


def test_a_line_of_people_across_the_arena_blocks_and_a_gap_opens_it():
    steps = 300
    ys = np.arange(-6.0, 6.01, 0.4)
    people = np.zeros((steps + 1, len(ys), 2))
    people[:, :, 1] = ys
    present = np.ones((steps + 1, len(ys)), bool)
    start, goal = np.array([-3.0, 0.0]), np.array([3.0, 0.0])
    assert not feasible(people, present, start, goal, step_length=0.05, **ARENA)
    gap = present.copy()
    gap[:, np.abs(ys) < 0.9] = False  # nobody within 0.9 m of the centre line
    assert feasible(people, gap, start, goal, step_length=0.05, **ARENA)


def test_a_gap_just_wide_enough_for_the_robot_is_found():
    """People 0.51 m either side of the line y = 0 (contact 0.5) and a wall beyond: the
    only way through passes 0.01 m from contact, between grid cells."""
    steps = 300
    ys = np.concatenate([np.arange(0.51, 6.01, 0.4), -np.arange(0.51, 6.01, 0.4)])
    people = np.zeros((steps + 1, len(ys), 2))
    people[:, :, 1] = ys
    present = np.ones((steps + 1, len(ys)), bool)
    start, goal = np.array([-3.0, 0.0]), np.array([3.0, 0.0])
    assert feasible(people, present, start, goal, step_length=0.05, **ARENA)
    assert not feasible(people, present, start, goal, step_length=0.05,
                        **{**ARENA, "contact": 0.6})


def test_someone_walking_into_a_frozen_robot_is_unavoidable():
    steps = 200
    people = np.zeros((steps + 1, 1, 2))
    people[:, 0, 0] = np.linspace(-3.0, 7.0, steps + 1)  # 0.05 m per step through the start
    present = np.ones((steps + 1, 1), bool)
    start, goal = np.array([0.0, 0.0]), np.array([0.0, 4.0])
    assert not feasible(people, present, start, goal, step_length=0.05, frozen_steps=80,
                        **ARENA)
    assert feasible(people, present, start, goal, step_length=0.05, frozen_steps=0, **ARENA)


def test_a_collision_free_path_is_always_found():
    """Random continuous paths (each step within step_length per axis) among people kept
    just out of contact with them: the bound must call every such scene feasible."""
    rng = np.random.default_rng(5)
    step, contact = 0.05, 0.5
    for _ in range(40):
        moves = rng.uniform(-step, step, (60, 2))
        path = np.cumsum(np.vstack([rng.uniform(-2, 2, (1, 2)), moves]), axis=0)
        people = rng.uniform(-4, 4, (61, 12, 2))
        far = np.linalg.norm(people - path[:, None, :], axis=-1) > contact + 1e-9
        goal = path[-1] + rng.uniform(-0.2, 0.2, 2)
        if np.linalg.norm(goal - path[-1]) > ARENA["goal_radius"]:
            goal = path[-1]
        assert feasible(people, far, path[0], goal, step_length=step,
                        **{**ARENA, "contact": contact})


def test_every_episode_a_policy_succeeds_in_is_feasible():
    seeds = [TEST_SEED_BASE + k for k in range(30)]
    r = resolve("height", "replay_univ")
    records = run_episodes(r.policy, r.scenario, seeds, num_envs=10)
    bound = success_bound("replay_univ", seeds, num_envs=10)
    success = np.array([rec["outcome"] == "success" for rec in records])
    assert success.any() and not (success & ~bound).any()


def test_scenes_without_a_recording_are_refused():
    with pytest.raises(ValueError, match="replays no recording"):
        success_bound("train", [TEST_SEED_BASE])
