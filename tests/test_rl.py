"""Recurrent PPO: GAE, learning a tiny task, checkpoints, resume, signals, divergence."""

import csv
import json
import os
import shutil
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
import torch

from heightnav.config import ConfigError
from heightnav.core.checkpoint import CheckpointError, load_checkpoint
from heightnav.policies.spec import load_policy
from heightnav.rl.config import TrainConfig, load_train_config
from heightnav.rl.ppo import TrainingDiverged
from heightnav.rl.storage import compute_gae
from heightnav.rl.trainer import Trainer

# no humans, at most one obstacle, short episodes in a small arena
TINY = ["world.arena_size=6", "world.max_steps=120", "humans.count_min=0",
        "humans.count_max=0", "humans.static_max=0", "humans.circle_radius=2",
        "sensors.max_humans=1", "obstacles.count_min=0", "obstacles.count_max=1",
        "robot.goal_dist_min=1.5", "robot.goal_dist_max=2.5"]
SMALL_NET = {"human_embed_size": 32, "hh_heads": 2, "head_sizes": [64, 64]}


def _tiny_config(**kw):
    # bf16 off: "auto" would time a bf16 step at every trainer start (~2 s)
    data = {"scenario_overrides": TINY, "num_envs": 32, "rollout_steps": 32, "eval_every": 0,
            "bf16": "off",
            "stats_window": 100, "policy_kwargs": SMALL_NET, "checkpoint_every": 1000,
            "ppo": {"learning_rate": 1e-3, "epochs": 4, "num_minibatches": 4,
                    "normalize_rewards": True}}
    data.update(kw)
    return load_train_config(data)


def _gae_reference(rewards, values, dones, last_value, gamma, lam):
    t_len, batch = rewards.shape
    adv = np.zeros((t_len, batch))
    for b in range(batch):
        running = 0.0
        for t in reversed(range(t_len)):
            nxt = last_value[b] if t == t_len - 1 else values[t + 1, b]
            if dones[t, b]:
                running = rewards[t, b] - values[t, b]
            else:
                running = (rewards[t, b] + gamma * nxt - values[t, b]
                           + gamma * lam * running)
            adv[t, b] = running
    return adv


def test_gae_matches_a_plain_python_reference():
    rng = np.random.default_rng(0)
    t_len, batch = 17, 5
    rewards, values = rng.normal(size=(t_len, batch)), rng.normal(size=(t_len, batch))
    dones = rng.random((t_len, batch)) < 0.2
    last = rng.normal(size=batch)
    adv, ret = compute_gae(torch.tensor(rewards), torch.tensor(values), torch.tensor(dones),
                           torch.tensor(last), 0.97, 0.9)
    expected = _gae_reference(rewards, values, dones, last, 0.97, 0.9)
    np.testing.assert_allclose(adv.numpy(), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ret.numpy(), expected + values, rtol=1e-12, atol=1e-12)


def test_bad_training_config_names_the_field():
    with pytest.raises(ConfigError, match="ppo.num_minibatches"):
        load_train_config({"num_envs": 10, "ppo": {"num_minibatches": 3}})
    with pytest.raises(ConfigError, match="policy"):
        load_train_config({"policy": "goal_seeker"})
    with pytest.raises(ConfigError, match="unknown key"):
        load_train_config({"ppo": {"learning_rat": 1e-3}})


def test_shipped_training_configs_load_by_name_and_the_bench_measures_the_shipped_one():
    from heightnav.bench import _tuned_train
    from heightnav.rl.config import TRAIN_CONFIG_DIR, train_config_names

    assert {"height", "reference_ppo"} <= set(train_config_names())
    assert "table2_sweep" not in train_config_names()  # a sweep spec, not a config
    by_name = load_train_config("height")
    by_path = load_train_config(TRAIN_CONFIG_DIR / "height.yaml")
    assert by_name.to_dict() == by_path.to_dict()
    assert by_name.ppo.epochs == 2 and by_name.policy_kwargs["human_embed_size"] == 64
    # bench train times the file the shipped model was trained with, not a copy of it
    assert load_train_config(_tuned_train()).to_dict() == by_name.to_dict()
    with pytest.raises(ConfigError, match="shipped config.*height"):
        load_train_config("heigth")


def test_ppo_learns_the_tiny_task(tmp_path):
    # one thread: two threads thrash when the cores are busy (2.5 min then, 47 s on one).
    # On one thread seeds 0 and 2 reach 0.98 greedy success, seed 1 0.75 (measured).
    torch.set_num_threads(1)
    trainer = Trainer(_tiny_config(total_steps=96 * 1024, seed=0), tmp_path / "run",
                      progress=False)
    trainer.train()
    result = trainer.evaluate(100)
    assert result["success_rate"] >= 0.9, result
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    assert len(rows) == trainer.num_updates
    rewards = [float(r["ep_reward_mean"]) for r in rows]
    rewards = [r for r in rewards if r == r]  # NaN until the first episodes finish
    assert rewards[-1] > rewards[0] + 10


def test_resume_continues_schedule_and_counters(tmp_path):
    out = tmp_path / "run"
    cfg = _tiny_config(total_steps=6 * 128, rollout_steps=8, num_envs=16,
                       ppo={"learning_rate": 1e-3, "num_minibatches": 2, "epochs": 1})
    first = Trainer(cfg, out, progress=False)
    first.train(max_updates=3)  # stop early, as an interrupted run would
    ckpt = load_checkpoint(out)
    assert ckpt["counters"]["update"] == 3
    with pytest.raises(FileExistsError):
        Trainer(cfg, out, progress=False)
    second = Trainer(cfg, out, resume=True, progress=False)
    assert second.update == 3 and second.global_step == 3 * 128
    assert second.num_updates == 6
    torch.testing.assert_close(second.net.state_dict()["actor_out.weight"],
                               first.net.state_dict()["actor_out.weight"])
    second.train()
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert [int(r["update"]) for r in rows] == [1, 2, 3, 4, 5, 6]
    assert [int(r["timesteps"]) for r in rows] == [128 * k for k in range(1, 7)]
    lrs = [float(r["learning_rate"]) for r in rows]
    np.testing.assert_allclose(lrs, [1e-3 * (1 - k / 6) for k in range(6)])
    assert load_checkpoint(out)["counters"]["update"] == 6
    assert len(list((out / "checkpoints").glob("update_*.pt"))) <= cfg.keep_checkpoints
    net, scenario = load_policy(out)
    assert scenario.world.arena_size == 6 and net.hidden_size == 128


def test_milestone_checkpoints_are_kept_beyond_the_last_few(tmp_path):
    out = tmp_path / "run"
    cfg = _tiny_config(total_steps=12 * 64, rollout_steps=4, num_envs=16, checkpoint_every=1,
                       keep_checkpoints=2, keep_every=5, ppo={"num_minibatches": 2, "epochs": 1})
    Trainer(cfg, out, progress=False).train()
    kept = sorted(int(p.stem.split("_")[1]) for p in (out / "checkpoints").glob("update_*.pt"))
    assert kept == [5, 10, 11, 12]


def test_bad_checkpoints_give_clear_errors(tmp_path):
    out = tmp_path / "run"
    cfg = _tiny_config(total_steps=128, rollout_steps=8, num_envs=16,
                       ppo={"num_minibatches": 2, "epochs": 1})
    Trainer(cfg, out, progress=False).train()
    good = (out / "checkpoints" / "latest.pt").read_bytes()
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good[: len(good) // 2])
    with pytest.raises(CheckpointError, match="cannot be read"):
        load_checkpoint(truncated)
    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": {}}, foreign)
    with pytest.raises(CheckpointError, match="not a heightnav checkpoint"):
        load_checkpoint(foreign)
    with pytest.raises(CheckpointError, match="no such file"):
        load_checkpoint(tmp_path / "missing.pt")
    # a checkpoint whose stored network does not match its weights, or cannot be built
    from heightnav.core.checkpoint import save_checkpoint

    data = load_checkpoint(out / "checkpoints" / "latest.pt")
    cases = [
        ({**data, "config": {**data["config"], "policy_kwargs": {}}}, "weights do not fit"),
        ({**data, "config": {**data["config"], "policy": "homogat"}}, "cannot be built"),
        ({**data, "config": {**data["config"], "policy_kwargs": {"no_such_arg": 1}}},
         "cannot be built here"),
        ({**data, "config": {**data["config"], "policy_kwargs": {"human_embed_size": 64,
                                                                 "hh_heads": 3}}},
         "cannot be built here"),
        ({k: v for k, v in data.items() if k != "model"}, "missing 'model'"),
        ({**data, "config": {"seed": 0}}, "no config.policy"),
        ({**data, "model": {k: v * float("nan") for k, v in data["model"].items()}},
         "NaN or inf.*use an earlier one"),
    ]
    for i, (bad, says) in enumerate(cases):
        path = save_checkpoint(bad, tmp_path / f"bad{i}.pt")
        with pytest.raises(CheckpointError, match=says):
            load_policy(path)


def test_sigterm_stops_with_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    cfg = _tiny_config(total_steps=10_000_000, rollout_steps=8, num_envs=16,
                       ppo={"num_minibatches": 2, "epochs": 1})
    trainer = Trainer(cfg, out, progress=False)
    timer = threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    result = trainer.train()
    timer.join()
    assert result["stopped_by_signal"] == signal.SIGTERM
    assert 0 < result["update"] < trainer.num_updates
    assert load_checkpoint(out)["counters"]["update"] == result["update"]


def test_non_finite_loss_stops_and_keeps_the_last_good_checkpoint(tmp_path):
    out = tmp_path / "run"
    cfg = _tiny_config(total_steps=4 * 128, rollout_steps=8, num_envs=16,
                       ppo={"num_minibatches": 2, "epochs": 1})
    trainer = Trainer(cfg, out, progress=False)
    trainer.train(max_updates=2)
    good = load_checkpoint(out)["model"]
    resumed = Trainer(cfg, out, resume=True, progress=False)
    with torch.no_grad():
        resumed.net.critic_out.bias.fill_(float("nan"))
    with pytest.raises(TrainingDiverged, match="non-finite loss"):
        resumed.train()
    kept = load_checkpoint(out)
    assert kept["counters"]["update"] == 2
    assert all(torch.isfinite(v).all() for v in kept["model"].values())
    torch.testing.assert_close(kept["model"]["actor_out.weight"], good["actor_out.weight"])


@pytest.mark.parametrize("policy", ["astar_cnn", "drl_vo", "dsrnn", "dsrnn_circles", "homogat"])
def test_every_baseline_network_trains_and_evaluates(tmp_path, policy):
    # planner-made inputs (A* waypoints, pure-pursuit sub-goal) and extra sensors included
    cfg = _tiny_config(policy=policy, policy_kwargs={}, total_steps=2 * 64, rollout_steps=8,
                       num_envs=8, scenario_overrides=TINY[:3] + ["humans.count_min=1",
                                                                  "humans.count_max=2",
                                                                  "humans.circle_radius=2",
                                                                  "robot.goal_dist_min=1.5",
                                                                  "robot.goal_dist_max=2.5"],
                       ppo={"num_minibatches": 2, "epochs": 1})
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    before = {k: v.detach().clone() for k, v in trainer.net.named_parameters()}
    trainer.train()
    assert trainer.update == 2
    # every parameter took part in the loss and moved (no disconnected branch)
    unchanged = [k for k, v in trainer.net.named_parameters() if torch.equal(v, before[k])]
    assert not unchanged, unchanged
    # every input the network declares changes its output
    from heightnav.policies.astar import PlannerInputs
    from heightnav.policies.base import obs_to_tensors
    from heightnav.sim.env import BatchedNavEnv

    net = trainer.net.eval()
    env = BatchedNavEnv(trainer.scenario, 8)
    raw = PlannerInputs.for_policy(env, net)(env.reset(seed=0)[0])
    obs = obs_to_tensors(raw, net.obs_keys, torch.device("cpu"))
    state = net.initial_state(8, torch.device("cpu"))
    start = torch.ones(8, dtype=torch.bool)
    with torch.no_grad():
        base = net.forward(obs, state, start).logits
        for key in net.obs_keys:
            moved = {**obs, key: obs[key].float() + 0.7 if obs[key].dtype != torch.bool
                     else ~obs[key]}
            assert not torch.allclose(net.forward(moved, state, start).logits, base), key
    result = trainer.evaluate(4)
    assert result["episodes"] == 4
    again = trainer.evaluate(4)  # greedy evaluation is a function of the seeds
    assert json.dumps(result, sort_keys=True) == json.dumps(again, sort_keys=True)


def test_a_resumed_run_continues_the_logged_rates_instead_of_nan(tmp_path):
    out = tmp_path / "run"
    # 4-step rollouts, 30-step episodes: the resumed run's first update (fresh envs)
    # finishes no episode, so its rates can only come from the stored window
    cfg = _tiny_config(total_steps=20 * 16 * 4, rollout_steps=4, num_envs=16,
                       scenario_overrides=[*TINY, "world.max_steps=30"],
                       ppo={"num_minibatches": 2, "epochs": 1})
    Trainer(cfg, out, progress=False).train(max_updates=10)
    before = list(csv.DictReader(open(out / "progress.csv")))
    assert before[-1]["success_rate"] != "nan"
    Trainer(cfg, out, resume=True, progress=False).train(max_updates=1)
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert len(rows) == 11 and rows[10]["success_rate"] != "nan"
    if rows[10]["episodes"] == before[-1]["episodes"]:  # nothing new: the same window
        for k in ("success_rate", "collision_rate", "timeout_rate", "ep_length_mean"):
            assert rows[10][k] == before[-1][k], k
    ckpt = load_checkpoint(out)
    assert len(ckpt["recent"]["episodes"]) == len(ckpt["recent"]["terms"]) > 0


def test_clipped_policy_loss_on_hand_made_tensors():
    """Each case worked out by hand with clip 0.2: the loss is -A * r until the ratio
    passes 1 + 0.2 (A > 0) or 1 - 0.2 (A < 0) in the direction A favours, then flat."""
    from heightnav.rl.ppo import clipped_policy_loss

    cases = [  # advantage, ratio, expected loss
        (1.0, 1.1, -1.1),   # inside the band: -A r
        (1.0, 1.5, -1.2),   # A > 0, ratio above 1 + c: clipped at -1.2
        (1.0, 0.5, -0.5),   # A > 0, ratio below 1 - c: not clipped (pessimistic)
        (-2.0, 0.5, 1.6),   # A < 0, ratio below 1 - c: clipped at -A (1 - c) = 1.6
        (-2.0, 1.5, 3.0),   # A < 0, ratio above 1 + c: not clipped
        (0.0, 3.0, 0.0),
    ]
    for adv, ratio, want in cases:
        r = torch.tensor([ratio], requires_grad=True)
        loss = clipped_policy_loss(torch.tensor([adv]), r, 0.2)
        assert loss.item() == pytest.approx(want, abs=1e-6), (adv, ratio)
        loss.backward()
        clipped = (adv > 0 and ratio > 1.2) or (adv < 0 and ratio < 0.8)
        assert r.grad.item() == pytest.approx(0.0 if clipped else -adv), (adv, ratio)
    # the mean over a batch
    adv = torch.tensor([1.0, 1.0, -2.0])
    ratio = torch.tensor([1.1, 1.5, 0.5])
    assert clipped_policy_loss(adv, ratio, 0.2).item() == pytest.approx((-1.1 - 1.2 + 1.6) / 3)


def test_value_loss_on_hand_made_tensors():
    from heightnav.rl.ppo import value_loss

    ret = torch.tensor([1.0, 1.0, 1.0])
    old = torch.tensor([0.0, 0.0, 2.0])
    new = torch.tensor([0.1, 0.9, 1.5])
    # unclipped: 0.5 * mean((v - R)^2)
    assert value_loss(new, old, ret, None).item() == pytest.approx(
        0.5 * (0.81 + 0.01 + 0.25) / 3)
    # clip 0.2: v_clipped = (0.1, 0.2, 1.8); errors max((v-R)^2, (vc-R)^2) =
    # (0.81, max(0.01, 0.64), max(0.25, 0.64)) = (0.81, 0.64, 0.64)
    assert value_loss(new, old, ret, 0.2).item() == pytest.approx(
        0.5 * (0.81 + 0.64 + 0.64) / 3)


def test_a_checkpoint_written_before_the_ppo_split_resumes(tmp_path):
    """tests/data/checkpoint_2026-12-19.pt: 3 updates of a tiny HEIGHT run written by the
    trainer before it was split into rl.ppo / rl.trainer / rl.callbacks (commit ccbaa2a).
    Resumed here, it finishes its schedule with the counters, the learning-rate schedule
    and the losses the old trainer logged when it resumed the same file (the .json)."""
    data = Path(__file__).parent / "data"
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    shutil.copy(data / "checkpoint_2026-12-19.pt", run / "checkpoints" / "latest.pt")
    torch.set_num_threads(1)
    trainer = Trainer(TrainConfig(), run, resume=True, progress=False)
    assert (trainer.update, trainer.global_step, trainer.num_updates) == (3, 384, 6)
    trainer.train()
    rows = list(csv.DictReader(open(run / "progress.csv")))
    expected = json.loads((data / "checkpoint_2026-12-19.json").read_text())
    assert [int(r["update"]) for r in rows] == [4, 5, 6]
    for row, want in zip(rows, expected, strict=True):
        for key in ("timesteps", "episodes", "learning_rate"):
            assert float(row[key]) == pytest.approx(want[key], rel=1e-12), key
        for key in ("value_loss", "entropy", "grad_norm"):
            assert float(row[key]) == pytest.approx(want[key], rel=1e-3), key
        for key in ("policy_loss", "approx_kl"):
            assert float(row[key]) == pytest.approx(want[key], rel=1e-2, abs=1e-6), key
    assert load_checkpoint(run)["counters"]["update"] == 6
