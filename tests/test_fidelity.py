"""The faithful benchmark world: the TurtleBot wheel model and the world distribution
of the authors' simulator, each checked against hand computations or an independent
sampler written here from the reference's rules (shared/reference/FIDELITY.md)."""

import math

import numpy as np
import pytest

from heightnav.config import load_scenario
from heightnav.sim.dynamics import wheel_limited
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.world import build_world

R_WHEEL, TRACK, WHEEL_MAX = 0.035, 0.23, 11.5
UP, TURN_LEFT, TURN_RIGHT, KEEP = 7, 5, 3, 4  # action = 3 * (dv + 1) + (dw + 1)


def ks_statistic(a, b):
    """Two-sample Kolmogorov-Smirnov statistic (sup distance of the empirical CDFs)."""
    a, b = np.sort(a), np.sort(b)
    grid = np.concatenate([a, b])
    cdf_a = np.searchsorted(a, grid, side="right") / len(a)
    cdf_b = np.searchsorted(b, grid, side="right") / len(b)
    return float(np.abs(cdf_a - cdf_b).max())


def ks_critical(n, m, alpha=0.001):
    """Asymptotic critical value of the two-sample KS statistic at level alpha."""
    c = math.sqrt(-0.5 * math.log(alpha / 2))
    return c * math.sqrt((n + m) / (n * m))


# ------------------------------------------------------------------ wheel model


def test_wheel_limits_hand_computed():
    # full speed backwards + full right turn: right wheel saturates at -11.5 rad/s
    left = (-0.5 + 0.115 * 1.0) / R_WHEEL  # -11.0 rad/s, inside the limit
    v, w = wheel_limited(-0.5, -1.0, R_WHEEL, TRACK, WHEEL_MAX)
    assert v == pytest.approx(R_WHEEL * (left - 11.5) / 2) and v == pytest.approx(-0.39375)
    assert w == pytest.approx(R_WHEEL * (-11.5 - left) / TRACK)
    assert w == pytest.approx(-0.0760869565)
    # pure rotation: wheels at -+3.29 rad/s, nothing clipped
    assert wheel_limited(0.0, 1.0, R_WHEEL, TRACK, WHEEL_MAX) == pytest.approx((0.0, 1.0))
    # the clip boundary |v| + 0.115 |w| = 0.4025 m/s: on it unchanged, beyond it clipped
    on = (0.4025 - 0.115 * 0.5, 0.5)
    assert wheel_limited(*on, R_WHEEL, TRACK, WHEEL_MAX) == pytest.approx(on)
    assert wheel_limited(0.5, 0.0, R_WHEEL, TRACK, WHEEL_MAX) == pytest.approx((0.4025, 0.0))
    assert wheel_limited(0.45, 0.5, R_WHEEL, TRACK, WHEEL_MAX)[0] < 0.45
    # no limit: the ideal command
    assert wheel_limited(0.5, 1.0, R_WHEEL, TRACK, 0.0) == (0.5, 1.0)


def _exact_robot(extra=None):
    over = {"robot.wheel_noise_std": 0.0, "robot.start_delay_steps": 0,
            "robot.command_delay_steps": 0, "humans.count_min": 0, "humans.count_max": 0,
            "humans.static_max": 0, "obstacles.count_min": 0, "obstacles.count_max": 0,
            **(extra or {})}
    env = BatchedNavEnv("train", 1, overrides=over, autoreset=False)
    env.reset(seed=3)
    return env


def test_executed_motion_obeys_the_wheels():
    env = _exact_robot()
    s = env.state
    for _ in range(10):  # commanded v -> 0.5 m/s, w stays 0
        env.step(np.array([UP]))
    assert s.v[0] == pytest.approx(0.5)
    before = env.robot_position[0].copy()
    env.step(np.array([KEEP]))
    assert s.exec_vw[0] == pytest.approx((0.4025, 0.0))
    assert np.linalg.norm(env.robot_position[0] - before) == pytest.approx(0.04025)
    for _ in range(10):  # full turn at full speed: w almost lost
        env.step(np.array([8]))  # dv +1, dw +1
    assert s.w[0] == pytest.approx(1.0)
    v, w = s.exec_vw[0]
    assert v == pytest.approx(0.5 * R_WHEEL * (11.5 + (0.5 - 0.115) / R_WHEEL))
    assert w == pytest.approx(R_WHEEL * (11.5 - (0.5 - 0.115) / R_WHEEL) / TRACK)
    # the ideal unicycle executes the command as it is
    ideal = _exact_robot({"robot.kinematics": "unicycle"})
    for _ in range(10):
        ideal.step(np.array([8]))
    assert ideal.state.exec_vw[0] == pytest.approx((0.5, 1.0))


def test_wheel_noise_statistics():
    b = 400
    over = {"robot.start_delay_steps": 0, "robot.command_delay_steps": 0,
            "humans.count_min": 0, "humans.count_max": 0, "humans.static_max": 0,
            "obstacles.count_min": 0, "obstacles.count_max": 0}
    env = BatchedNavEnv("train", b, overrides=over, autoreset=False)
    env.reset(seed=11)
    for _ in range(4):  # commanded v = 0.2 m/s, w = 0
        env.step(np.full(b, UP))
    vs, ws = [], []
    for _ in range(20):
        env.step(np.full(b, KEEP))
        vs.append(env.state.exec_vw[:, 0].copy())
        ws.append(env.state.exec_vw[:, 1].copy())
    vs, ws = np.concatenate(vs), np.concatenate(ws)
    rim = R_WHEEL * 0.15  # N(0, 0.15) rad/s on each wheel
    assert vs.mean() == pytest.approx(0.2, abs=3 * rim / math.sqrt(len(vs)) + 1e-12)
    assert vs.std() == pytest.approx(rim / math.sqrt(2), rel=0.05)
    assert ws.std() == pytest.approx(rim * math.sqrt(2) / TRACK, rel=0.05)
    assert abs(np.corrcoef(vs, ws)[0, 1]) < 0.05  # left + right and right - left


@pytest.mark.parametrize("v, w", [(0.2, 0.3), (0.2, -0.3), (0.2, 0.5), (-0.3, 1.0),
                                  (0.0, 0.8)])
def test_bicycle_model_follows_the_hand_computed_arc(v, w):
    """The bicycle realises w by a steering angle atan(w L / v), clipped to
    +-max_steering (w = v tan(steer) / L), cannot turn standing still, and moves on the
    exact arc of radius v / w: hand-computed poses after 30 steps."""
    env = _exact_robot({"robot.kinematics": "bicycle"})
    s, r = env.state, env.cfg.robot
    s.pos[0, -1], s.theta[0] = (0.0, 0.0), 0.0
    s.v[0], s.w[0] = v, w
    if v == 0:
        w_exec = 0.0
    else:
        steer = max(-r.max_steering, min(r.max_steering, math.atan(w * r.wheelbase / v)))
        w_exec = v * math.tan(steer) / r.wheelbase
    steps = 30
    for _ in range(steps):
        env.step(np.array([KEEP]))
        assert tuple(env.state.exec_vw[0]) == pytest.approx((v, w_exec), abs=1e-12)
    if abs(w) == 0.5 or abs(w) == 1.0:
        assert abs(w_exec) < abs(w) - 0.05  # these commands hit the steering limit
    t = steps * env.cfg.world.time_step
    if w_exec == 0:
        want = (v * t, 0.0, 0.0)
    else:
        want = (v / w_exec * math.sin(w_exec * t), v / w_exec * (1 - math.cos(w_exec * t)),
                math.atan2(math.sin(w_exec * t), math.cos(w_exec * t)))
    got = (*env.robot_position[0], s.theta[0])
    assert got == pytest.approx(want, abs=1e-9)


def test_start_delay_and_command_delay():
    env = _exact_robot({"robot.start_delay_steps": 2, "robot.command_delay_steps": 1})
    start = env.robot_position[0].copy()
    for _ in range(2):
        env.step(np.array([UP]))
        assert np.array_equal(env.robot_position[0], start)
        assert tuple(env.state.exec_vw[0]) == (0.0, 0.0)
    env.step(np.array([UP]))  # commands so far 0.05, 0.10, 0.15: executes step 2's 0.10
    assert env.state.v[0] == pytest.approx(0.15)
    assert env.state.exec_vw[0, 0] == pytest.approx(0.10)
    env.step(np.array([KEEP]))
    assert env.state.exec_vw[0, 0] == pytest.approx(0.15)


def test_observation_delay_reports_the_pose_of_the_step_before():
    env = _exact_robot({"robot.observation_delay_steps": 1})
    poses = [np.r_[env.robot_position[0], env.state.theta[0]]]
    obs_poses = []
    for a in (UP, UP, 8, 8, UP, 8):
        obs, *_ = env.step(np.array([a]))
        poses.append(np.r_[env.robot_position[0], env.state.theta[0]])
        obs_poses.append(obs["robot"][0, [0, 1, 4]])
    for k, seen in enumerate(obs_poses):
        np.testing.assert_allclose(seen, poses[k], atol=1e-6)  # one step old
    assert not np.allclose(poses[-1], poses[-2])


# ------------------------------------------------------------------ world distribution


def _worlds(scenario, n, overrides=None, seed=0):
    env = BatchedNavEnv(scenario, n, overrides=overrides, autoreset=False)
    env.reset(seed=seed)
    return env


def test_robot_start_and_goal_follow_the_reference_box():
    n = 3000
    env = _worlds("train", n, {"obstacles.count_min": 0, "obstacles.count_max": 0})
    s = env.state
    start, goal = s.pos[:, -1], s.goal[:, -1]
    dist = np.linalg.norm(goal - start, axis=1)
    assert np.all(np.abs(start) <= 4.0) and np.all(np.abs(goal) <= 4.0)
    assert np.all((dist >= 5.0) & (dist <= 6.0))
    # the reference's rule, sampled independently: both uniform in the box, redrawn
    # until 5-6 m apart
    rng = np.random.default_rng(1)
    ref_start, ref_dist = [], []
    while len(ref_start) < n:
        p, q = rng.uniform(-4, 4, 2), rng.uniform(-4, 4, 2)
        d = np.linalg.norm(p - q)
        if 5.0 <= d <= 6.0:
            ref_start.append(p)
            ref_dist.append(d)
    ref_start = np.array(ref_start)
    crit = ks_critical(n, n)
    assert ks_statistic(dist, np.array(ref_dist)) < crit
    assert ks_statistic(np.abs(start[:, 0]), np.abs(ref_start[:, 0])) < crit
    assert ks_statistic(np.linalg.norm(start, axis=1), np.linalg.norm(ref_start, axis=1)) < crit
    # the old rule (start anywhere, goal in a random direction) is told apart
    old = _worlds("train", n, {"obstacles.count_min": 0, "obstacles.count_max": 0,
                               "robot.start_goal_box": 0.0})
    old_start = old.state.pos[:, -1]
    assert ks_statistic(np.linalg.norm(old_start, axis=1),
                        np.linalg.norm(ref_start, axis=1)) > crit


def test_human_counts_are_dynamic_plus_static():
    n = 4000
    env = _worlds("train", n)
    s = env.state
    h = s.pos.shape[1] - 1
    assert h == 11 and env.world.max_humans == 11
    dynamic = s.compute[:, :h].sum(1)
    static = (s.active[:, :h] & ~s.compute[:, :h]).sum(1)
    assert env.fallbacks()["humans_dropped"].sum() == 0
    # independent: 5-9 dynamic and 0-2 static, uniform and independent
    for values, support in ((dynamic, range(5, 10)), (static, range(3))):
        freq = np.array([(values == k).mean() for k in support])
        assert freq.sum() == 1.0
        np.testing.assert_allclose(freq, 1 / len(support), atol=4 * math.sqrt(0.25 / n))
    joint = np.corrcoef(dynamic, static)[0, 1]
    assert abs(joint) < 0.06


def _reference_humans(rng, robot, goal, n_dyn, n_static):
    """The reference's human placement in an arena without obstacles: start on the 4 m
    circle plus U(-2, 2) per axis, goal = -start, redrawn until inside the walls, 3 m
    (dynamic) / 1.5 m (static) from the robot, clear of the robot's goal and of the
    others; static humans likewise on the circle."""
    lim = 6.0 - 0.3 - 0.05
    placed, kinds = [], []
    for k in range(n_dyn + n_static):
        dynamic = k < n_dyn
        while True:
            ang = rng.uniform(-math.pi, math.pi)
            p = 4.0 * np.array([math.cos(ang), math.sin(ang)]) + rng.uniform(-2, 2, 2)
            if np.any(np.abs(p) > lim):  # outside the walls (so is the mirrored goal)
                continue
            if np.linalg.norm(p - robot) < (3.0 if dynamic else 1.5):
                continue
            if np.linalg.norm(p - goal) < 0.8:
                continue
            if any(np.linalg.norm(p - q) < 0.65 for q in placed):
                continue
            break
        placed.append(p)
        kinds.append(dynamic)
    return np.array(placed), np.array(kinds)


def test_human_starts_match_an_independent_sampler():
    n = 1500
    env = _worlds("train", n, {"obstacles.count_min": 0, "obstacles.count_max": 0})
    s = env.state
    h = s.pos.shape[1] - 1
    robot = s.pos[:, h]
    ours_r, ours_d, ref_r, ref_d = [], [], [], []
    rng = np.random.default_rng(5)
    for b in range(n):
        act = s.active[b, :h]
        dyn = s.compute[b, :h]
        pos = s.pos[b, :h]
        d_robot = np.linalg.norm(pos[act] - robot[b], axis=1)
        assert np.all(d_robot[dyn[act]] >= 3.0 - 1e-9) and np.all(d_robot >= 1.5 - 1e-9)
        # goals of dynamic humans mirror their starts
        np.testing.assert_array_equal(s.goal[b, :h][dyn], -pos[dyn])
        ours_r.extend(np.linalg.norm(pos[act], axis=1))
        ours_d.extend(d_robot)
        ref, _ = _reference_humans(rng, robot[b], s.goal[b, h], int(dyn.sum()),
                                   int((act & ~dyn).sum()))
        ref_r.extend(np.linalg.norm(ref, axis=1))
        ref_d.extend(np.linalg.norm(ref - robot[b], axis=1))
    crit = ks_critical(len(ours_r), len(ref_r))
    assert ks_statistic(np.array(ours_r), np.array(ref_r)) < crit
    assert ks_statistic(np.array(ours_d), np.array(ref_d)) < crit
    # the old rule (+-0.5 m on the circle, static anywhere) is told apart
    old = _worlds("train", 400, {"obstacles.count_min": 0, "obstacles.count_max": 0,
                                 "humans.circle_noise": 0.5, "humans.static_on_circle": False})
    os_ = old.state
    old_r = np.linalg.norm(os_.pos[:, :h][os_.active[:, :h]], axis=1)
    assert ks_statistic(old_r, np.array(ref_r)) > ks_critical(len(old_r), len(ref_r))


def test_obstacle_centres_follow_the_lower_left_corner_rule():
    n = 4000
    env = _worlds("train", n, {"obstacles.count_min": 1, "obstacles.count_max": 1})
    rect = env.state.rects[:, 0]
    assert np.all(env.state.n_rects == 1)
    lower_left = rect[:, 0] - rect[:, 2]
    assert lower_left.min() >= -5.5 and lower_left.max() <= 3.5
    # independent: corner U(-5.5, 3.5), width clip(N(1, 0.6), 0.1, 5): centre = corner + w/2
    rng = np.random.default_rng(2)
    width = np.clip(rng.normal(1.0, 0.6, n), 0.1, 5.0)
    ref_cx = rng.uniform(-5.5, 3.5, n) + width / 2
    assert ks_statistic(rect[:, 0], ref_cx) < ks_critical(n, n)
    assert ks_statistic(2 * rect[:, 2], width) < ks_critical(n, n)
    # the mean centre sits left of and below the arena's centre, as in the reference
    assert rect[:, 0].mean() < -0.3 and rect[:, 1].mean() < -0.3
    inside = _worlds("train", n, {"obstacles.count_min": 1, "obstacles.count_max": 1,
                                  "obstacles.placement": "inside"})
    assert ks_statistic(inside.state.rects[:, 0, 0], ref_cx) > ks_critical(n, n)


def test_more_constrained_gap_and_counts():
    env = _worlds("more_constrained", 300)
    s = env.state
    assert env.cfg.obstacles.min_gap == 0.5
    counts = s.n_rects
    assert counts.min() >= 13 - env.fallbacks()["obstacles_dropped"].max()
    assert counts.max() <= 17
    # axis-aligned rectangles keep the 0.5 m gap unless the gap was relaxed (counted)
    relaxed = env.fallbacks()["obstacle_gap_relaxed"] > 0
    for b in np.flatnonzero(~relaxed)[:100]:
        r = s.rects[b, :counts[b]]
        for i in range(len(r)):
            for j in range(i):
                gx = abs(r[i, 0] - r[j, 0]) - r[i, 2] - r[j, 2]
                gy = abs(r[i, 1] - r[j, 1]) - r[i, 3] - r[j, 3]
                assert max(gx, gy) >= 0.5 - 1e-9


def test_table_scenarios_share_the_faithful_world():
    base = load_scenario("train")
    for name, dyn, obst in (("less_crowded", (0, 4), (8, 12)),
                            ("more_crowded", (10, 14), (8, 12)),
                            ("less_constrained", (5, 9), (3, 7)),
                            ("more_constrained", (5, 9), (13, 17))):
        cfg = load_scenario(name)
        assert (cfg.humans.count_min, cfg.humans.count_max) == dyn
        assert (cfg.obstacles.count_min, cfg.obstacles.count_max) == obst
        assert (cfg.humans.static_min, cfg.humans.static_max) == (0, 2)
        assert cfg.humans.static_added and cfg.robot == base.robot
        assert cfg.reward == base.reward and cfg.goal_radius == 0.3
    assert base.robot.kinematics == "diff_drive" and base.reward.reverse_scale == 0.1
    assert build_world(base).max_humans == 11 and build_world("more_crowded").max_humans == 16


def test_reverse_penalty_and_reverse_fraction():
    env = _exact_robot({"world.max_steps": 20})
    rewards, terms = [], []
    for _ in range(20):
        obs, r, term, trunc, info = env.step(np.array([1]))  # dv -1: reverse
        rewards.append(r[0])
        terms.append(info["reward_terms"]["reverse"][0])
    v = -0.05 * np.minimum(np.arange(1, 21), 10)
    np.testing.assert_allclose(terms, 0.1 * v)
    record = info["episodes"][0]
    assert record["reverse_fraction"] == 1.0
    fwd = _exact_robot({"world.max_steps": 20})
    for _ in range(20):
        *_, info = fwd.step(np.array([UP]))
    assert info["episodes"][0]["reverse_fraction"] == 0.0
