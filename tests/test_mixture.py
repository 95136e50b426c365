"""Several worlds in one batch (sim.mixture, TrainConfig.mix) and the capped human set
(sensors.max_humans below the crowd): each sub-batch steps exactly as it would alone,
shapes must agree, and the cap keeps the nearest detected humans."""

import csv

import numpy as np
import pytest

from heightnav.config import ConfigError, load_scenario
from heightnav.core.checkpoint import load_checkpoint
from heightnav.eval.evaluate import select_checkpoint, training_worlds
from heightnav.rl.config import load_train_config
from heightnav.rl.trainer import Trainer
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.mixture import MixedNavEnv
from heightnav.sim.world import compile_world

SHORT = {"world.max_steps": 40}  # episodes end (and autoreset) within the test


def test_a_capped_human_set_holds_the_nearest_detected_humans():
    full = BatchedNavEnv("train", 6, overrides=SHORT)
    capped = BatchedNavEnv("train", 6, overrides={**SHORT, "sensors.max_humans": 3})
    assert capped.obs_shapes["humans"][0] == (3, 4) and capped.max_humans == 11
    rng = np.random.default_rng(0)
    a, _ = full.reset(seed=50)
    b, _ = capped.reset(seed=50)
    seen_more = 0
    for _ in range(30):
        np.testing.assert_array_equal(b["humans"], a["humans"][:, :3])
        np.testing.assert_array_equal(b["human_mask"], a["human_mask"][:, :3])
        n_full = full.detected.sum(axis=1)
        np.testing.assert_array_equal(capped.detected.sum(axis=1), np.minimum(n_full, 3))
        # ``detected`` marks the humans of the rows (positions = observed pose + row)
        for e in range(6):
            assert not (capped.detected[e] & ~full.detected[e]).any()
            marked = capped.human_positions[e][capped.detected[e]]
            rows = b["robot"][e, :2] + b["humans"][e][b["human_mask"][e], :2]
            np.testing.assert_allclose(np.sort(marked, axis=0), np.sort(rows, axis=0),
                                       atol=1e-4)
        seen_more += int((n_full > 3).sum())
        actions = rng.integers(0, 9, 6)
        a, *_ = full.step(actions)
        b, *_ = capped.step(actions)
    assert seen_more > 0  # the cap did drop someone


def _solo(name, n, overrides):
    return BatchedNavEnv(name, n, overrides=overrides)


def test_a_mix_steps_each_world_as_it_steps_alone():
    cap = {**SHORT, "sensors.max_humans": 11}
    worlds = [("train", 3, SHORT), ("replay_zara1", 2, cap), ("social_force_crowd", 2, SHORT)]
    mix = MixedNavEnv([_solo(*w) for w in worlds])
    alone = [_solo(*w) for w in worlds]
    assert mix.num_envs == 7 and mix.offsets.tolist() == [0, 3, 5, 7]
    seeds = np.arange(100, 107)
    obs, info = mix.reset(seeds=seeds)
    solo = [env.reset(seeds=seeds[o:o + w[1]])[0] for env, w, o in
            zip(alone, worlds, [0, 3, 5], strict=True)]
    for k in obs:
        np.testing.assert_array_equal(obs[k], np.concatenate([s[k] for s in solo]))
    np.testing.assert_array_equal(info["seeds"], seeds)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(90):
        actions = rng.integers(0, 9, 7)
        obs, reward, term, trunc, info = mix.step(actions)
        parts = [env.step(actions[o:o + w[1]]) for env, w, o in
                 zip(alone, worlds, [0, 3, 5], strict=True)]
        for k in obs:
            np.testing.assert_array_equal(obs[k], np.concatenate([p[0][k] for p in parts]))
        np.testing.assert_array_equal(reward, np.concatenate([p[1] for p in parts]))
        np.testing.assert_array_equal(term | trunc, info["done"])
        for name in info["reward_terms"]:
            np.testing.assert_array_equal(info["reward_terms"][name], np.concatenate(
                [p[4]["reward_terms"][name] for p in parts]))
        expected = [{**rec, "env": rec["env"] + o, "scenario": w[0]} for p, w, o in
                    zip(parts, worlds, [0, 3, 5], strict=True) for rec in p[4]["episodes"]]
        assert repr(info["episodes"]) == repr(expected)  # repr: NaN distances compare
        if info["done"].any():
            ended += int(info["done"].sum())
            final = np.concatenate([p[4].get("final_obs", p[0])["robot"] for p in parts])
            done = info["done"]
            np.testing.assert_array_equal(info["final_obs"]["robot"][done], final[done])
        else:
            assert "final_obs" not in info
    assert ended >= 7  # every env ended an episode at least once (max_steps 40)
    mask = np.array([1, 0, 1, 0, 1, 1, 0], bool)
    seeds = np.arange(500, 507)
    obs = mix.reset_envs(mask, seeds)
    solo = [env.reset_envs(mask[o:o + w[1]], seeds[o:o + w[1]]) for env, w, o in
            zip(alone, worlds, [0, 3, 5], strict=True)]
    for k in obs:
        np.testing.assert_array_equal(obs[k], np.concatenate([s[k] for s in solo]))
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        mix.reset_envs(mask[:3], seeds[:3])


def test_a_mix_refuses_worlds_that_observe_different_shapes():
    with pytest.raises(ValueError, match=r"'humans'.*sensors.max_humans=11"):
        MixedNavEnv([_solo("train", 2, SHORT), _solo("replay_zara1", 2, SHORT)])
    with pytest.raises(ValueError, match="'point_cloud'"):
        MixedNavEnv([_solo("train", 2, SHORT),
                     _solo("train", 2, {**SHORT, "sensors.num_rays": 90})])
    with pytest.raises(ValueError, match="shape"):
        MixedNavEnv([_solo("train", 2, SHORT)]).reset(seeds=[1, 2, 3])


TINY = ["world.max_steps=30", "humans.count_min=1", "humans.count_max=2",
        "humans.static_max=0", "sensors.max_humans=4", "obstacles.count_min=0",
        "obstacles.count_max=2"]


def _mix_config(**kw):
    data = {"scenario": "train", "scenario_overrides": TINY, "num_envs": 8,
            "rollout_steps": 8, "eval_every": 0, "bf16": "off", "workers": 1,
            "total_steps": 4 * 64, "checkpoint_every": 2, "stats_window": 100,
            "mix": {"replay_zara1": 0.25},
            "mix_overrides": ["world.max_steps=30", "sensors.max_humans=4"],
            "policy_kwargs": {"human_embed_size": 16, "hh_heads": 2, "head_sizes": [32]},
            "ppo": {"num_minibatches": 2, "epochs": 1}}
    data.update(kw)
    return load_train_config(data)


def test_mix_shares_are_checked():
    with pytest.raises(ConfigError, match=r"mix.replay_zara1=0.3: gives 2.4 of 8"):
        _mix_config(mix={"replay_zara1": 0.3})
    with pytest.raises(ConfigError, match="sum to less than 1"):
        _mix_config(mix={"replay_zara1": 0.5, "replay_eth": 0.5})
    with pytest.raises(ConfigError, match=r"mix.replay_zara1=1.5"):
        _mix_config(mix={"replay_zara1": 1.5})
    with pytest.raises(ConfigError, match="nowhere"):
        _mix_config(mix={"nowhere": 0.25})
    assert _mix_config().mix_counts(8) == [("train", 6), ("replay_zara1", 2)]
    # a world of its own name: a scenario with overrides of its own
    two = _mix_config(mix={"replay_zara1": 0.25, "zara1_fast": {
        "scenario": "replay_zara1", "share": 0.25,
        "overrides": ["humans.replay.playback_rate=1.5"]}})
    assert [(w.name, share, w.humans.replay.playback_rate, compile_world(w).max_humans)
            for w, share in two.mix_worlds()] == [
        ("replay_zara1", 0.25, 1.0, 4), ("zara1_fast", 0.25, 1.5, 4)]
    assert two.mix_counts(8) == [("train", 4), ("replay_zara1", 2), ("zara1_fast", 2)]
    with pytest.raises(ConfigError, match=r"mix.fast=.*unknown keys \['shares'\]"):
        _mix_config(mix={"fast": {"scenario": "replay_zara1", "shares": 0.25}})
    with pytest.raises(ConfigError, match=r"mix.fast=None: must be a share"):
        _mix_config(mix={"fast": {"scenario": "replay_zara1"}})


def test_training_on_a_mix_logs_each_world_and_resumes(tmp_path):
    out = tmp_path / "run"
    first = Trainer(_mix_config(), out, progress=False)
    assert isinstance(first.env, MixedNavEnv)
    assert first.env.observation_shapes()["humans"][0] == (4, 4)
    first.train(max_updates=2)
    assert load_scenario(out / "scenario_mix1.yaml").humans.replay.scenes == ["zara1"]
    second = Trainer(_mix_config(), out, resume=True, progress=False)
    assert second.mix_worlds["replay_zara1"].cfg.sensors.max_humans == 4
    second.train()
    assert load_checkpoint(out)["counters"]["update"] == 4
    rows = list(csv.DictReader(open(out / "progress_mix.csv")))
    assert [(int(r["update"]), r["scenario"]) for r in rows] == [
        (u, s) for u in (1, 2, 3, 4) for s in ("train", "replay_zara1")]
    # the two worlds' episodes add up to the mix's window
    total = list(csv.DictReader(open(out / "progress.csv")))[-1]
    assert int(rows[-1]["episodes"]) + int(rows[-2]["episodes"]) == min(
        100, int(total["episodes"]))
    # the best of the last checkpoints is judged on every world of the run, as trained
    best, scores = select_checkpoint(out, last=2, episodes=4, num_envs=4, progress=False)
    assert [s["checkpoint"].rsplit("/", 1)[1] for s in scores] == [
        "update_0000002.pt", "update_0000004.pt"]
    for s in scores:
        assert s["success_rate"] == pytest.approx(
            0.75 * s["train:success_rate"] + 0.25 * s["replay_zara1:success_rate"])
    (world, share), (mixed, mixed_share) = training_worlds(best)
    assert (world.name, share, mixed.name, mixed_share) == ("train", 0.75, "replay_zara1", 0.25)
    assert compile_world(mixed).max_humans == 4 and mixed.world.max_steps == 30
