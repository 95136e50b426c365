"""Episode metrics against hand-computed trajectories."""

import math

import numpy as np
import pytest
from worlds import custom_world

from heightnav.core.metrics import AT_FAULT_SPEED, at_fault, spl_term, summarize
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
    # the robot drove into a standing person: its speed along the line at contact
    v = min(0.5, 0.05 * k)
    assert rec["contact_robot_speed"] == pytest.approx(v, abs=1e-9)
    assert rec["contact_human_speed"] == 0.0 and at_fault(rec) is True


def test_a_robot_standing_in_a_persons_way_is_hit_not_at_fault():
    # the person walks from 2 m ahead towards a goal behind the robot, which holds still
    env = custom_world("goal_seeker", [], (0.0, 0.0), (4.0, 3.0), 0.0,
                       human=((2.0, 0.0), (-4.0, 0.0)))
    rec = _drive(env, HOLD)
    assert rec["outcome"] == "collision_human" and rec["path_length"] == 0.0
    assert rec["contact_robot_speed"] == 0.0 and at_fault(rec) is False
    assert rec["contact_human_speed"] == pytest.approx(0.5, abs=1e-6)  # its pace


def test_a_robot_moving_away_and_caught_up_with_is_not_at_fault():
    # the person comes from behind at 0.5 m/s; the robot, heading away from it (theta =
    # pi: forward is -x), drives off at 0.1 m/s, slower than the person
    env = custom_world("goal_seeker", [], (0.0, 0.0), (4.0, 3.0), math.pi,
                       human=((1.2, 0.0), (-4.0, 0.0)))
    rec = None
    for step in range(200):
        # two accelerations to 0.1 m/s, then hold
        _, _, term, _, info = env.step(np.array([ACCELERATE if step < 2 else HOLD]))
        if term[0]:
            rec = info["episodes"][0]
            break
    assert rec is not None and rec["outcome"] == "collision_human"
    assert rec["contact_robot_speed"] == pytest.approx(-0.1, abs=1e-9)  # moving away
    assert rec["contact_human_speed"] == pytest.approx(0.5, abs=1e-6)
    assert at_fault(rec) is False


def test_at_fault_rule_and_rates_on_hand_made_records():
    def rec(outcome, speed=0.0):
        return {"outcome": outcome, "success": outcome == "success", "nav_time": 1.0,
                "path_length": 1.0, "return": 0.0, "contact_robot_speed": speed,
                "contact_human_speed": 0.0}

    edge = AT_FAULT_SPEED
    records = [rec("collision_human", 0.3), rec("collision_human", edge),
               rec("collision_human", -0.2), rec("collision_obstacle", 0.4), rec("success")]
    assert [at_fault(r) for r in records] == [True, False, False, None, None]
    s = summarize(records)
    assert (s["at_fault_collision_rate"], s["hit_collision_rate"]) == (0.2, 0.4)
    assert s["human_collision_rate"] == pytest.approx(
        s["at_fault_collision_rate"] + s["hit_collision_rate"])
    # records written before the contact speeds were kept: no split, never a guess
    old = [{k: v for k, v in r.items() if not k.startswith("contact")} for r in records]
    assert math.isnan(summarize(old)["at_fault_collision_rate"])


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


def test_a_robot_that_never_moves_is_never_at_fault_and_a_goal_seeker_is():
    from heightnav.policies.episodes import run_episodes
    from heightnav.policies.simple import GoalSeeker, StandStill

    env = BatchedNavEnv("train", 1)
    seeds = range(40)
    still = summarize(run_episodes(StandStill(env), "train", seeds, num_envs=20,
                                   shortest_paths=False))
    # TurtleBot wheels with noise: a standing robot creeps by ~0.005 m/s, not at fault
    assert still["human_collision_rate"] > 0.1
    assert still["at_fault_collision_rate"] == 0.0
    assert still["hit_collision_rate"] == still["human_collision_rate"]
    seeker = summarize(run_episodes(GoalSeeker(env), "train", seeds, num_envs=20,
                                    shortest_paths=False))
    # a robot that drives at its goal through the crowd does run into people (and is
    # run into: the split adds up to its human collisions)
    assert seeker["at_fault_collision_rate"] > 0.1
    assert seeker["at_fault_collision_rate"] + seeker["hit_collision_rate"] == \
        pytest.approx(seeker["human_collision_rate"])
