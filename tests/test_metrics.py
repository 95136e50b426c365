"""Episode metrics against hand-computed trajectories."""

import math

import numpy as np
import pytest
from worlds import custom_world

from heightnav.core.metrics import spl_term, summarize
from heightnav.sim.env import BatchedNavEnv

ACCELERATE = 2 * 3 + 1  # dv = +1, dw = 0
HOLD = 1 * 3 + 1  # dv = 0, dw = 0


def _drive(env, action, limit=500):
    for _ in range(limit):
        _, _, term, trunc, info = env.step(np.array([action]))
        if term[0] or trunc[0]:
            return info["episodes"][0]
    raise AssertionError("episode did not end")


def _straight_line_positions(n_steps, dv=0.05, v_max=0.5, dt=0.1):
    x, v, xs = 0.0, 0.0, []
    for _ in range(n_steps):
        v = min(v_max, v + dv)
        x += v * dt
        xs.append(x)
    return np.array(xs)


def test_straight_line_to_the_goal():
    env = custom_world("goal_seeker", [], (-3.0, 0.0), (1.0, 0.0), 0.0)
    rec = _drive(env, ACCELERATE)
    xs = _straight_line_positions(rec["steps"])
    assert rec["outcome"] == "success"
    # success on the first step within the goal radius (robot radius 0.2)
    assert xs[-1] >= 4.0 - 0.2 > xs[-2]
    assert rec["path_length"] == pytest.approx(xs[-1], abs=1e-9)
    assert rec["nav_time"] == pytest.approx(rec["steps"] * 0.1)
    assert rec["path_irregularity"] == pytest.approx(0.0, abs=1e-12)
    assert rec["intrusion_ratio"] == 0.0 and rec["personal_space_ratio"] == 0.0
    assert spl_term({**rec, "shortest_path": 4.0}) == 1.0  # stopped short of the centre
    assert spl_term({**rec, "shortest_path": 3.0}) == pytest.approx(3.0 / xs[-1])
    # acceleration 0.5 m/s^2 for 10 steps then 0: one jerk of 5 m/s^3 over steps 2..n
    assert rec["mean_jerk"] == pytest.approx(5.0 / (rec["steps"] - 1), rel=1e-6)


def test_collision_with_a_standing_human_at_the_predicted_step():
    env = custom_world("goal_seeker", [], (-3.0, 0.0), (4.0, 0.0), 0.0,
                       human=((0.0, 0.0), (0.0, 0.0)), static_human=True)
    rec = _drive(env, ACCELERATE)
    xs = _straight_line_positions(100) - 3.0
    k = int(np.argmax(0.0 - xs < 0.3 + 0.2)) + 1  # first step with the bodies touching
    assert rec["outcome"] == "collision_human"
    assert rec["steps"] == k
    assert rec["min_human_dist"] < 0
    # inside 0.5 m from when the gap fell under 0.5, inside 0.25 m from under 0.25
    gaps = -xs[:k] - 0.5
    assert rec["personal_space_ratio"] == pytest.approx(np.sum(gaps < 0.5) / k)
    assert rec["intrusion_ratio"] == pytest.approx(np.sum(gaps < 0.25) / k)


def test_timeout_when_standing_still():
    env = custom_world("goal_seeker", [], (-3.0, 0.0), (3.0, 0.0), math.pi / 2, max_steps=20)
    rec = _drive(env, HOLD)
    assert rec["outcome"] == "timeout" and rec["steps"] == 20
    assert rec["path_length"] == 0.0 and rec["mean_jerk"] == 0.0
    s = summarize([rec])
    assert s["timeout_rate"] == 1.0 and s["spl"] == 0.0 and math.isnan(s["nav_time"])


def test_path_length_never_includes_the_reset_jump():
    env = BatchedNavEnv("train", 16)
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    records = []
    for _ in range(400):
        *_, info = env.step(rng.integers(0, 9, 16))
        records += info["episodes"]
    assert len(records) > 16
    for r in records:
        assert r["path_length"] <= r["steps"] * 0.5 * 0.1 + 1e-9


def test_wilson_interval_and_standard_error_textbook_values():
    """Wilson 95% for 8 of 10: (0.4902, 0.9433) (Wilson 1927; Newcombe 1998 table I);
    0 of 10: (0, 0.2775); the standard error uses the sample (n - 1) variance."""
    from heightnav.core.metrics import mean_and_sem, wilson_interval

    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(50, 100) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    lo, hi = wilson_interval(3, 0)
    assert math.isnan(lo) and math.isnan(hi)
    mean, sem = mean_and_sem([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5 and sem == pytest.approx(math.sqrt(5 / 3) / 2)  # s = 1.291, n = 4
    assert mean_and_sem([7.0]) == (7.0, 0.0)
