"""The World: a scenario compiled once, shared by its consumers, never validated again."""

import numpy as np
import pytest

import heightnav.config as config
from heightnav.config import load_scenario
from heightnav.gym import CrowdNavEnv
from heightnav.policies import make
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.world import World, build_world


def _count_validations(monkeypatch) -> list[int]:
    calls = [0]
    real = config._validate

    def counting(cfg):
        calls[0] += 1
        return real(cfg)

    monkeypatch.setattr(config, "_validate", counting)
    return calls


def test_a_setting_reaches_every_consumer_through_one_world_validated_once(monkeypatch):
    calls = _count_validations(monkeypatch)
    world = build_world("train", ["robot.max_speed=0.8", "world.max_steps=40"])
    assert calls[0] == 1
    assert world.robot.max_speed == world.params.max_speed == 0.8
    env = BatchedNavEnv(world, 3)
    other = BatchedNavEnv(world, 2)
    planner = make("goal_seeker", env)
    net = make("height", scenario=world)
    gym_env = CrowdNavEnv(scenario=world)
    assert calls[0] == 1  # none of them validated or re-read the scenario
    assert env.world is world and other.world is world and env.params is world.params
    assert planner.v_max == 0.8 and net.cfg is world.cfg
    assert gym_env.observation_space["robot"].high[5] == pytest.approx(0.8)
    # the kernel clips the command to it (the default is 0.5 m/s): accelerating tops out
    # at 0.8 in the envs whose episode lasts long enough, and never goes beyond
    env = BatchedNavEnv(world, 6)
    env.reset(seed=3)
    top = np.zeros(6)
    for _ in range(25):
        env.step(np.full(6, 7))
        top = np.maximum(top, env.state.v)
    assert top.max() == pytest.approx(0.8) and (top <= 0.8 + 1e-12).all()


def test_a_world_is_shared_as_it_is_and_overrides_make_a_new_one():
    world = build_world("train")
    assert build_world(world) is world and build_world(world, []) is world
    slower = build_world(world, ["robot.max_speed=0.3"])
    assert isinstance(slower, World) and slower is not world
    assert slower.robot.max_speed == slower.params.max_speed == 0.3
    assert world.robot.max_speed == world.params.max_speed == 0.5  # unchanged


def test_editing_the_callers_config_changes_no_world_built_from_it():
    cfg = load_scenario("train")
    world = build_world(cfg)
    cfg.robot.max_speed = 0.3
    cfg.humans.count_max = 2
    assert world.cfg is not cfg and world.robot.max_speed != 0.3
    assert world.human_capacity == build_world("train").human_capacity


def test_sizes_come_from_the_built_pieces():
    hallway = build_world("hallway")
    assert len(hallway.layout.rects) > 0
    assert hallway.max_obstacles == len(hallway.layout.rects) + hallway.cfg.obstacles.count_max
    capped = build_world("train", ["sensors.max_humans=3"])
    assert (capped.max_humans, capped.human_capacity) == (3, build_world("train").max_humans)
    zara = build_world("replay_zara1")
    assert zara.human_capacity == zara.replay.xy.shape[1] > 0
