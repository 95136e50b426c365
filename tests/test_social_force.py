"""Social-force humans: the kernel against a direct re-statement of the model, the
relaxation law, avoidance, the per-human mix, and ORCA-only worlds left unchanged."""

import math

import numpy as np
import pytest

from heightnav.config import ConfigError, load_scenario
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.social_force import social_force_batch

SF = {"humans.social_force_fraction": 1.0}


def _reference_velocity(S, cfg, b, i):
    """Helbing's social force for human i, written from the model's definition with
    numpy (no shared code with the kernel): driving term, anisotropic exponential agent
    repulsion, exponential repulsion from each rectangle's nearest point and each wall."""
    sf, hr, rr = cfg.humans.social_force, cfg.humans.radius, cfg.robot.radius
    H = S.pos.shape[1] - 1
    p, v, pref = S.pos[b, i], S.vel[b, i], S.pref[b, i]
    force = (pref - v) / sf.relaxation_time
    for j in range(H + 1):
        if j == i or not S.active[b, j] or S.ignore[b, i, j]:
            continue
        diff = p - S.pos[b, j]
        d = np.linalg.norm(diff)
        n = diff / d
        w = 1.0
        if np.linalg.norm(pref) > 1e-12:
            cos_phi = float(-n @ pref / np.linalg.norm(pref))
            w = sf.anisotropy + (1 - sf.anisotropy) * (1 + cos_phi) / 2
        force = force + sf.agent_strength * math.exp(
            (hr + (rr if j == H else hr) - d) / sf.agent_range) * w * n
    for cx, cy, hw, hh, ang in S.rects[b, :S.n_rects[b]]:
        rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        local = rot.T @ (p - [cx, cy])
        nearest = rot @ np.clip(local, [-hw, -hh], [hw, hh]) + [cx, cy]
        d = np.linalg.norm(p - nearest)
        if d > 0:
            force = force + sf.obstacle_strength * math.exp(
                (hr - d) / sf.obstacle_range) * (p - nearest) / d
    half = cfg.world.arena_size / 2
    for axis in (0, 1):
        for wall in (half, -half):
            d = abs(wall - p[axis])
            push = np.zeros(2)
            push[axis] = -np.sign(wall)
            force = force + sf.obstacle_strength * math.exp((hr - d) / sf.obstacle_range) * push
    new = v + force * cfg.world.time_step
    speed = np.linalg.norm(new)
    return new * min(1.0, S.max_speed[b, i] / speed) if speed > 0 else new


@pytest.mark.parametrize("scenario", ["train", "hallway", "more_constrained"])
def test_kernel_equals_the_model_written_out(scenario):
    env = BatchedNavEnv(scenario, 6, overrides={**SF, "humans.reactive_fraction": 0.5})
    env.reset(seed=3)
    S, rng = env.state, np.random.default_rng(0)
    # arbitrary current and preferred velocities (the step sets pref from the goals)
    S.vel[:, :-1] = rng.uniform(-0.6, 0.6, S.vel[:, :-1].shape)
    S.pref[:, :-1] = rng.uniform(-0.6, 0.6, S.pref[:, :-1].shape)
    assert S.social_force[S.compute].all() and S.compute.any()
    assert (~S.ignore[:, :-1, -1]).any() and S.ignore[:, :-1, -1][S.compute[:, :-1]].any()
    new_vel = S.vel.copy()
    social_force_batch(S, env.params, new_vel)
    checked = 0
    for b in range(env.num_envs):
        for i in np.flatnonzero(S.compute[b, :-1]):
            expected = _reference_velocity(S, env.cfg, b, i)
            np.testing.assert_allclose(new_vel[b, i], expected, rtol=1e-9, atol=1e-12)
            checked += 1
        # static humans and the robot are not moved by the model
        keep = ~S.compute[b]
        np.testing.assert_array_equal(new_vel[b, keep], S.vel[b, keep])
    assert checked >= 8


def _lone_human(extra=None):
    """One social-force human in the middle of an empty arena, walking along +x."""
    env = BatchedNavEnv("train", 1, autoreset=False, overrides={
        **SF, "humans.count_min": 1, "humans.count_max": 1, "humans.static_max": 0,
        "obstacles.count_min": 0, "obstacles.count_max": 0, **(extra or {})})
    env.reset(seed=0)
    S = env.state
    S.pos[0, 0] = (-1.5, 0.0)  # walls >= 4.5 m away: their push is < 1e-7 m/s per step
    S.goal[0, 0] = (4.5, 0.0)
    S.vel[0, 0] = 0.0
    S.pos[0, -1] = (0.0, -5.5)  # the robot, far away
    S.ignore[0, 0, -1] = True
    return env


def test_a_lone_human_relaxes_to_its_preferred_velocity_with_tau():
    env = _lone_human()
    S, cfg = env.state, env.cfg
    v0, dt, tau = S.max_speed[0, 0], cfg.world.time_step, cfg.humans.social_force.relaxation_time
    speeds = []
    for _ in range(6):
        env.step(np.array([4]))  # the robot keeps still
        speeds.append(np.linalg.norm(S.vel[0, 0]))
    k = np.arange(1, 7)
    # v_k = v0 (1 - (1 - dt / tau)^k): the driving term alone, walls metres away
    np.testing.assert_allclose(speeds, v0 * (1 - (1 - dt / tau) ** k), rtol=1e-6)
    assert abs(S.vel[0, 0, 1]) < 1e-9  # straight at the goal


def test_two_humans_walking_at_each_other_step_aside_without_touching():
    env = BatchedNavEnv("train", 1, autoreset=False, overrides={
        **SF, "humans.count_min": 2, "humans.count_max": 2, "humans.static_max": 0,
        "obstacles.count_min": 0, "obstacles.count_max": 0})
    env.reset(seed=0)
    S = env.state
    # 0.5 m apart sideways (an exactly head-on pair stalls, as circular social forces do;
    # the stuck rule then gives them new goals)
    S.pos[0, 0], S.goal[0, 0] = (-3.0, 0.25), (4.0, 0.25)
    S.pos[0, 1], S.goal[0, 1] = (3.0, -0.25), (-4.0, -0.25)
    S.max_speed[0, :2] = 0.5
    S.vel[0, :2] = 0.0
    S.pos[0, -1] = (0.0, -5.5)
    S.ignore[0, :2, -1] = True
    closest = np.inf
    for _ in range(100):
        env.step(np.array([4]))
        closest = min(closest, np.linalg.norm(S.pos[0, 0] - S.pos[0, 1]))
    assert closest > 2 * env.cfg.humans.radius  # they pass, bodies apart
    assert S.pos[0, 0, 0] > 0.5 and S.pos[0, 1, 0] < -0.5  # and go on past each other
    assert S.pos[0, 0, 1] > 0.25 and S.pos[0, 1, 1] < -0.25  # each stepped to its side


def test_the_mix_is_per_human_seeded_and_orca_only_worlds_are_unchanged():
    base = BatchedNavEnv("train", 32)
    same = BatchedNavEnv("train", 32, overrides={"humans.social_force_fraction": 0.0})
    mixed = [BatchedNavEnv("train", 32, overrides={"humans.social_force_fraction": 0.5})
             for _ in range(2)]
    runs = []
    for env in (base, same, *mixed):
        env.reset(seed=11)
        rng = np.random.default_rng(1)
        for _ in range(30):
            env.step(rng.integers(0, 9, env.num_envs))
        runs.append(env.state.pos.copy())
    np.testing.assert_array_equal(runs[0], runs[1])  # fraction 0: no draw, same world
    np.testing.assert_array_equal(runs[2], runs[3])  # same seed, same mixed crowd
    dynamic = mixed[0].state.compute[:, :-1]
    share = mixed[0].state.social_force[:, :-1][dynamic].mean()
    assert 0.35 < share < 0.65
    assert not mixed[0].state.social_force[:, :-1][~dynamic].any()


def test_bad_social_force_settings_name_the_field():
    with pytest.raises(ConfigError, match="humans.social_force_fraction"):
        load_scenario("train", ["humans.social_force_fraction=1.5"])
    with pytest.raises(ConfigError, match="humans.social_force.relaxation_time"):
        load_scenario("train", ["humans.social_force.relaxation_time=0"])
    with pytest.raises(ConfigError, match="humans.social_force.anisotropy"):
        load_scenario("train", ["humans.social_force.anisotropy=2"])
