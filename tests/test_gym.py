import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import heightnav  # noqa: F401  (registers heightnav/CrowdNav-v0)
from heightnav.sim.env import BatchedNavEnv


def test_check_env_passes():
    env = gymnasium.make("heightnav/CrowdNav-v0", scenario="train")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(obs) == {"robot", "point_cloud", "humans", "human_mask"}
    # 9 dynamic + 2 static humans at most
    assert obs["point_cloud"].shape == (180,) and obs["humans"].shape == (11, 4)


def test_check_env_passes_with_recorded_people():
    env = gymnasium.make("heightnav/CrowdNav-v0", scenario="replay_hotel")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["humans"].shape == (17, 4)  # the most people in the arena at once
    for _ in range(20):
        obs, *_ = env.step(4)
        assert env.observation_space.contains(obs)


def test_check_env_passes_with_map_drift_and_the_fused_point_cloud():
    env = gymnasium.make("heightnav/CrowdNav-v0", scenario="drift",
                         overrides=["sensors.point_cloud_source=fused",
                                    "drift.unmapped_count=1", "sensors.lidar_dropout=0.05"])
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(4)
        assert env.observation_space.contains(obs)


def test_single_env_ends_and_requires_reset():
    env = gymnasium.make("heightnav/CrowdNav-v0", scenario="train",
                         overrides={"world.max_steps": 3}).unwrapped
    env.reset(seed=1)
    for _ in range(3):
        obs, r, term, trunc, info = env.step(4)
    assert trunc and info["episode"]["outcome"] == "timeout"
    with pytest.raises(RuntimeError, match="reset"):
        env.step(4)


def test_make_vec_gives_the_batched_engine_with_same_step_autoreset():
    venv = gymnasium.make_vec("heightnav/CrowdNav-v0", num_envs=8,
                              vectorization_mode="vector_entry_point", scenario="train",
                              overrides={"world.max_steps": 4})
    assert isinstance(venv.unwrapped.engine, BatchedNavEnv)
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.SAME_STEP
    obs, info = venv.reset(seed=10)
    assert obs["humans"].shape == (8, 11, 4)
    first_pc = obs["point_cloud"].copy()
    for _ in range(4):
        obs, rew, term, trunc, infos = venv.step(np.full(8, 4))
    assert trunc.all()
    assert infos["_final_info"].all()
    assert all(rec["outcome"] == "timeout" for rec in infos["final_info"])
    # returned obs are the new episodes (seeds 18..25), final_obs the ended ones
    assert not np.array_equal(obs["point_cloud"], infos["final_obs"]["point_cloud"])
    assert [rec["seed"] for rec in infos["final_info"]] == list(range(10, 18))
    assert venv.observation_space.contains(obs)
    del first_pc


def test_vector_env_matches_engine_bit_for_bit():
    venv = gymnasium.make_vec("heightnav/CrowdNav-v0", num_envs=4,
                              vectorization_mode="vector_entry_point", scenario="train")
    engine = BatchedNavEnv("train", num_envs=4)
    a, _ = venv.reset(seed=3)
    b, _ = engine.reset(seed=3)
    acts = np.random.default_rng(0).integers(0, 9, (30, 4))
    for t in range(30):
        a, ra, *_ = venv.step(acts[t])
        b, rb, *_ = engine.step(acts[t])
        assert np.array_equal(a["point_cloud"], b["point_cloud"]) and np.array_equal(ra, rb)
