"""DRL-VO as Xie and Dames define it (issue 42's faithful row): the forward-only robot,
the velocity channels of the pedestrian map, the velocity-obstacle heading reward, and a
trained network keeping its robot and inputs wherever it runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from heightnav.config import ConfigError, ScenarioConfig
from heightnav.policies import make
from heightnav.policies.astar import PlannerObservations
from heightnav.policies.base import obs_to_tensors
from heightnav.policies.numpy_nets import numpy_network
from heightnav.policies.spec import kept_settings
from heightnav.policies.vo_heading import (
    ANGLE_THRESHOLD,
    CANDIDATE_HEADINGS,
    MAX_RANGE,
    free_heading,
    heading_reward,
)
from heightnav.sim.actions import apply_action, nearest_actions
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.sensors import _human_grid
from heightnav.sim.world import build_world

FAITHFUL = ["robot.reverse=false", "sensors.grid_velocity=true",
            "reward.vo_heading_reward=0.6", "sensors.lidar_with_humans=true",
            "sensors.occupancy_grid=true"]


def test_forward_only_clips_the_speed_at_zero_and_nothing_else():
    slow = 2  # action 2: dv = -1, dw = +1
    assert apply_action(0.0, 0.0, slow, 0.05, 0.1, 0.5, 1.0) == (-0.05, 0.1)
    assert apply_action(0.0, 0.0, slow, 0.05, 0.1, 0.5, 1.0, True) == (0.0, 0.1)
    assert apply_action(0.3, 0.0, slow, 0.05, 0.1, 0.5, 1.0, True) == pytest.approx((0.25, 0.1))


def test_the_planners_action_choice_needs_no_forward_only_argument():
    """nearest_actions ignores the reverse limit; on a forward-only robot the action it
    picks executes exactly as the best action under the limit would (the clipped "slow
    down" equals "keep" at v = 0 and wins ties by its lower index)."""
    rng = np.random.default_rng(2)
    lim = (0.05, 0.1, 0.5, 1.0)
    v = np.round(rng.uniform(0.0, 0.5, 400) / 0.05) * 0.05
    v[:100] = 0.0
    w = np.round(rng.uniform(-1.0, 1.0, 400) / 0.1) * 0.1
    v_des, w_des = rng.uniform(-0.5, 0.5, 400), rng.uniform(-1.0, 1.0, 400)
    chosen = nearest_actions(v_des, w_des, v, w, *lim)
    for b in range(400):
        got = apply_action(v[b], w[b], chosen[b], *lim, True)
        costs = [((nv - v_des[b]) / 0.5) ** 2 + ((nw - w_des[b]) / 1.0) ** 2
                 for nv, nw in (apply_action(v[b], w[b], a, *lim, True) for a in range(9))]
        best = apply_action(v[b], w[b], int(np.argmin(costs)), *lim, True)
        assert got == pytest.approx(best, abs=1e-12)


@pytest.mark.parametrize("reverse", [True, False])
def test_the_simulated_robot_reverses_only_when_allowed(reverse):
    env = BatchedNavEnv(build_world("train", [f"robot.reverse={reverse}"]), 8, autoreset=True)
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    lowest = 0.0
    for _ in range(120):
        obs, *_ = env.step(rng.choice([0, 1, 2], size=8))  # mostly slowing down
        lowest = min(lowest, float(obs["robot"][:, 5].min()))
    assert (lowest < -0.1) if reverse else (lowest == 0.0)


def test_grid_velocity_needs_the_grid():
    with pytest.raises(ConfigError, match="grid_velocity"):
        build_world("train", ["sensors.grid_velocity=true"])


def test_the_velocity_channels_hold_the_person_velocity_in_the_robot_frame():
    g, res = 8, 0.25
    out = np.zeros((3 * g, g))
    # robot heading +y; a person 0.5 m ahead of it (world +y) walking world +x (= right)
    humans = np.array([[0.0, 0.5, 0.4, 0.0], [9.0, 9.0, 1.0, 1.0]])
    _human_grid(humans, np.array([True, False]), math.pi / 2, 0.1, res, out)
    occ, fwd, left = out[:g], out[g:2 * g], out[2 * g:]
    cells = occ > 0
    assert cells.any() and cells[6, 4]  # row = forward: 0.5 m / 0.25 + 4 = row 6
    np.testing.assert_allclose(fwd[cells], 0.0, atol=1e-12)
    np.testing.assert_allclose(left[cells], -0.4)  # walking to the robot's right
    assert not fwd[~cells].any() and not left[~cells].any()
    plain = np.zeros((g, g))
    _human_grid(humans, np.array([True, False]), math.pi / 2, 0.1, res, plain)
    np.testing.assert_array_equal(plain, occ)  # the occupancy channel as without velocity


def _brute_free_heading(rel_pos, vel, mask, speed, preferred, cone):
    """The rule written per candidate and person, for parity."""
    out = []
    for b in range(len(speed)):
        if not mask[b].any():
            out.append(preferred[b])
            continue
        best, best_err = math.pi / 2, math.inf
        for k in range(CANDIDATE_HEADINGS):
            th = (k - CANDIDATE_HEADINGS // 2) * (2 * math.pi / CANDIDATE_HEADINGS)
            free = True
            for i in range(mask.shape[1]):
                d = math.hypot(*rel_pos[b, i])
                if not mask[b, i] or d > MAX_RANGE:
                    continue
                rx = speed[b] * math.cos(th) - vel[b, i, 0]
                ry = speed[b] * math.sin(th) - vel[b, i, 1]
                if math.hypot(rx, ry) <= 1e-9:
                    continue
                half = math.asin(cone / d) if d > cone else math.pi / 2
                off = math.atan2(ry, rx) - math.atan2(rel_pos[b, i, 1], rel_pos[b, i, 0])
                if abs((off + math.pi) % (2 * math.pi) - math.pi) <= half:
                    free = False
                    break
            err = abs((th - preferred[b] + math.pi) % (2 * math.pi) - math.pi)
            if free and err < best_err:
                best, best_err = th, err
        out.append(best)
    return np.array(out)


def test_free_heading_equals_the_rule_written_out():
    rng = np.random.default_rng(7)
    b, m = 64, 6
    rel_pos = rng.uniform(-6, 6, (b, m, 2))
    rel_pos[:4, 0] = [[0.2, 0.1], [0.0, 0.5], [7.5, 0.0], [2.0, 0.0]]  # inside R; beyond 7 m
    vel = rng.uniform(-1, 1, (b, m, 2))
    mask = rng.random((b, m)) < 0.6
    mask[4] = False  # nobody detected: the sub-goal's direction
    speed = rng.uniform(0, 0.5, b)
    preferred = rng.uniform(-np.pi, np.pi, b)
    got = free_heading(rel_pos, vel, mask, speed, preferred, 0.6)
    np.testing.assert_allclose(got, _brute_free_heading(rel_pos, vel, mask, speed, preferred,
                                                        0.6), atol=1e-12)
    assert got[4] == preferred[4]


def test_a_person_ahead_turns_the_free_direction_aside():
    rel_pos = np.array([[[2.0, 0.0]]])
    still = np.zeros((1, 1, 2))
    d = free_heading(rel_pos, still, np.ones((1, 1), bool), np.array([0.5]), np.zeros(1), 0.6)
    half = math.asin(0.6 / 2.0)
    step = 2 * math.pi / CANDIDATE_HEADINGS
    assert abs(d[0]) == pytest.approx(math.ceil(half / step) * step)
    # the same person walking away faster than the robot blocks nothing ahead
    away = np.array([[[1.0, 0.0]]])
    assert free_heading(rel_pos, away, np.ones((1, 1), bool), np.array([0.5]),
                        np.zeros(1), 0.6)[0] == 0.0


def test_the_cone_test_wraps_at_pi():
    """A person right behind (bearing just under pi) blocks the heading -pi, whose
    motion points at it from the other side of the branch cut."""
    rel_pos = np.array([[[-2.0, 0.01]]])
    d = free_heading(rel_pos, np.zeros((1, 1, 2)), np.ones((1, 1), bool), np.array([0.5]),
                     np.array([np.pi]), 0.6)
    assert abs(abs(d[0]) - np.pi) > 0.3  # turned aside, not straight at the person


def test_heading_reward_is_highest_facing_a_free_subgoal():
    robot = np.array([[0.0, 0.0, 5.0, 0.0, 0.0, 0.3, 0.0],
                      [0.0, 0.0, 5.0, 0.0, math.pi, 0.3, 0.0]])  # facing away from it
    humans, mask = np.zeros((2, 3, 4)), np.zeros((2, 3), bool)
    sub = np.array([[1.0, 0.0], [1.0, 0.0]])
    r = heading_reward(robot, humans, mask, sub, 0.2, 0.6)
    assert r[0] == pytest.approx(0.6 * ANGLE_THRESHOLD)
    assert r[1] == pytest.approx(0.6 * (ANGLE_THRESHOLD - math.pi))


def test_the_env_pays_the_heading_reward_only_when_asked():
    """Two worlds alike but for the weight: the rewards differ by exactly the heading
    reward of the step's observation (a not-ended env's)."""
    net = make("drl_vo", scenario=build_world("train", FAITHFUL))
    rewards = {}
    for weight in (0.0, 0.6):
        world = build_world("train", [*FAITHFUL[:2], f"reward.vo_heading_reward={weight}",
                                      *FAITHFUL[3:]])
        env = PlannerObservations.for_policy(BatchedNavEnv(world, 4, autoreset=True), net)
        env.reset(seed=11)
        obs, r, term, trunc, _ = env.step(np.full(4, 7))
        rewards[weight] = r
    assert not (term | trunc).any()
    want = heading_reward(obs["robot"], obs["humans"], obs["human_mask"], obs["subgoal"],
                          world.cfg.robot.radius, 0.6)
    np.testing.assert_allclose(rewards[0.6] - rewards[0.0], want, rtol=1e-6, atol=1e-6)
    assert np.abs(want).max() > 0


def test_the_faithful_network_reads_three_channels_on_both_runtimes():
    torch.manual_seed(0)
    world = build_world("train", FAITHFUL)
    net = make("drl_vo", scenario=world).eval()
    assert net.grid_cnn[0].in_channels == 3
    weights = {k: v.numpy() for k, v in net.state_dict().items()}
    runtime = numpy_network("drl_vo", weights, {}, world.cfg)
    env = PlannerObservations.for_policy(BatchedNavEnv(world, 4, autoreset=True), net)
    obs, _ = env.reset(seed=5)
    for _ in range(5):
        obs, *_ = env.step(np.full(4, 7))
    start = np.zeros(4, bool)
    with torch.no_grad():
        ref = net(obs_to_tensors(obs, net.obs_keys), net.initial_state(4), torch.as_tensor(start))
    out = runtime.step(obs, runtime.initial_state(4), start)
    np.testing.assert_allclose(out.logits, ref.logits.numpy(), rtol=1e-5, atol=1e-5)
    assert np.abs(obs["human_grid"][:, 1:]).max() > 0  # somebody walked in the grid


def test_a_trained_network_keeps_its_robot_and_channels():
    trained = build_world("train", FAITHFUL).cfg
    kept = kept_settings(trained)
    assert "robot.reverse=False" in kept and "sensors.grid_velocity=True" in kept
    assert kept_settings(ScenarioConfig()) == []
    world = build_world("more_crowded", [*kept, "sensors.occupancy_grid=true"])
    assert world.robot.reverse is False
