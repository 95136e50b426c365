"""Recorded people in the simulator (humans.replay): positions as recorded, interpolated
between rows, present only inside the arena, seeded, at real walking speeds."""

import random

import numpy as np
import pytest

from heightnav.config import ConfigError, load_scenario
from heightnav.crowds.table import _colour, replay_table
from heightnav.sim.env import BatchedNavEnv

STAND = 4  # the action that changes neither v nor w: the robot stays at rest

REPLAY_ONLY = {"humans.count_min": 0, "humans.count_max": 0, "humans.static_min": 0,
               "humans.static_max": 0, "obstacles.count_min": 0, "obstacles.count_max": 0}


def _write_recording(path, fps=25.0):
    """Two people 0.4 s apart per row (every 10th frame at 25 fps) for 30 s: person 1
    walks +x along y = 4 at 1 m/s from x = -8 (outside the 12 m arena until x > -5.7),
    person 2 walks -x along y = -4 at 0.5 m/s; persons 3 and 4 stand at (0, +-4.5) from
    10 s to 20 s (the rows are symmetric in y: the arena's centre, the median, has y = 0)."""
    rows = []
    for k in range(76):
        t = 0.4 * k
        rows.append((10 * k, 1, -8.0 + 1.0 * t, 4.0))
        rows.append((10 * k, 2, 6.0 - 0.5 * t, -4.0))
        if 10.0 <= t <= 20.0:
            rows.append((10 * k, 3, 0.0, 4.5))
            rows.append((10 * k, 4, 0.0, -4.5))
    path.write_text("".join(f"{f} {p} {x:.6f} {y:.6f}\n" for f, p, x, y in rows))
    return rows


def _recorded_position(rows, person, t):
    """The recording's position of ``person`` at time t (s), linearly interpolated, or
    None outside its span."""
    mine = [(f / 25.0, x, y) for f, p, x, y in rows if p == person]
    ts = np.array([m[0] for m in mine])
    if t < ts[0] - 1e-9 or t > ts[-1] + 1e-9:
        return None
    return np.array([np.interp(t, ts, [m[1] for m in mine]),
                     np.interp(t, ts, [m[2] for m in mine])])


def _replay_env(tmp_path, n_envs=4, **extra):
    rows = _write_recording(tmp_path / "walk.txt")
    overrides = {**REPLAY_ONLY, "humans.replay.files": {str(tmp_path / "walk.txt"): 25.0},
                 "world.max_steps": 120, **extra}
    return BatchedNavEnv("train", n_envs, overrides=overrides, autoreset=False), rows


def test_replayed_people_are_where_the_recording_has_them(tmp_path):
    env, rows = _replay_env(tmp_path)
    env.reset(seed=3)
    centre = env.replay.centre[0]
    half = env.cfg.world.arena_size / 2 - env.cfg.humans.radius
    s = env.state
    checked = 0
    for step in range(env.cfg.world.max_steps):
        for b in range(env.num_envs):
            t = (s.replay_row[b] + step) * env.cfg.world.time_step  # recording time
            active = s.pos[b, :-1][s.active[b, :-1]] + centre
            expected = []
            for person in (1, 2, 3, 4):
                p = _recorded_position(rows, person, t)
                if p is not None and np.all(np.abs(p - centre) <= half):
                    expected.append(p)
            assert len(active) == len(expected), (b, step, t)
            for p in expected:  # slots are arbitrary: match each person to a slot
                assert np.min(np.linalg.norm(active - p, axis=1)) < 1e-9, (b, step, t, p)
            checked += len(expected)
        env.step(np.full(env.num_envs, STAND))
        assert not np.isin(s.outcome, [2, 3, 4]).any()  # nobody walks into the resting robot
    assert checked > 500


def test_replayed_velocities_are_the_recorded_walking_speeds(tmp_path):
    env, _ = _replay_env(tmp_path, n_envs=2)
    env.reset(seed=0)
    s = env.state
    speeds = set()
    for _ in range(100):
        env.step(np.full(2, STAND))
        for b in range(2):
            v = np.linalg.norm(s.vel[b, :-1][s.active[b, :-1]], axis=1)
            speeds.update(np.round(v, 6).tolist())
    assert speeds <= {0.0, 0.5, 1.0}, speeds
    assert {0.5, 1.0} <= speeds


def test_playback_rate_slows_people_down_along_the_same_paths(tmp_path):
    _write_recording(tmp_path / "walk.txt")
    files = {str(tmp_path / "walk.txt"): 25.0}
    real = replay_table([], files, 0.1, 1.0, 12.0, 0.3)
    slow = replay_table([], files, 0.1, 0.5, 12.0, 0.3)
    assert slow.rows[0, 1] == pytest.approx(2 * real.rows[0, 1], abs=2)
    v_real = np.linalg.norm(real.vel[real.present], axis=1)
    v_slow = np.linalg.norm(slow.vel[slow.present], axis=1)
    np.testing.assert_allclose(sorted(set(np.round(v_slow, 6))), [0.0, 0.25, 0.5])
    assert sorted(set(np.round(v_real, 6))) == [0.0, 0.5, 1.0]
    # every second slow row is a real row: the same people at the same places
    n = min(len(real.xy), len(slow.xy[::2]))
    for k in range(n):
        here, there = real.xy[k][real.present[k]], slow.xy[2 * k][slow.present[2 * k]]
        assert len(here) == len(there)
        np.testing.assert_allclose(here[np.lexsort(here.T)], there[np.lexsort(there.T)],
                                   atol=1e-9)


@pytest.mark.parametrize("scene,low,high", [("eth", 1.0, 1.8), ("zara1", 0.9, 1.5),
                                            ("univ", 0.3, 0.9)])
def test_shipped_scenes_replay_at_real_walking_speeds(scene, low, high):
    """Median speed of the replayed people over many steps of 16 envs. ETH read at the
    UCY time base would give 2.4 m/s."""
    env = BatchedNavEnv(f"replay_{scene}", 16)
    env.reset(seed=0)
    s = env.state
    speeds = []
    for _ in range(60):
        env.step(np.full(16, STAND))
        speeds.append(np.linalg.norm(s.vel[:, :-1][s.active[:, :-1]], axis=1))
    median = float(np.median(np.concatenate(speeds)))
    assert low <= median <= high, (scene, median)


def test_the_robot_starts_where_nobody_walks_for_its_first_second():
    env = BatchedNavEnv("replay_univ", 64)  # the densest recording
    env.reset(seed=11)
    s, p, r = env.state, env.params, env.replay
    near = p.human_radius + p.robot_radius + p.replay_clearance
    assert not env.fallbacks()["robot_placement_failed"].any()
    for b in range(64):
        start = s.pos[b, -1]
        for k in range(p.replay_free_steps + 1):
            row = s.replay_row[b] + k
            people = r.xy[row][r.present[row]]
            assert np.all(np.linalg.norm(people - start, axis=1) >= near)
        goal = s.goal[b, -1]
        assert 5.0 <= np.linalg.norm(goal - start) <= 6.0
        # across the flow: the start-goal line is perpendicular to the walking axis
        direction = (goal - start) / np.linalg.norm(goal - start)
        assert abs(direction @ r.flow[0]) < 1e-9


@pytest.mark.parametrize("window", [[0.0, 0.6], [0.6, 1.0]])
def test_episodes_stay_inside_the_recordings_window(window):
    env = BatchedNavEnv("replay_eth", 200, overrides={"humans.replay.window": window})
    env.reset(seed=5)
    n_rows = int(env.replay.rows[0, 1])
    start = env.state.replay_row  # recording 0 starts at row 0
    end = start + env.cfg.world.max_steps
    assert start.min() >= int(window[0] * n_rows) and end.max() < int(window[1] * n_rows)
    # and the window is used, not a corner of it
    assert np.ptp(start) > 0.5 * (window[1] - window[0]) * n_rows


def test_a_replay_episode_is_a_function_of_its_seed():
    a = BatchedNavEnv("replay_zara2", 3)
    b = BatchedNavEnv("replay_zara2", 5)
    a.reset(seeds=[7, 8, 9])
    b.reset(seeds=[1, 8, 2, 3, 4])
    rng = np.random.default_rng(0)
    for _ in range(50):
        act = rng.integers(0, 9, 5)
        a.step(act[:3])  # env 1 takes the same actions in both batches
        b.step(act)
        np.testing.assert_array_equal(a.state.pos[1], b.state.pos[1])
        np.testing.assert_array_equal(a.state.active[1], b.state.active[1])
    assert a.state.replay_row[1] == b.state.replay_row[1]


def test_keep_fraction_thins_the_recorded_crowd_on_its_recorded_paths():
    n = 200
    env = BatchedNavEnv("replay_univ", n, overrides={"humans.replay.keep_fraction": 0.3})
    again = BatchedNavEnv("replay_univ", n, overrides={"humans.replay.keep_fraction": 0.3})
    env.reset(seed=21)
    again.reset(seed=21)
    s, r, p = env.state, env.replay, env.params
    keep = s.replay_keep.copy()
    np.testing.assert_array_equal(keep, again.state.replay_keep)  # drawn from the seed
    # each slot kept with probability 0.3: 200 x 61 draws, 5 sigma either way
    slots = keep.size
    assert abs(keep.sum() - 0.3 * slots) < 5 * np.sqrt(0.21 * slots)
    near = p.human_radius + p.robot_radius + p.replay_clearance
    rng = np.random.default_rng(2)
    for step in range(40):
        rows = s.replay_row + s.step
        # active exactly where the recording has somebody in a kept slot, where it has them
        np.testing.assert_array_equal(s.active[:, :-1], r.present[rows] & keep)
        act = s.active[:, :-1]
        np.testing.assert_array_equal(s.pos[:, :-1][act], r.xy[rows][act])
        if step == 0:
            for b in range(n):  # the start is free of the kept people only
                people = s.pos[b, :-1][act[b]]
                assert np.all(np.linalg.norm(people - s.pos[b, -1], axis=1) >= near)
        env.step(rng.integers(0, 9, n))
        ended = s.step == 0
        keep[ended] = s.replay_keep[ended]  # autoreset: new episodes draw again
    full = BatchedNavEnv("replay_univ", 4)
    full.reset(seed=21)
    assert full.state.replay_keep.all()


def test_interval_colouring_keeps_people_of_a_slot_apart_with_the_fewest_slots():
    rnd = random.Random(0)
    for _ in range(50):
        pieces = [(rnd.randrange(100), np.zeros((rnd.randrange(1, 30), 2)), None)
                  for _ in range(rnd.randrange(1, 40))]
        slots = _colour(pieces)
        rows = {}
        for (start, pos, _), slot in zip(pieces, slots, strict=True):
            for k in range(start, start + len(pos) + 1):  # its rows and an empty one after
                assert (k, slot) not in rows
                rows[(k, slot)] = True
        most_at_once = max(sum(start <= k <= start + len(pos) for start, pos, _ in pieces)
                           for k in range(131))
        assert max(slots) + 1 == most_at_once


@pytest.mark.parametrize("override,field", [
    ({"humans.count_max": 3}, "humans.count_max"),
    ({"obstacles.count_max": 2}, "obstacles.count_max"),
    ({"humans.replay.scenes": ["atlantis"]}, "humans.replay.scenes[0]"),
    ({"humans.replay.robot_path": "diagonal"}, "humans.replay.robot_path"),
    ({"humans.replay.playback_rate": 0.0}, "humans.replay.playback_rate"),
    ({"humans.replay.keep_fraction": 0.0}, "humans.replay.keep_fraction"),
    ({"humans.replay.keep_fraction": 1.5}, "humans.replay.keep_fraction"),
    ({"world.max_steps": 100000}, "humans.replay"),  # longer than the recording
    ({"humans.replay.window": [0.5, 0.51]}, "humans.replay"),  # a window too short
    ({"humans.replay.window": [0.6, 0.4]}, "humans.replay.window"),
    ({"robot.goal_dist_min": 11.0, "robot.goal_dist_max": 11.5}, "robot.goal_dist_max"),
])
def test_a_replay_scenario_that_cannot_work_is_refused(override, field):
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_scenario("replay_zara1", override)


def test_an_unreadable_recording_is_refused_with_its_name(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 three 4\n")
    with pytest.raises(ConfigError, match="bad.txt line 1"):
        load_scenario("train", {**REPLAY_ONLY, "humans.replay.files": {str(bad): 25.0}})
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario("train", {**REPLAY_ONLY,
                                "humans.replay.files": {str(tmp_path / "none.txt"): 25.0}})
