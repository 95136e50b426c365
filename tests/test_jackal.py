"""The Jackal robot model (robot_model: jackal): command queue, acceleration limits,
spin-in-place penalty, camera field of view, unseen people stopping, the preset rules."""

import math

import numpy as np
import pytest

from heightnav.config import ROBOT_MODELS, ConfigError, load_scenario
from heightnav.sim.env import BatchedNavEnv

UP, TURN_LEFT, KEEP, DOWN_LEFT = 7, 5, 4, 2  # action = 3 * (dv + 1) + (dw + 1)
EMPTY = {"humans.count_min": 0, "humans.count_max": 0, "humans.static_max": 0,
         "humans.static_added": False, "obstacles.count_min": 0, "obstacles.count_max": 0,
         "robot_model": "jackal"}


def _env(extra=None):
    env = BatchedNavEnv("train", 1, overrides={**EMPTY, **(extra or {})}, autoreset=False)
    env.reset(seed=2)
    return env


def test_commands_take_effect_two_steps_later_as_the_authors_queue_gives():
    """The authors' deque(maxlen=3) starts [0, 0, 0]; each step appends the command and
    executes the front: the command of two steps earlier."""
    from collections import deque

    queue = deque([0.0, 0.0, 0.0], maxlen=3)
    env = _env()
    commanded = []
    for k, a in enumerate([UP, UP, UP, KEEP, KEEP, UP]):
        env.step(np.array([a]))
        commanded.append(env.state.v[0])
        queue.append(commanded[-1])
        assert env.state.exec_vw[0, 0] == pytest.approx(queue[0], abs=1e-12), k
    assert [round(v, 6) for v in commanded] == [0.05, 0.1, 0.15, 0.15, 0.15, 0.2]


def test_rotation_changes_by_the_angular_acceleration_limit():
    """acc_w_max 0.5 rad/s^2 x 0.1 s: w grows by 0.05 rad/s per step up to 1 rad/s."""
    env = _env()
    ws = []
    for _ in range(25):
        env.step(np.array([TURN_LEFT]))
        ws.append(env.state.w[0])
    want = [min(1.0, 0.05 * (k + 1)) for k in range(25)]
    assert ws == pytest.approx(want, abs=1e-9)
    np.testing.assert_allclose(np.diff(ws[:20]), 0.05, atol=1e-12)


def test_spinning_in_place_costs_the_fixed_penalty():
    env = _env()
    for _ in range(3):  # v stays 0, w grows: turning on the spot
        _, _, _, _, info = env.step(np.array([TURN_LEFT]))
        assert info["reward_terms"]["spin"][0] == pytest.approx(-0.5)
    env.step(np.array([UP]))  # now v > 0: the usual -spin_scale w^2
    _, _, _, _, info = env.step(np.array([KEEP]))
    w = env.state.w[0]
    assert w != 0 and info["reward_terms"]["spin"][0] == pytest.approx(
        -env.cfg.reward.spin_scale * w * w)
    plain = BatchedNavEnv("train", 1, overrides={**EMPTY, "robot_model": ""})
    plain.reset(seed=2)
    _, _, _, _, info = plain.step(np.array([TURN_LEFT]))
    assert info["reward_terms"]["spin"][0] == pytest.approx(-0.05 * 0.1 ** 2)


def _one_human(bearing, surface_gap, extra=None):
    """The robot at the origin facing +x; one human at ``bearing`` (rad) whose body is
    ``surface_gap`` m from the robot's, walking straight at it."""
    over = {**EMPTY, "humans.count_min": 1, "humans.count_max": 1,
            "humans.reactive_fraction": 0.0, **(extra or {})}
    env = BatchedNavEnv("train", 1, overrides=over, autoreset=False)
    env.reset(seed=3)
    s = env.state
    d = surface_gap + env.cfg.humans.radius + env.cfg.robot.radius
    s.pos[0, 1], s.theta[0], s.goal[0, 1] = (0.0, 0.0), 0.0, (5.0, 5.0)
    s.pos[0, 0] = (d * math.cos(bearing), d * math.sin(bearing))
    s.goal[0, 0] = -s.pos[0, 0] * 3  # through the robot
    return env


@pytest.mark.parametrize("bearing, gap, frozen", [
    (math.pi, 0.3, True),              # behind the robot, close: stands still
    (math.pi, 0.5, False),             # behind but farther than 0.4 m: walks
    (0.0, 0.3, False),                 # in front (in the camera's view): walks
    (math.radians(56), 0.3, True),     # just outside the 110 degree field of view
    (math.radians(54), 0.3, False),    # just inside
])
def test_unseen_people_near_the_robot_stand_still(bearing, gap, frozen):
    env = _one_human(bearing, gap)
    p0 = env.state.pos[0, 0].copy()
    env.step(np.array([KEEP]))
    moved = np.linalg.norm(env.state.pos[0, 0] - p0)
    assert (moved == 0.0) == frozen, moved
    if frozen:
        assert np.all(env.state.vel[0, 0] == 0.0)


def test_detection_field_of_view_boundary():
    """The camera's 110 degrees: a human at 54.9 degrees is detected, at 55.1 not."""
    for deg, seen in ((54.9, True), (55.1, False), (-54.9, True), (-55.1, False)):
        env = _one_human(math.radians(deg), 2.0)
        env._observe(np.ones(1, bool))
        assert bool(env.detected[0, 0]) == seen, deg


def test_reactive_people_give_the_robot_twice_its_radius():
    env = _env()
    s, cfg = env.state, env.cfg
    H = env.max_humans
    assert s.radius[0, H] == pytest.approx(2 * 0.3 + cfg.humans.safety_margin)


def test_preset_fills_only_what_the_scenario_leaves_unset(tmp_path):
    cfg = load_scenario("train", ["robot_model=jackal"])
    for key, value in ROBOT_MODELS["jackal"].items():
        section, name = key.split(".")
        assert getattr(getattr(cfg, section), name) == value, key
    own = tmp_path / "mine.yaml"
    own.write_text("robot_model: jackal\nrobot: {radius: 0.25}\n")
    assert load_scenario(own).robot.radius == 0.25  # the scenario's own value wins
    assert load_scenario(own).robot.command_delay_steps == 2
    # a resolved config keeps its values; switching its model applies the preset
    again = load_scenario(cfg)
    assert again == cfg
    switched = load_scenario(load_scenario("train"), ["robot_model=jackal"])
    assert switched.robot.command_delay_steps == 2 and switched.robot.radius == 0.3
    with pytest.raises(ConfigError, match="unknown"):
        load_scenario("train", ["robot_model=segway"])
