"""The one action rule (sim.actions): hand-computed deltas and clipping, exact recovery
of commands, and every side (simulator, deploy, networks) using it."""

import itertools

import numpy as np
import pytest

from heightnav.config import load_scenario
from heightnav.sim.actions import N_ACTIONS, apply_action, nearest_action, nearest_actions


def test_apply_action_hand_computed():
    # action = 3 * (dv + 1) + (dw + 1); deltas 0.05 m/s and 0.1 rad/s, limits 0.5 and 1.0
    cases = {(0, 0.0, 0.0): (-0.05, -0.1), (4, 0.2, 0.3): (0.2, 0.3), (8, 0.2, 0.3): (0.25, 0.4),
             (2, 0.2, 0.3): (0.15, 0.4), (6, 0.2, 0.3): (0.25, 0.2),
             (7, 0.48, 0.0): (0.5, 0.0), (1, -0.48, 0.0): (-0.5, 0.0),  # clipped at +-0.5
             (5, 0.0, 0.95): (0.0, 1.0), (3, 0.0, -0.95): (0.0, -1.0)}  # and at +-1.0
    for (a, v, w), want in cases.items():
        assert apply_action(v, w, a, 0.05, 0.1, 0.5, 1.0) == pytest.approx(want, abs=1e-12)


def test_nearest_action_recovers_every_reachable_command_exactly():
    robot = load_scenario("train").robot
    rng = np.random.default_rng(0)
    states = [(v, w) for v, w in rng.uniform(-0.55, 0.55, (40, 2)) * [1, 2]]
    states += list(itertools.product([-0.5, -0.45, 0.0, 0.45, 0.5], [-1.0, -0.9, 0.0, 1.0]))
    for v, w in states:
        v, w = float(np.clip(v, -0.5, 0.5)), float(np.clip(w, -1.0, 1.0))
        for a in range(N_ACTIONS):
            cmd = apply_action(v, w, a, robot.delta_speed, robot.delta_rotation,
                               robot.max_speed, robot.max_rotation)
            got = nearest_action(*cmd, v, w, robot)
            assert apply_action(v, w, got, robot.delta_speed, robot.delta_rotation,
                                robot.max_speed, robot.max_rotation) == cmd


def test_nearest_actions_picks_the_closest_and_breaks_ties_low():
    # desired (0.26, 0.31) from (0.2, 0.3): +dv, keep w -> action 7
    got = nearest_actions(np.array([0.26, 0.2]), np.array([0.31, 0.3]), np.array([0.2, 0.2]),
                          np.array([0.3, 0.3]), 0.05, 0.1, 0.5, 1.0)
    assert got.tolist() == [7, 4]
    # at the speed limit +dv and keep give the same command: the lower index wins
    tie = nearest_actions(np.array([0.5]), np.array([0.0]), np.array([0.5]), np.array([0.0]),
                          0.05, 0.1, 0.5, 1.0)
    assert tie.tolist() == [4]


def test_every_side_uses_the_one_action_space():
    from heightnav.policies import make
    from heightnav.sim.env import BatchedNavEnv

    env = BatchedNavEnv("train", 1)
    assert env.num_actions == N_ACTIONS
    net = make("height", scenario="train")
    assert net.actor_out.out_features == N_ACTIONS
    with pytest.raises(ValueError, match="must be in"):
        from heightnav.deploy.controller import ActionIntegrator

        ActionIntegrator(env.world.robot).apply(N_ACTIONS)
