"""Weight averaging (``weight_average``): the moving average the trainer keeps, stores as
the policy and evaluates; resume continues it exactly."""

import pytest
import torch
from torch import nn

from heightnav.core.checkpoint import load_checkpoint
from heightnav.policies.spec import load_policy
from heightnav.rl.average import WeightAverage, average_decay
from heightnav.rl.config import load_train_config
from heightnav.rl.trainer import Trainer
from tests.test_rl import SMALL_NET, TINY


def _config(**kw):
    data = {"scenario_overrides": TINY, "num_envs": 16, "rollout_steps": 8, "eval_every": 0,
            "bf16": "off", "workers": 1, "policy_kwargs": SMALL_NET,
            "checkpoint_every": 1000, "total_steps": 6 * 128, "weight_average": 0.9,
            "ppo": {"learning_rate": 1e-3, "epochs": 1, "num_minibatches": 2}}
    data.update(kw)
    return load_train_config(data)


def test_the_decay_ramps_up_to_its_setting():
    assert average_decay(0.99, 0) == pytest.approx(0.1)
    assert average_decay(0.99, 10) == pytest.approx(11 / 20)
    assert average_decay(0.99, 10_000) == 0.99
    assert [average_decay(0.5, k) for k in range(3)] == pytest.approx([0.1, 2 / 11, 0.25])


def test_the_average_is_the_moving_average_written_out():
    torch.manual_seed(0)
    net, copy = nn.Linear(3, 2), nn.Linear(3, 2)
    avg = WeightAverage(net, copy, 0.5)
    expected = net.weight.detach().clone()
    for k in range(1, 6):
        with torch.no_grad():
            net.weight.add_(torch.randn_like(net.weight))
        avg.update(net, k)
        d = average_decay(0.5, k)
        expected = d * expected + (1 - d) * net.weight.detach()
    torch.testing.assert_close(avg.net.weight, expected)
    assert not avg.net.weight.requires_grad
    with pytest.raises(ValueError, match="weight_average"):
        WeightAverage(net, nn.Linear(3, 2), 1.0)


def test_the_trainer_stores_and_evaluates_the_average_of_its_updates(tmp_path):
    torch.set_num_threads(1)
    trainer = Trainer(_config(), tmp_path / "run", progress=False)
    weights = []  # the optimizer's weights after each update

    class Record:
        def on_start(self, t): pass
        def on_end(self, t): pass
        def on_update(self, t, row):
            weights.append({k: v.clone() for k, v in t.net.state_dict().items()})

    trainer.callbacks.append(Record())
    start = {k: v.clone() for k, v in trainer.net.state_dict().items()}
    trainer.train()
    expected = dict(start)
    for k, w in enumerate(weights, start=1):
        d = average_decay(0.9, k)
        expected = {n: d * expected[n] + (1 - d) * w[n] for n in w}
    ckpt = load_checkpoint(tmp_path / "run" / "checkpoints" / "latest.pt")
    for n, v in ckpt["train_model"].items():
        assert torch.equal(v, weights[-1][n])
    for n, v in ckpt["model"].items():
        torch.testing.assert_close(v, expected[n], rtol=1e-6, atol=1e-7)
    assert any(not torch.equal(ckpt["model"][n], ckpt["train_model"][n]) for n in expected)
    # what eval and ship load is the average; what the trainer evaluates too
    net, _ = load_policy(tmp_path / "run" / "checkpoints" / "latest.pt")
    for n, v in net.state_dict().items():
        assert torch.equal(v, ckpt["model"][n])
    assert trainer.policy_net is trainer.average.net


def _check_one_more_update_averages(trainer, before, update):
    """After one more update the stored policy is the average's step from ``before``."""
    trainer.train(max_updates=1)
    after = load_checkpoint(trainer.out / "checkpoints" / "latest.pt")
    d = average_decay(0.9, update)
    for n, v in after["model"].items():
        expected = d * before[n] + (1 - d) * after["train_model"][n]
        torch.testing.assert_close(v, expected, rtol=1e-6, atol=1e-7)


def test_a_resumed_run_continues_the_average_and_trains_the_last_weights(tmp_path):
    # (a resumed run restarts its episodes, so it is not the uninterrupted run bit for bit)
    torch.set_num_threads(1)
    Trainer(_config(), tmp_path / "run", progress=False).train(max_updates=3)
    stopped = load_checkpoint(tmp_path / "run" / "checkpoints" / "latest.pt")
    resumed = Trainer(_config(), tmp_path / "run", resume=True, progress=False)
    for n, v in resumed.average.net.state_dict().items():
        assert torch.equal(v, stopped["model"][n])
    for n, v in resumed.net.state_dict().items():
        assert torch.equal(v, stopped["train_model"][n])
    _check_one_more_update_averages(resumed, stopped["model"], 4)


def test_a_run_without_an_average_resumes_with_one_started_from_its_weights(tmp_path):
    torch.set_num_threads(1)
    Trainer(_config(weight_average=0.0), tmp_path / "run", progress=False).train(
        max_updates=2)
    plain = load_checkpoint(tmp_path / "run" / "checkpoints" / "latest.pt")
    assert "train_model" not in plain
    resumed = Trainer(_config(weight_average=0.0), tmp_path / "run", resume=True,
                      progress=False, resume_overrides=["weight_average=0.9"])
    for n, v in resumed.average.net.state_dict().items():
        assert torch.equal(v, plain["model"][n])
    _check_one_more_update_averages(resumed, plain["model"], 3)


def test_a_bad_setting_names_the_field():
    with pytest.raises(Exception, match="weight_average"):
        _config(weight_average=1.5)
