"""BatchedNavEnv invariants: determinism, masks, collisions, reward timing, bookkeeping."""

import math

import numpy as np
import pytest

from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.geometry import cast_ray, obstacle_distance, wall_distance
from heightnav.sim.state import FALLBACK_NAMES


def _run(env, actions):
    traj = []
    for a in actions:
        obs, rew, term, trunc, info = env.step(a)
        traj.append((env.state.pos.copy(), obs["point_cloud"].copy(), obs["humans"].copy(),
                     rew.copy()))
    return traj


def test_same_seed_same_episode_bit_for_bit_whatever_batch_and_order():
    steps = 60
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 9, size=(steps, 4))
    big = BatchedNavEnv("train", num_envs=4, autoreset=False)
    big.reset(seeds=[11, 12, 13, 14])
    ref = [big.step(acts[t]) for t in range(steps) if not big.state.outcome.any()]
    n = len(ref)
    # the same episodes one by one, and in reverse env order
    for env_index, seed in enumerate([11, 12, 13, 14]):
        one = BatchedNavEnv("train", num_envs=1, autoreset=False)
        obs, _ = one.reset(seeds=[seed])
        for t in range(n):
            obs, rew, *_ = one.step(acts[t, env_index:env_index + 1])
            assert np.array_equal(obs["point_cloud"][0], ref[t][0]["point_cloud"][env_index])
            assert np.array_equal(obs["humans"][0], ref[t][0]["humans"][env_index])
            assert rew[0] == ref[t][1][env_index]
    rev = BatchedNavEnv("train", num_envs=4, autoreset=False)
    rev.reset(seeds=[14, 13, 12, 11])
    for t in range(n):
        obs, rew, *_ = rev.step(acts[t, ::-1])
        assert np.array_equal(obs["robot"], ref[t][0]["robot"][::-1])
        assert np.array_equal(rew, ref[t][1][::-1])


def test_different_seeds_differ():
    a = BatchedNavEnv("train", num_envs=2)
    obs, _ = a.reset(seeds=[1, 2])
    assert not np.array_equal(obs["point_cloud"][0], obs["point_cloud"][1])


def test_human_set_is_sorted_masked_and_padding_is_zero():
    env = BatchedNavEnv("more_crowded", num_envs=32)
    obs, _ = env.reset(seed=5)
    for _ in range(20):
        obs, *_ = env.step(np.full(32, 4))
        d = np.linalg.norm(obs["humans"][..., :2], axis=-1)
        mask = obs["human_mask"]
        for b in range(32):
            k = mask[b].sum()
            assert mask[b, :k].all() and not mask[b, k:].any()  # visible first
            assert np.all(np.diff(d[b, :k]) >= -1e-6)  # nearest first
            assert np.all(obs["humans"][b, k:] == 0)
            assert k == env.detected[b].sum() <= env.state.active[b, :-1].sum()


def test_detection_respects_fov_and_range():
    env = BatchedNavEnv("more_crowded", num_envs=16,
                        overrides={"sensors.detection_fov": 120.0,
                                   "sensors.detection_range_min": 1.0,
                                   "sensors.detection_range_max": 5.0})
    obs, _ = env.reset(seed=3)
    theta = obs["robot"][:, 4]
    rel = obs["humans"][..., :2]
    d = np.linalg.norm(rel, axis=-1)
    ang = np.arctan2(rel[..., 1], rel[..., 0]) - theta[:, None]
    ang = np.abs(np.arctan2(np.sin(ang), np.cos(ang)))
    m = obs["human_mask"]
    assert m.any()
    assert np.all(d[m] >= 1.0 - 1e-5) and np.all(d[m] <= 5.0 + 1e-5)
    assert np.all(ang[m] <= math.radians(60) + 1e-5)


def test_occluded_humans_are_not_detected():
    env = BatchedNavEnv("train", num_envs=64)
    obs, _ = env.reset(seed=0)
    s = env.state
    H = env.max_humans
    checked = 0
    for b in range(64):
        r = s.pos[b, H]
        for i in range(H):
            if not s.active[b, i]:
                continue
            # a human whose centre, and both sides, are behind an obstacle edge is hidden
            rel = s.pos[b, i] - r
            dist = np.linalg.norm(rel)
            hidden = True
            for off in (-0.28, 0.0, 0.28):
                perp = np.array([-rel[1], rel[0]]) / dist
                target = s.pos[b, i] + off * perp
                dvec = (target - r) / np.linalg.norm(target - r)
                hit_d, _ = cast_ray(r[0], r[1], dvec[0], dvec[1], s.verts[b], s.nxt[b],
                                    s.n_verts[b], s.pos[b], 0.0, np.zeros(H + 1, bool), 0,
                                    25.0)
                if hit_d > np.linalg.norm(target - r):
                    hidden = False
            if hidden:
                checked += 1
                assert not env.detected[b, i]
    assert checked > 0


def test_no_human_penetrates_obstacles_over_long_runs():
    env = BatchedNavEnv("more_constrained", num_envs=32)
    env.reset(seed=100)
    s = env.state
    H = env.max_humans
    hr = env.cfg.humans.radius
    worst = -np.inf  # largest (body radius - clearance); > 0 would be penetration
    for _ in range(1500):
        env.step(np.full(32, 4))  # robot keeps still-ish, humans roam
        for b in range(32):
            for i in range(H):
                if s.active[b, i]:
                    d = obstacle_distance(s.pos[b, i, 0], s.pos[b, i, 1], s.rects[b],
                                          s.n_rects[b])
                    w = wall_distance(s.pos[b, i, 0], s.pos[b, i, 1], env.params.half)
                    worst = max(worst, hr - min(d, w))
    print(f"worst human penetration into obstacles/walls: {worst * 100:.3f} cm "
          "(negative: the closest approach stayed that far outside)")
    assert worst <= 0.01


def test_reward_and_termination_use_the_state_after_the_action():
    # drive straight: the collision step must be the first one whose *new* pose touches
    env = BatchedNavEnv("less_crowded", num_envs=64, autoreset=False,
                        overrides={"humans.count_max": 0, "humans.static_max": 0})
    env.reset(seed=7)
    s = env.state
    H = env.max_humans
    rr = env.cfg.robot.radius
    seen = 0
    # without autoreset a finished env may not be stepped again, so the loop runs until
    # the first episodes end and checks every env at every step up to and including it
    while not s.outcome.any():
        prev_goal = env.state.prev_goal_dist.copy()
        obs, rew, term, trunc, info = env.step(np.full(64, 7))  # accelerate forward
        for b in range(64):
            p = s.pos[b, H]
            clear = min(obstacle_distance(p[0], p[1], s.rects[b], s.n_rects[b]),
                        wall_distance(p[0], p[1], env.params.half)) - rr
            if term[b] and s.outcome[b] in (3, 4):
                assert clear <= 0
                assert info["reward_terms"]["collision"][b] == -20.0
                seen += 1
            elif not term[b]:
                assert clear > 0
                d_goal = np.linalg.norm(s.goal[b, H] - p)
                if clear >= 0.25 and not trunc[b]:
                    assert math.isclose(info["reward_terms"]["progress"][b],
                                        4 * (prev_goal[b] - d_goal), abs_tol=1e-9)
    assert seen > 0


def test_episode_records_and_path_length_without_reset_jump():
    env = BatchedNavEnv("train", num_envs=16)
    env.reset(seed=0)
    s = env.state
    H = env.max_humans
    last = s.pos[:, H].copy()
    acc = np.zeros(16)
    records = []
    rng = np.random.default_rng(1)
    for _ in range(300):
        obs, rew, term, trunc, info = env.step(rng.integers(0, 9, 16))
        now_before_reset = info.get("final_obs", obs)["robot"][:, :2].astype(np.float64)
        acc += np.linalg.norm(now_before_reset - last, axis=1)
        for rec in info["episodes"]:
            b = rec["env"]
            assert abs(rec["path_length"] - acc[b]) < 1e-3
            assert rec["steps"] >= 1 and rec["nav_time"] == pytest.approx(rec["steps"] * 0.1)
            assert set(rec["fallbacks"]) == set(FALLBACK_NAMES)
            records.append(rec)
            acc[b] = 0.0
        last = obs["robot"][:, :2].astype(np.float64)
        done = info["done"]
        # after autoreset the new episode starts at step 0 with fresh statistics
        assert np.all(s.step[done] == 0) and np.all(s.path_length[done] == 0)
    assert len(records) > 10
    outcomes = {r["outcome"] for r in records}
    assert outcomes <= {"success", "collision_human", "collision_obstacle", "collision_wall",
                        "timeout"}


def test_timeout_at_max_steps():
    env = BatchedNavEnv("train", num_envs=4, overrides={"world.max_steps": 5,
                                                        "humans.count_min": 0,
                                                        "humans.count_max": 0,
                                                        "humans.static_max": 0})
    env.reset(seed=0)
    for _t in range(5):
        obs, rew, term, trunc, info = env.step(np.full(4, 4))  # stand still
    assert trunc.all() and not term.any()
    assert [r["outcome"] for r in info["episodes"]] == ["timeout"] * 4


def test_fallbacks_are_counted_not_looped():
    env = BatchedNavEnv("train", num_envs=8, overrides={
        "world.arena_size": 8.0, "humans.circle_radius": 3.0, "obstacles.count_min": 14,
        "obstacles.count_max": 14, "obstacles.size_mean": 1.6, "obstacles.size_std": 0.2,
        "robot.min_crossed_obstacles": 6})
    env.reset(seed=0)
    fb = env.fallbacks()
    assert fb["obstacle_gap_relaxed"].sum() > 0
    assert fb["robot_rule_dropped"].sum() > 0


def test_crossing_rule_is_met_when_possible():
    env = BatchedNavEnv("train", num_envs=32, overrides={"robot.min_crossed_obstacles": 2})
    env.reset(seed=0)
    from heightnav.sim.geometry import segment_hits_rect

    s = env.state
    H = env.max_humans
    for b in range(32):
        if env.fallbacks()["robot_rule_dropped"][b]:
            continue
        a, g = s.pos[b, H], s.goal[b, H]
        n = sum(segment_hits_rect(*a, *g, *s.rects[b, k]) for k in range(s.n_rects[b]))
        assert n >= 2
        assert 5.0 <= np.linalg.norm(g - a) <= 6.0


def test_robot_kinematics_and_action_limits():
    env = BatchedNavEnv("train", num_envs=1, overrides={"humans.count_min": 0,
                                                        "humans.count_max": 0,
                                                        "humans.static_max": 0},
                        autoreset=False)
    env.reset(seed=1)
    for _ in range(20):
        obs, *_ = env.step(np.array([8]))  # +dv, +dw
    assert obs["robot"][0, 5] == pytest.approx(0.5)  # clipped at max speed
    assert obs["robot"][0, 6] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        env.step(np.array([9]))
    with pytest.raises(ValueError):
        env.step(np.array([0, 1]))


def test_reference_options_and_bicycle_model_run():
    for over in ({"robot.wheel_noise_std": 0.15, "robot.start_delay_steps": 2},
                 {"robot.kinematics": "bicycle", "robot.command_delay_steps": 3},
                 {"reward.variant": "reference", "reward.goal_radius": 0.3}):
        env = BatchedNavEnv("train", num_envs=4, overrides=over)
        env.reset(seed=0)
        p0 = env.state.pos[:, -1].copy()
        for _ in range(10):
            env.step(np.full(4, 7))
        assert np.all(np.isfinite(env.state.pos))
        assert not np.allclose(env.state.pos[:, -1], p0)
    # start delay: the robot does not move in the first steps
    env = BatchedNavEnv("train", num_envs=1, overrides={"robot.start_delay_steps": 2})
    env.reset(seed=0)
    p0 = env.state.pos[0, -1].copy()
    env.step(np.array([7]))
    env.step(np.array([7]))
    assert np.array_equal(env.state.pos[0, -1], p0)


def test_optional_observation_modes():
    env = BatchedNavEnv("train", num_envs=4, overrides={
        "sensors.lidar_with_humans": True, "sensors.obstacle_circles": True,
        "sensors.obstacle_edges": True, "sensors.occupancy_grid": True})
    obs, _ = env.reset(seed=0)
    assert np.all(obs["lidar"] <= obs["point_cloud"] + 1e-6)  # humans only shorten rays
    assert obs["obstacle_circle_mask"].any() and obs["obstacle_edge_mask"].any()
    assert obs["human_grid"].shape == (4, 32, 32)
    assert obs["human_grid"].sum() > 0 or not obs["human_mask"].any()
    base = BatchedNavEnv("train", num_envs=4)
    assert "lidar" not in base.reset(seed=0)[0]


def test_reactive_fraction_and_robot_visibility_masks():
    env = BatchedNavEnv("more_crowded", num_envs=256)
    env.reset(seed=0)
    s = env.state
    H = env.max_humans
    dyn = s.compute[:, :H]
    frac = s.reactive[:, :H][dyn].mean()
    assert 0.15 < frac < 0.25  # 20% of dynamic humans react to the robot
    # reactive humans see the robot (agent H), the others ignore it; nobody ignores humans
    assert np.array_equal(s.ignore[:, :H, H][dyn], ~s.reactive[:, :H][dyn])
    assert not s.ignore[:, :H, :H].any()
    static = s.active[:, :H] & ~s.compute[:, :H]
    assert static.any()
    pos0 = s.pos[:, :H].copy()
    for _ in range(5):
        env.step(np.full(256, 4))
    still = static & (s.step[:, None] == 5)
    assert np.array_equal(s.pos[:, :H][still], pos0[still])  # static humans never move


def test_humans_get_new_goals_on_arrival_and_when_stuck():
    over = {"humans.count_min": 1, "humans.count_max": 1, "humans.static_max": 0,
            "obstacles.count_min": 0, "obstacles.count_max": 0}
    env = BatchedNavEnv("train", num_envs=1, overrides=over, autoreset=False)
    env.reset(seed=4)
    s = env.state
    # arrival: put the goal right next to the human
    s.goal[0, 0] = s.pos[0, 0] + np.array([0.05, 0.0])
    old = s.goal[0, 0].copy()
    env.step(np.array([4]))
    assert not np.allclose(s.goal[0, 0], old)
    # stuck: the human cannot move (max speed 0) -> new goal at the next check
    env.reset(seed=5)
    s.max_speed[0, 0] = 0.0
    old = s.goal[0, 0].copy()
    changed_at = None
    for t in range(1, 40):
        env.step(np.array([4]))
        if not np.allclose(s.goal[0, 0], old):
            changed_at = t
            break
    assert changed_at == env.cfg.humans.stuck_window  # first check with a full window
