"""Data-parallel PPO (workers > 1): the same update as one process, checkpoints, failure."""

import csv
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from test_rl import TINY, _tiny_config

from heightnav.core.checkpoint import load_checkpoint
from heightnav.rl.ppo import combine_moments
from heightnav.rl.trainer import Trainer
from heightnav.rl.workers import Group
from heightnav.sim.state import REWARD_TERMS


class ThreadGroup(Group):
    """The collectives of :class:`Group` between threads of one process: a test double
    that lets two ranks' trainers be compared with a single-process one on the same
    numbers (the real gloo group is exercised by the process tests below)."""

    def __init__(self, rank, world, shared):
        super().__init__(rank, world)
        self.shared = shared  # {"barrier": Barrier, "slots": list}

    def sum_(self, tensor):
        slots, barrier = self.shared["slots"], self.shared["barrier"]
        slots[self.rank] = tensor.clone()
        barrier.wait()
        total = slots[0].clone()
        for other in slots[1:]:
            total += other
        barrier.wait()
        tensor.copy_(total)
        return tensor

    def gather(self, obj):
        slots, barrier = self.shared["slots"], self.shared["barrier"]
        slots[self.rank] = obj
        barrier.wait()
        out = list(slots)
        barrier.wait()
        return out


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.floats(-1e3, 1e3), min_size=0, max_size=20), min_size=1,
                max_size=5))
def test_combined_moments_equal_those_of_the_union(groups):
    rows = []
    for g in groups:
        x = np.asarray(g, np.float64)
        rows.append([len(x), x.mean() if len(x) else 0.0,
                     ((x - x.mean()) ** 2).sum() if len(x) else 0.0])
    mean, var, count = combine_moments(torch.tensor(rows, dtype=torch.float64))
    union = np.concatenate([np.asarray(g, np.float64) for g in groups])
    assert count == len(union)
    if len(union):
        assert mean == pytest.approx(union.mean(), abs=1e-9 * (1 + abs(union).max()))
        assert var == pytest.approx(union.var(), rel=1e-9, abs=1e-6)


def _fill(trainer, buffers, envs):
    """Copy the given env columns of a reference rollout into a trainer's buffer."""
    for name, src in buffers.items():
        dst = getattr(trainer.buffer, name) if name != "obs" else None
        if name == "obs":
            for k, v in src.items():
                trainer.buffer.obs[k].copy_(v[:, envs])
        elif name == "initial_state":
            dst.copy_(src[envs])
        else:
            dst.copy_(src[:, envs])


def test_two_workers_take_the_same_step_as_one_process(tmp_path):
    """One PPO update of two ranks, each with half the envs, equals the update of one
    process on all of them: the same gradient (averaged), the same advantage
    normalization over the whole minibatch, the same Adam step; both ranks end with
    identical weights."""
    torch.set_num_threads(1)
    kw = dict(num_envs=8, rollout_steps=6, ppo={"num_minibatches": 1, "epochs": 2,
                                               "learning_rate": 1e-3})
    single = Trainer(_tiny_config(**kw), tmp_path / "one", progress=False, world=1, bf16=False)
    # a real rollout of the single-process trainer, with everything it needs filled in
    obs = single._start_envs()
    state = single.net.initial_state(8)
    start = torch.ones(8, dtype=torch.bool)
    single.ppo.collect(single.env, obs, state, start, np.zeros(8),
                       np.zeros((8, len(REWARD_TERMS))), np.zeros(8))
    b = single.buffer
    ref = {"obs": b.obs, **{n: getattr(b, n).clone() for n in (
        "actions", "log_probs", "values", "rewards", "dones", "episode_starts",
        "initial_state", "advantages", "returns")}}
    ref["obs"] = {k: v.clone() for k, v in b.obs.items()}
    shared = {"barrier": threading.Barrier(2), "slots": [None, None]}
    ranks = []
    for r in (0, 1):
        t = Trainer(_tiny_config(**kw), tmp_path / f"rank{r}", progress=False, rank=r,
                    world=2, bf16=False)
        t.group = ThreadGroup(r, 2, shared)
        _fill(t, ref, slice(4 * r, 4 * r + 4))
        ranks.append(t)
    results = [None, None]

    def run(r):
        results[r] = ranks[r].ppo.update()

    threads = [threading.Thread(target=run, args=(r,)) for r in (0, 1)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    expected = single.ppo.update()
    for name, p in single.net.named_parameters():
        p0 = dict(ranks[0].net.named_parameters())[name]
        p1 = dict(ranks[1].net.named_parameters())[name]
        assert torch.equal(p0, p1), name  # the ranks never drift apart
        torch.testing.assert_close(p0, p, rtol=1e-4, atol=2e-6, msg=name)
    for k in ("policy_loss", "value_loss", "entropy", "approx_kl"):
        assert results[0][k] == pytest.approx(expected[k], rel=1e-4, abs=1e-6), k


def _run_cli(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "heightnav.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)


def _worker_pids(parent):
    out = subprocess.run(["pgrep", "-P", str(parent), "-f", "heightnav.rl.helper"],
                         capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


TINY_SETS = ["num_envs=16", "rollout_steps=8", "ppo.num_minibatches=2", "ppo.epochs=1",
             "eval_every=0", "workers=2", "bf16=off", "policy_kwargs.head_sizes=[32,32]",
             "policy_kwargs.human_embed_size=32", "policy_kwargs.hh_heads=2",
             "scenario_overrides=[" + ",".join(TINY) + "]"]


def test_two_worker_run_resumes_and_keeps_every_row(tmp_path):
    out = tmp_path / "run"
    sets = [*TINY_SETS, "total_steps=1280", "checkpoint_every=2"]
    proc = _run_cli(["train", "--out", str(out), "--no-progress", "--set", *sets])
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    ckpt = load_checkpoint(out)
    assert ckpt["config"]["workers"] == 2
    assert ckpt["counters"]["update"] == 10
    seeds = ckpt["counters"]["worker_next_seeds"]
    assert len(seeds) == 2 and seeds[1] > seeds[0]  # worker 1 draws from its own block
    assert len(ckpt["rng"]["worker_generators"]) == 2
    proc = _run_cli(["train", "--resume", str(out), "--no-progress", "--set",
                     "total_steps=1920"])
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert [int(r["update"]) for r in rows] == list(range(1, 16))
    assert int(load_checkpoint(out)["counters"]["worker_next_seeds"][1]) > seeds[1]


def test_a_dead_worker_stops_the_run_with_its_checkpoint_and_no_hang(tmp_path):
    out = tmp_path / "run"
    sets = [*TINY_SETS, "total_steps=100000000", "checkpoint_every=1"]
    proc = _run_cli(["train", "--out", str(out), "--no-progress", "--set", *sets])
    deadline = time.monotonic() + 240
    while not (out / "checkpoints" / "latest.pt").exists():
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()[0]
        time.sleep(0.2)
    helpers = _worker_pids(proc.pid)
    assert len(helpers) == 1
    os.kill(helpers[0], signal.SIGKILL)
    log, _ = proc.communicate(timeout=120)  # a hang fails here
    assert proc.returncode != 0
    assert "worker 1 exited with -9" in log, log
    assert load_checkpoint(out)["counters"]["update"] >= 1  # the last periodic one stands


def test_sigterm_to_rank_0_stops_every_worker_with_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    sets = [*TINY_SETS, "total_steps=100000000", "checkpoint_every=1000"]
    proc = _run_cli(["train", "--out", str(out), "--no-progress", "--set", *sets])
    deadline = time.monotonic() + 240
    while not (out / "progress.csv").exists() or \
            len((out / "progress.csv").read_text().splitlines()) < 3:
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()[0]
        time.sleep(0.2)
    helpers = _worker_pids(proc.pid)
    proc.send_signal(signal.SIGTERM)
    log, _ = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, log
    ckpt = load_checkpoint(out)
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert ckpt["counters"]["update"] == int(rows[-1]["update"])
    for pid in helpers:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


# rank 0 receives SIGTERM in the worst window: just after the update's gather, when the
# helpers have already been told "go on"; a rank 0 that stopped on its own flag then
# waited forever in a checkpoint gather the helper never joined (a CI hang)
LATE_SIGNAL = """
import os, signal, sys
from heightnav import cli
from heightnav.rl.trainer import Trainer
share = Trainer._share_episodes
def late(self, finished):
    share(self, finished)
    if self.rank == 0 and self.update == 0:
        os.kill(os.getpid(), signal.SIGTERM)
Trainer._share_episodes = late
sys.exit(cli.main(sys.argv[1:]))
"""


def test_a_signal_just_after_the_gather_stops_every_rank_after_the_same_update(tmp_path):
    out = tmp_path / "run"
    sets = [*TINY_SETS, "total_steps=100000000", "checkpoint_every=1000"]
    proc = subprocess.Popen([sys.executable, "-c", LATE_SIGNAL, "train", "--out", str(out),
                             "--no-progress", "--set", *sets],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        log, _ = proc.communicate(timeout=150)  # a hang fails here
    finally:
        proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, log
    # rank 0 saw the signal after update 1 was agreed: every rank stops after update 2
    assert load_checkpoint(out)["counters"]["update"] == 2, log
    assert "different weights" not in log


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA GPU on this machine")
def test_training_on_cuda_runs_updates_and_its_checkpoint_loads_on_cpu(tmp_path):
    from heightnav.policies.spec import load_policy

    cfg = _tiny_config(total_steps=4 * 128, rollout_steps=8, num_envs=16, device="cuda",
                       ppo={"num_minibatches": 2, "epochs": 1})
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    assert next(trainer.net.parameters()).is_cuda and trainer.buffer.rewards.is_cuda
    result = trainer.train()
    assert result["update"] == 4 and np.isfinite(result["policy_loss"])
    net, _ = load_policy(tmp_path / "run")
    assert not next(net.parameters()).is_cuda
    ev = trainer.evaluate(4)
    assert ev["episodes"] == 4


def test_a_resumed_run_keeps_the_precision_auto_settled_on(tmp_path, monkeypatch):
    out = tmp_path / "run"
    cfg = _tiny_config(total_steps=4 * 128, rollout_steps=8, num_envs=16, bf16="on",
                       ppo={"num_minibatches": 2, "epochs": 1})
    Trainer(cfg, out, progress=False).train(max_updates=2)
    ckpt = load_checkpoint(out)
    assert ckpt["runtime"] == {"bf16": True, "device": "cpu", "precision_history": [[1, True]]}
    # stored as "auto" (as configs/height.yaml has it): resume takes the settled choice
    # without timing anything, whatever a timing would say today
    import torch as _torch

    ckpt["config"]["bf16"] = "auto"
    _torch.save(ckpt, out / "checkpoints" / "latest.pt")
    from heightnav.rl import hardware, precision

    monkeypatch.setattr(precision, "choose_bf16",
                        lambda *a: pytest.fail("a resumed run timed bf16 again"))
    monkeypatch.setattr(hardware, "cpu_bf16_units", lambda: True)
    resumed = Trainer(cfg, out, resume=True, progress=False)
    assert resumed.cfg.bf16 == "auto" and resumed.bf16 is True
    # the same run moved to a CPU without bf16 units (where torch's bf16 update is
    # ~20x slower) continues in fp32
    monkeypatch.setattr(hardware, "cpu_bf16_units", lambda: False)
    moved = Trainer(cfg, out, resume=True, progress=False)
    assert moved.bf16 is False
    moved.train(max_updates=1)
    runtime = load_checkpoint(out)["runtime"]
    assert runtime["bf16"] is False and runtime["device"] == "cpu"
    # the card tells which updates ran in which precision (the resumes that ran no
    # update leave no span)
    assert runtime["precision_history"] == [[1, True], [3, False]]
    from heightnav.ship import precision_summary

    assert precision_summary(runtime) == "bf16 on for updates 1-2, off from update 3"
    # a run saved before the history was kept: what came before its resume is unknown
    del runtime["precision_history"]
    assert precision_summary(runtime) == "bf16 off when last saved"
    old = load_checkpoint(out)
    del old["runtime"]["precision_history"]
    _torch.save(old, out / "checkpoints" / "latest.pt")
    assert Trainer(cfg, out, resume=True, progress=False).precision_history == \
        [[1, None], [4, False]]
    assert precision_summary({"precision_history": [[1, None], [4, False]]}) == \
        "bf16 not recorded for updates 1-3, off from update 4"
    assert precision_summary({"precision_history": [[1, False]]}) == "bf16 off throughout"


def test_a_helper_seen_dying_a_moment_after_its_sockets_close_is_still_reported(tmp_path):
    """Rank 0's collective fails when a killed helper's sockets close, a moment before
    its exit status can be read; the report waits for it (the CI run that printed gloo's
    "Connection reset by peer" instead of the worker's exit)."""
    from heightnav.rl.workers import Helpers

    helpers = Helpers(2, {})
    try:
        helpers.procs.append(subprocess.Popen([sys.executable, "-c",
                                               "import time, sys; time.sleep(0.5); sys.exit(3)"]))
        assert helpers.failed() == []  # still running
        assert helpers.failed(wait_s=10.0) == ["worker 1 exited with 3"]
        slow = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
        helpers.procs[:] = [slow]
        t0 = time.monotonic()
        assert helpers.failed(wait_s=0.3) == [] and time.monotonic() - t0 < 5
    finally:
        helpers.stop(graceful=False)


def _torchrun(args, port, **kw):
    """``torchrun --nnodes 1 --nproc-per-node 2`` with a static rendezvous on this machine:
    the launch a cluster uses across nodes (env:// with MASTER_ADDR / MASTER_PORT)."""
    launcher = [sys.executable, "-m", "torch.distributed.run", "--nnodes", "1",
                "--nproc-per-node", "2", "--node-rank", "0", "--master-addr", "127.0.0.1",
                "--master-port", str(port), "-m", "heightnav.cli", *args]
    return subprocess.Popen(launcher, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, **kw)


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_torchrun_ranks_train_the_same_run_as_the_spawned_workers(tmp_path):
    """Two ranks started by torchrun (env:// rendezvous) train exactly what two spawned
    workers train: the same weights bit for bit, the same rows; rank 0 alone writes; a
    torchrun run resumes under torchrun; bad input on rank 0 ends every rank."""
    sets = [*TINY_SETS, "total_steps=768", "checkpoint_every=3"]
    spawned, launched = tmp_path / "spawned", tmp_path / "launched"
    proc = _run_cli(["train", "--out", str(spawned), "--no-progress", "--set", *sets])
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    proc = _torchrun(["train", "--out", str(launched), "--no-progress", "--set", *sets],
                     _free_port())
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    a, b = load_checkpoint(spawned), load_checkpoint(launched)
    untimed = lambda c: {k: v for k, v in c.items() if k != "wall_time"}  # noqa: E731
    assert b["config"]["workers"] == 2
    assert untimed(b["counters"]) == untimed(a["counters"])
    assert all(torch.equal(a["model"][k], b["model"][k]) for k in a["model"])
    rows = lambda run: [(r["update"], r["ep_reward_mean"])  # noqa: E731
                        for r in csv.DictReader(open(run / "progress.csv"))]
    assert rows(launched) == rows(spawned)
    proc = _torchrun(["train", "--resume", str(launched), "--no-progress", "--set",
                      "total_steps=1152"], _free_port())
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    assert load_checkpoint(launched)["counters"]["update"] == 9
    bad = _torchrun(["train", "--out", str(tmp_path / "bad"), "--no-progress", "--set",
                     *sets, "ppo.num_minibatches=16"], _free_port())
    log, _ = bad.communicate(timeout=120)  # every rank ends: a hang fails here
    assert bad.returncode != 0 and "num_minibatches" in log, log[-2000:]
    assert "rank 0 could not start the run" in log, log[-2000:]  # rank 1 was told why
