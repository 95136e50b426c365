"""Recurrent PPO straight on the batched simulator (no subprocess envs).

Read top to bottom: ``Trainer.train`` loops over updates; each update collects a
rollout of ``rollout_steps`` x ``num_envs`` steps (:meth:`Trainer._collect`), computes
GAE, and runs ``epochs`` passes of clipped PPO over minibatches of whole env sequences
(:meth:`Trainer._update`). Checkpoints hold everything needed to continue the same
schedule (``--resume``); Ctrl-C / SIGTERM write one before stopping.

With ``workers`` > 1 the same loop runs in W processes on W cores (data-parallel, see
:mod:`heightnav.rl.workers`): each holds num_envs / W envs; the reward normalizer, the
advantage normalization and the gradient are those of all envs. With ``device`` cuda
the networks, the rollout storage and the update run on the GPU, the simulator on the
CPU.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import math
import os
import signal
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.distributions import Categorical

from ..config import ScenarioConfig, load_scenario
from ..eval.metrics import summarize
from ..eval.runner import run_episodes
from ..policies import make, sensor_overrides
from ..policies.astar import PlannerObservations
from ..policies.base import RecurrentActorCritic
from ..seeds import TRAIN_SEED_STRIDE, VALIDATION_SEED_BASE, WORKER_SEED_STRIDE
from ..sim.env import BatchedNavEnv
from ..sim.mixture import MixedNavEnv
from ..sim.state import REWARD_TERMS
from . import hardware
from .checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from .config import TrainConfig, load_train_config
from .storage import RolloutBuffer, compute_gae
from .workers import Group, Helpers


class TrainingDiverged(RuntimeError):
    """A loss became NaN/inf; the last good checkpoint is kept."""


class RunningStd:
    """Running variance of the discounted return (for reward scaling)."""

    def __init__(self) -> None:
        self.mean, self.var, self.count = 0.0, 1.0, 1e-4

    def update(self, x: np.ndarray) -> None:
        self.update_moments(float(x.mean()), float(x.var()), x.size)

    def update_moments(self, b_mean: float, b_var: float, b_count: int) -> None:
        delta, total = b_mean - self.mean, self.count + b_count
        self.mean += delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var, self.count = m2 / total, total

    @property
    def std(self) -> float:
        return math.sqrt(self.var + 1e-8)


def clipped_policy_loss(advantages: torch.Tensor, ratio: torch.Tensor,
                        clip_coef: float) -> torch.Tensor:
    """PPO's clipped surrogate, as a loss: mean of max(-A r, -A clip(r, 1-c, 1+c)).

    The pessimistic bound: a ratio moved past 1 +- c in the direction the advantage
    favours earns nothing more (and no gradient)."""
    unclipped = -advantages * ratio
    clipped = -advantages * ratio.clamp(1 - clip_coef, 1 + clip_coef)
    return torch.max(unclipped, clipped).mean()


def value_loss(values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor,
               clip_coef: float | None) -> torch.Tensor:
    """0.5 * mean squared error to the returns; with ``clip_coef`` the larger of the
    errors of the new value and of the new value clipped to old +- clip_coef."""
    err = (values - returns) ** 2
    if clip_coef is not None:
        clipped = old_values + (values - old_values).clamp(-clip_coef, clip_coef)
        err = torch.max(err, (clipped - returns) ** 2)
    return 0.5 * err.mean()


def combine_moments(rows: torch.Tensor) -> tuple[float, float, int]:
    """Mean, population variance and count of the union of groups given as rows of
    (count, mean, M2 = sum of squared deviations), combined in row order (Chan et al.),
    so every rank computes the same numbers."""
    n, mean, m2 = 0.0, 0.0, 0.0
    for count, m, s2 in rows.tolist():
        if count == 0:
            continue
        total = n + count
        delta = m - mean
        mean += delta * count / total
        m2 += s2 + delta * delta * n * count / total
        n = total
    return mean, (m2 / n if n else 0.0), int(n)


def _moments(x: torch.Tensor) -> list[float]:
    x = x.double()
    mean = x.mean()
    return [float(x.numel()), float(mean), float(((x - mean) ** 2).sum())]


CSV_FIELDS = [
    "update", "timesteps", "fps", "wall_time", "learning_rate", "episodes",
    "ep_reward_mean", "ep_length_mean", "success_rate", "collision_rate",
    "human_collision_rate", "obstacle_collision_rate", "wall_collision_rate", "timeout_rate",
    *[f"term_{t}" for t in REWARD_TERMS],
    "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction",
    "explained_variance", "grad_norm", "rollout_s", "update_s",
]
MIX_FIELDS = ["update", "timesteps", "scenario", "episodes", "success_rate",
              "collision_rate", "timeout_rate"]
EVAL_FIELDS = ["update", "timesteps", "episodes", "success_rate", "collision_rate",
               "timeout_rate", "nav_time", "path_length", "mean_return"]


def lock_run_dir(out: Path):
    """An exclusive lock on ``out/.lock`` held while the returned file is open. A second
    trainer in the same folder fails at once; a lock left by a dead process is no lock
    (the OS releases it with the process)."""
    import fcntl

    handle = open(out / ".lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise RuntimeError(f"{out} is in use by a running heightnav train ({holder}): wait "
                           "for it or use another --out") from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"pid {os.getpid()}")
    handle.flush()
    return handle


class Trainer:
    """Trains ``cfg.policy`` on ``cfg.scenario``; writes everything under ``out_dir``.

    ``rank`` / ``world`` are set for the helper processes of a data-parallel run only
    (:mod:`heightnav.rl.workers`); the process a user starts is rank 0 and resolves the
    worker count itself.
    """

    def __init__(self, cfg: TrainConfig, out_dir: str | Path, resume: bool = False,
                 init: str | Path | None = None, progress: bool = True,
                 resume_overrides: list[str] | None = None, rank: int = 0,
                 world: int | None = None, bf16: bool | None = None) -> None:
        self.out = Path(out_dir)
        self.ckpt_dir = self.out / "checkpoints"
        self._worker_states: list[dict[str, Any]] | None = None
        ckpt = None
        if resume:
            ckpt = load_checkpoint(self.ckpt_dir / "latest.pt")
            # the stored config, optionally amended (e.g. total_steps=... to train longer)
            cfg = load_train_config(ckpt["config"], resume_overrides)
        elif rank == 0 and (self.ckpt_dir / "latest.pt").exists():
            raise FileExistsError(f"{self.out} already holds a run: use --resume or a new --out")
        self.device = hardware.resolve_device(cfg.device)
        if world is None:
            world = cfg.workers or self._auto_workers(cfg)
        if world > 1 and self.device.type != "cpu":
            raise ValueError(f"workers={world}: data-parallel workers are for CPU training; "
                             f"on {self.device} use workers=1")
        # the resolved count is part of the run (its config.yaml and checkpoints)
        cfg = dataclasses.replace(cfg, workers=world)
        self.cfg = cfg
        self.rank, self.world = rank, world
        self.group = Group(rank, world)  # helpers get their joined group before train()
        self.launched = False
        """True when torchrun started every rank (set with ``group`` by :func:`train`)."""
        self.start_sent = False  # a launched rank 0 has sent the others their start
        self.local_envs = cfg.num_envs // world
        self.progress = progress and rank == 0
        threads = cfg.torch_threads or (max(1, hardware.usable_cores() // world)
                                        if world > 1 else 0)
        if threads:
            torch.set_num_threads(threads)
        # the sensors the network reads, in every world it trains in
        policy_sensors = [f"{k}={v}" for k, v in sensor_overrides(cfg.policy).items()]
        self.scenario: ScenarioConfig = load_scenario(
            cfg.scenario, [*cfg.scenario_overrides, *policy_sensors])
        self.mix_scenarios: dict[str, ScenarioConfig] = {
            world.name: world for world, _ in cfg.mix_worlds(policy_sensors)}
        torch.manual_seed(cfg.seed)  # the same initial weights on every worker
        self.net: RecurrentActorCritic = make(cfg.policy, scenario=self.scenario,
                                              **cfg.policy_kwargs).to(self.device)
        self.optimizer = _adam(self.net, cfg.ppo.learning_rate, cfg.ppo.adam_eps)
        # worker 0 keeps the single-process run's seeds (one worker trains as before)
        self.generator = torch.Generator(self.device).manual_seed(cfg.seed + 1000 * rank)
        self.batch_steps = cfg.num_envs * cfg.rollout_steps
        self.num_updates = math.ceil(cfg.total_steps / self.batch_steps)
        self.update = 0
        self.global_step = 0
        self.episodes_done = 0
        self.next_seed = cfg.seed * TRAIN_SEED_STRIDE + rank * WORKER_SEED_STRIDE
        self.return_std = RunningStd()
        self.wall_time = 0.0
        self.recent: deque[dict[str, Any]] = deque(maxlen=cfg.stats_window)
        if init is not None:
            self._load_init(init)
        if ckpt is not None:
            self._restore(ckpt)
        # observations with the A* waypoints / pure-pursuit sub-goals the network reads;
        # final_obs of a truncated episode carries its own (for the bootstrap below)
        self.env = self._make_env(cfg)
        keys = self.net.obs_keys
        shapes = {k: v for k, v in self.env.observation_shapes().items() if k in keys}
        self.buffer = RolloutBuffer(shapes, cfg.rollout_steps, self.local_envs,
                                    self.net.hidden_size, self.device)
        if bf16 is None and ckpt is not None and cfg.bf16 == "auto" and \
                ckpt.get("runtime", {}).get("device") == self.device.type:
            bf16 = self._resumed_bf16(bool(ckpt["runtime"]["bf16"]))
        self.bf16 = self._choose_bf16() if bf16 is None else bf16
        self.precision_history = self._precision_history(ckpt)
        # a signal sets _signal_received at any moment; _stop_signal is the decision to
        # stop, taken by every rank at the same update from rank 0's gathered flag (a
        # rank that stopped on its own flag, read after the gather, would leave the
        # others in a collective it never joins)
        self._signal_received: int | None = None
        self._stop_signal: int | None = None

    def _make_env(self, cfg: TrainConfig) -> Any:
        """This worker's envs: of ``scenario``, or the worlds of ``mix`` side by side."""
        parts = cfg.mix_counts(self.local_envs)
        if len(parts) == 1:
            return PlannerObservations.for_policy(
                BatchedNavEnv(self.scenario, self.local_envs, autoreset=True), self.net)
        worlds = [self.scenario, *self.mix_scenarios.values()]
        return MixedNavEnv([
            PlannerObservations.for_policy(BatchedNavEnv(sc, n, autoreset=True), self.net)
            for sc, (_, n) in zip(worlds, parts, strict=True)])

    @staticmethod
    def _auto_workers(cfg: TrainConfig) -> int:
        if hardware.resolve_device(cfg.device).type != "cpu":
            return 1
        cores = hardware.usable_cores()
        for w in range(min(cores, cfg.num_envs // 64), 1, -1):
            if cfg.num_envs % (w * cfg.ppo.num_minibatches) == 0:
                return w
        return 1

    def _precision_history(self, ckpt: dict[str, Any] | None) -> list[list[Any]]:
        """Which precision ran which updates, as ``[first update, bf16]`` per change, for
        the model card: a run resumed on another machine can change precision. A run
        saved before this was recorded starts with ``[1, None]`` (not recorded)."""
        runtime = (ckpt or {}).get("runtime", {})
        history = [list(p) for p in runtime.get("precision_history", [])]
        if ckpt is not None and not history:
            history = [[1, None]]
        first = self.update + 1
        if history and history[-1][0] == first:
            history.pop()  # a resume that ran no update before this one
        if not history or history[-1][1] != self.bf16:
            history.append([first, bool(self.bf16)])
        return history

    def _resumed_bf16(self, saved: bool) -> bool:
        """The precision a resumed ``auto`` run keeps: the saved one (a re-timed choice
        could flip on noise and make a resume differ from an unbroken run), unless the
        run was saved in bf16 and moved to a CPU without bf16 units, where torch's bf16
        update is ~20x slower (measured: 14 s vs 0.7 s an update on an AVX2 EPYC)."""
        if saved and self.device.type == "cpu" and hardware.cpu_bf16_units() is False:
            print("resume: this CPU has no bf16 units (AMX / AVX512-BF16); the run "
                  "continues in fp32", file=sys.stderr, flush=True)
            return False
        return saved

    def _choose_bf16(self) -> bool:
        """The ``bf16`` setting resolved on this machine (rank 0; helpers are told)."""
        mode = self.cfg.bf16
        if mode != "auto":
            return mode == "on"
        if self.device.type == "cpu" and not hardware.cpu_bf16_units():
            return False  # no bf16 units: torch's bf16 is many times slower, no need to time
        return hardware.measure_bf16_gain(self._timed_update_step) >= 1.10

    def _timed_update_step(self, bf16: bool) -> None:
        """Forward + backward of one minibatch of the real network on synthetic
        observations (weights untouched: the gradient is thrown away)."""
        t_len = self.cfg.rollout_steps
        batch = max(1, self.local_envs // self.cfg.ppo.num_minibatches)
        gen = torch.Generator().manual_seed(0)
        obs = {}
        for k, v in self.buffer.obs.items():
            shape = (t_len, batch, *v.shape[2:])
            obs[k] = (torch.rand(shape, generator=gen) > 0.3 if v.dtype == torch.bool
                      else torch.rand(shape, generator=gen) * 4.0).to(self.device)
        state = self.net.initial_state(batch, self.device)
        starts = torch.zeros(t_len, batch, dtype=torch.bool, device=self.device)
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=bf16):
            out = self.net.forward_sequence(obs, state, starts)
        (out.logits.float().logsumexp(-1).mean() + out.value.float().square().mean()).backward()
        self.net.zero_grad(set_to_none=True)
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)

    # ------------------------------------------------------------------ public

    def train(self, max_updates: int | None = None) -> dict[str, Any]:
        """Train to the end of the schedule, or for at most ``max_updates`` updates in
        this call (the schedule stays the full run's; ``--resume`` continues it)."""
        cfg = self.cfg
        last_update = self.num_updates if max_updates is None else \
            min(self.num_updates, self.update + max_updates)
        lead = self.rank == 0
        lock = helpers = None
        csv_file = eval_file = mix_file = tb = bar = None
        old_handlers: dict = {}
        if lead:
            self.out.mkdir(parents=True, exist_ok=True)
            lock = lock_run_dir(self.out)  # one trainer per run folder
            # temp files of checkpoint writes a killed process left (save_checkpoint
            # names them .NAME.tmpPID); under the lock nobody else is writing
            for stray in self.ckpt_dir.glob(".*.tmp*") if self.ckpt_dir.is_dir() else ():
                stray.unlink()
            cfg.save(self.out / "config.yaml")
            self.scenario.save(self.out / "scenario.yaml")
            for k, sc in enumerate(self.mix_scenarios.values()):
                sc.save(self.out / f"scenario_mix{k + 1}.yaml")  # the mix's worlds as run
            csv_file, csv_writer = self._open_csv("progress.csv", CSV_FIELDS)
            if self.mix_scenarios:  # each world's rates of a mix, beside the mix's
                mix_file, mix_writer = self._open_csv("progress_mix.csv", MIX_FIELDS)
            eval_file, eval_writer = self._open_csv("eval.csv", EVAL_FIELDS)
            tb = self._tensorboard()
            old_handlers = self._install_signal_handlers()
            if self.world > 1:
                # the helpers start from rank 0's state (weights, optimizer, counters and
                # their own seed counters / RNGs as last gathered): the same whether this
                # is a fresh run, a resumed one or a later train() call of this object
                start_args = {"cfg": cfg.to_dict(), "out": str(self.out), "bf16": self.bf16,
                              "max_updates": max_updates, "state": self._checkpoint_data()}
                if self.launched:  # torchrun started every rank: they wait for these
                    from .workers import broadcast_start

                    broadcast_start(self.group, start_args)
                    self.start_sent = True
                else:
                    helpers = Helpers(self.world, start_args)
        healthy = False
        try:
            if helpers is not None:
                self.group = helpers.start()
            bar = self._progress_bar()
            obs = self._start_envs()
            state = self.net.initial_state(self.local_envs, self.device)
            start = torch.ones(self.local_envs, dtype=torch.bool, device=self.device)
            ep_return = np.zeros(self.local_envs)
            ep_terms = np.zeros((self.local_envs, len(REWARD_TERMS)))
            self._ep_terms: deque[np.ndarray] = deque(getattr(self, "_saved_terms", []),
                                                      maxlen=cfg.stats_window)
            self._disc_return = np.zeros(self.local_envs)
            row: dict[str, Any] = {}
            healthy = True
            while self.update < last_update and self._stop_signal is None:
                t0 = time.perf_counter()
                frac = 1.0 - self.update / self.num_updates
                lr = cfg.ppo.learning_rate * (frac if cfg.ppo.anneal_lr else 1.0)
                for group in self.optimizer.param_groups:
                    group["lr"] = lr
                obs, state, start, finished = self._collect(obs, state, start, ep_return,
                                                            ep_terms)
                t1 = time.perf_counter()
                losses = self._update()
                self._share_episodes(finished)
                losses["explained_variance"] = self._ev
                t2 = time.perf_counter()
                self.update += 1
                self.global_step += self.batch_steps
                self.wall_time += t2 - t0
                if lead:
                    row = self._log_row(lr, losses, t1 - t0, t2 - t1)
                    if self.update % cfg.log_every == 0 or self.update == self.num_updates:
                        csv_writer.writerow(row)
                        csv_file.flush()
                        if mix_file is not None:
                            mix_writer.writerows(self._mix_rows())
                            mix_file.flush()
                        if tb is not None:
                            for k, v in row.items():
                                if k not in ("update", "timesteps") and _finite(v):
                                    tb.add_scalar(f"train/{k}", v, self.global_step)
                    if bar is not None:
                        bar.update(self.batch_steps)
                        bar.set_postfix(fps=f"{row['fps']:.0f}",
                                        succ=f"{row['success_rate']:.2f}",
                                        rew=f"{row['ep_reward_mean']:.1f}")
                    if cfg.eval_every and self.update % cfg.eval_every == 0:
                        ev = self.evaluate()
                        eval_writer.writerow({k: ev.get(k, "") for k in EVAL_FIELDS})
                        eval_file.flush()
                        if tb is not None:
                            for k in EVAL_FIELDS[2:]:
                                if _finite(ev.get(k)):
                                    tb.add_scalar(f"eval/{k}", ev[k], self.global_step)
                if self.update % cfg.checkpoint_every == 0:
                    self.save()
        except TrainingDiverged:
            healthy = False  # keep the last good checkpoint: do not save these weights
            raise
        except BaseException as err:
            # one process alone may save (its own run); a group whose collectives broke
            # cannot agree on a state: its last periodic checkpoint stands
            healthy = healthy and self.world == 1
            # a broken collective: a helper died (give its exit a moment to show)
            failed = helpers.failed(wait_s=0.0 if isinstance(err, KeyboardInterrupt)
                                    else 5.0) if helpers is not None else []
            if failed and not isinstance(err, KeyboardInterrupt):
                raise RuntimeError(f"training stopped: {'; '.join(failed)}; the last "
                                   f"checkpoint is {self.ckpt_dir / 'latest.pt'}") from err
            raise
        finally:
            if healthy:
                self.save()
            if bar is not None:
                bar.close()
            for f in (csv_file, eval_file, mix_file):
                if f is not None:
                    f.close()
            if tb is not None:
                tb.close()
            if lead:
                self._restore_signal_handlers(old_handlers)
            if helpers is not None:
                helpers.stop(graceful=healthy)
                self.group.close()
            if lock is not None:
                lock.close()  # releases the lock
        return {"update": self.update, "timesteps": self.global_step,
                "stopped_by_signal": self._stop_signal, **row}

    @torch.no_grad()
    def evaluate(self, episodes: int | None = None) -> dict[str, Any]:
        """Greedy episodes on validation seeds (never used for training)."""
        n = self.cfg.eval_episodes if episodes is None else episodes
        seeds = VALIDATION_SEED_BASE + np.arange(n)
        records = run_episodes(self.net, self.scenario, seeds, num_envs=min(64, n),
                               deterministic=True, shortest_paths=False)
        self.net.train()
        out = summarize(records)
        out.update(update=self.update, timesteps=self.global_step)
        return out

    def save(self) -> Path | None:
        """Write ``checkpoints/update_NNNNNNN.pt`` and ``latest.pt``; keep the last few.
        In a data-parallel run every worker calls it (their seed counters and sampling
        RNGs are gathered) and rank 0 writes."""
        workers = self.group.gather(self._worker_state())
        if self.rank != 0:
            return None
        if len({w["weights"] for w in workers}) != 1:
            raise RuntimeError("data-parallel workers hold different weights: "
                               f"{[w['weights'] for w in workers]} (not saved)")
        self._worker_states = workers
        data = self._checkpoint_data()
        path = save_checkpoint(data, self.ckpt_dir / f"update_{self.update:07d}.pt")
        save_checkpoint(data, self.ckpt_dir / "latest.pt")
        numbered = sorted(self.ckpt_dir.glob("update_*.pt"))
        for old in numbered[: -self.cfg.keep_checkpoints]:
            old.unlink()
        return path

    def _worker_state(self) -> dict[str, Any]:
        return {"next_seed": self.next_seed, "generator": self.generator.get_state().cpu(),
                "weights": _checksum(self.net)}

    def _checkpoint_data(self) -> dict[str, Any]:
        """What a checkpoint holds: rank 0's state, and each worker's seed counter and
        sampling RNG as last gathered (a fresh run: rank 0's only; the others start
        their own blocks)."""
        workers = self._worker_states or [self._worker_state()]
        workers = [self._worker_state(), *workers[1:]]
        return {
            "config": self.cfg.to_dict(),
            "scenario": self.scenario.to_dict(),
            "model": {k: v.cpu() for k, v in self.net.state_dict().items()},
            "optimizer": _to_cpu(self.optimizer.state_dict()),
            "counters": {"update": self.update, "global_step": self.global_step,
                         "episodes_done": self.episodes_done, "next_seed": self.next_seed,
                         "wall_time": self.wall_time,
                         "worker_next_seeds": [w["next_seed"] for w in workers]},
            "reward_norm": [self.return_std.mean, self.return_std.var, self.return_std.count],
            # the logged rates' window: a resumed run's first rows continue it (not NaN)
            "recent": {"episodes": [_plain(r) for r in self.recent],
                       "terms": [[float(x) for x in t] for t in getattr(self, "_ep_terms", [])]},
            # what "auto" settled on: --resume keeps it (timing could decide otherwise)
            "runtime": {"bf16": self.bf16, "device": self.device.type,
                        "precision_history": self.precision_history},
            "rng": {"torch": torch.get_rng_state(), "generator": workers[0]["generator"],
                    "device": self.device.type,
                    "worker_generators": [w["generator"] for w in workers]},
        }

    # ------------------------------------------------------------------ rollout

    def _start_envs(self) -> dict[str, np.ndarray]:
        seeds = self.next_seed + np.arange(self.local_envs)
        self.next_seed += self.local_envs
        obs, _ = self.env.reset(seeds=seeds)
        # the env hands later episodes the next seeds after these
        return obs

    def _tensors(self, obs: dict[str, np.ndarray], idx: np.ndarray | None = None
                 ) -> dict[str, torch.Tensor]:
        out = {}
        for k in self.net.obs_keys:
            arr = obs[k] if idx is None else obs[k][idx]
            out[k] = torch.from_numpy(arr).to(self.device, non_blocking=True)
        return out

    @torch.no_grad()
    def _collect(self, obs, state, start, ep_return, ep_terms):
        cfg, buf, net = self.cfg, self.buffer, self.net
        gamma = cfg.ppo.gamma
        finished: list[tuple[dict[str, Any], np.ndarray]] = []
        self._return_moments: list[list[float]] = []
        self._rollout_start_std = copy.copy(self.return_std)
        buf.initial_state.copy_(state.float())
        for t in range(cfg.rollout_steps):
            o = self._tensors(obs)
            for k, v in o.items():
                buf.obs[k][t].copy_(v)
            buf.episode_starts[t] = start
            out = net(o, state, start)
            logits = out.logits.float()
            dist = Categorical(logits=logits)
            actions = _sample(logits, self.generator)
            buf.actions[t] = actions
            buf.log_probs[t] = dist.log_prob(actions)
            buf.values[t] = out.value.float()
            state = out.state
            obs, reward, term, trunc, info = self.env.step(actions.cpu().numpy())
            done = term | trunc
            ep_return += reward
            ep_terms += np.stack([info["reward_terms"][n] for n in REWARD_TERMS], axis=1)
            reward = reward.astype(np.float64)
            if cfg.ppo.bootstrap_truncated and trunc.any():
                idx = np.flatnonzero(trunc)
                final = self._tensors(info["final_obs"], idx)
                v_final = net(final, state[idx],
                              torch.zeros(len(idx), dtype=torch.bool, device=self.device))
                reward[idx] += (gamma * v_final.value.float().cpu().numpy()
                                * self._reward_scale())
            if cfg.ppo.normalize_rewards:
                self._disc_return = self._disc_return * gamma + reward
                self._update_return_std()
                self._disc_return[done] = 0.0
                reward = reward / self.return_std.std
            buf.rewards[t] = torch.from_numpy(reward.astype(np.float32)).to(self.device)
            buf.dones[t] = torch.from_numpy(done).to(self.device)
            start = buf.dones[t].clone()
            if done.any():
                for rec in info["episodes"]:
                    finished.append((rec, ep_terms[rec["env"]].copy()))
                ep_return[done] = 0.0
                ep_terms[done] = 0.0
                self.next_seed += int(done.sum())
        last_value = net(self._tensors(obs), state, start).value.float()
        adv, ret = compute_gae(buf.rewards, buf.values, buf.dones, last_value, gamma,
                               cfg.ppo.gae_lambda)
        buf.advantages.copy_(adv)
        buf.returns.copy_(ret)
        return obs, state, start, finished

    def _update_return_std(self) -> None:
        self.return_std.update(self._disc_return)
        if self.world > 1:
            # within a rollout each worker scales by its own envs' running std; the
            # moments are merged at the update into the normalizer of all envs
            self._return_moments.append(_moments(torch.from_numpy(self._disc_return)))

    def _share_episodes(self, finished: list[tuple[dict[str, Any], np.ndarray]]) -> None:
        """Once per update, one gather: every worker's finished episodes (to rank 0's
        statistics), rank 0's stop flag (all stop after the same update), the return
        moments of the rollout (the reward normalizer becomes that of all envs, exactly
        the single-process one at every update boundary) and those of the explained
        variance."""
        buf = self.buffer
        y, v = buf.returns.flatten().cpu(), buf.values.flatten().cpu()
        if self.world > 1:
            shared = self.group.gather((finished, self._signal_received,
                                        self._return_moments, [_moments(y), _moments(y - v)]))
        else:
            shared = [(finished, self._signal_received, [], [])]
        for eps, stop, _, _ in shared:
            if self.rank == 0:
                for rec, terms in eps:
                    self.recent.append(rec)
                    self._ep_terms.append(terms)
            self.episodes_done += len(eps)
            if stop is not None and self._stop_signal is None:
                self._stop_signal = stop
        if self.world > 1:
            if self.cfg.ppo.normalize_rewards:
                std = self._rollout_start_std
                for step in zip(*[m for _, _, m, _ in shared], strict=True):
                    std.update_moments(*combine_moments(torch.tensor(step)))
                self.return_std = std
            var_y = combine_moments(torch.tensor([e[0] for *_, e in shared]))[1]
            var_r = combine_moments(torch.tensor([e[1] for *_, e in shared]))[1]
            self._ev = float("nan") if var_y == 0 else 1.0 - var_r / var_y
        else:
            var_y = y.var().item()
            self._ev = float("nan") if var_y == 0 else 1.0 - (y - v).var().item() / var_y

    def _reward_scale(self) -> float:
        # values are learned on the normalized scale; undo it before adding to a raw reward
        return self.return_std.std if self.cfg.ppo.normalize_rewards else 1.0

    # ------------------------------------------------------------------ update

    def _update(self) -> dict[str, float]:
        p, buf, net = self.cfg.ppo, self.buffer, self.net
        stats: dict[str, list[float]] = {k: [] for k in (
            "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "grad_norm")}
        params = [q for q in net.parameters() if q.requires_grad]
        for _epoch in range(p.epochs):
            kls = []
            batches = list(buf.minibatches(p.num_minibatches, self.generator))
            adv_stats = self._advantage_stats([idx for idx, _ in batches])
            for (idx, obs), (adv_mean, adv_std) in zip(batches, adv_stats, strict=True):
                with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
                    out = net.forward_sequence(obs, buf.initial_state[idx],
                                               buf.episode_starts[:, idx])
                logits, values = out.logits.float(), out.value.float()
                dist = Categorical(logits=logits)
                actions = buf.actions[:, idx]
                log_ratio = dist.log_prob(actions) - buf.log_probs[:, idx]
                ratio = log_ratio.exp()
                adv = buf.advantages[:, idx]
                if p.normalize_advantages:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8) if self.world == 1 else \
                        (adv - adv_mean) / (adv_std + 1e-8)
                pg_loss = clipped_policy_loss(adv, ratio, p.clip_coef)
                v_loss = value_loss(values, buf.values[:, idx], buf.returns[:, idx],
                                    p.clip_coef if p.clip_value else None)
                entropy = dist.entropy().mean()
                loss = pg_loss + p.value_coef * v_loss - p.entropy_coef * entropy
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - log_ratio).mean()
                    clip_frac = ((ratio - 1).abs() > p.clip_coef).float().mean()
                    mb_stats = torch.stack([pg_loss, v_loss, entropy, approx_kl, clip_frac,
                                            (~torch.isfinite(loss)).float()]).detach()
                if self.world == 1 and not torch.isfinite(loss):
                    self._diverged(pg_loss.item(), v_loss.item())
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                if self.world > 1:
                    mb_stats = self._average_gradients(params, mb_stats)
                    if mb_stats[5] > 0:
                        self._diverged(float(mb_stats[0]), float(mb_stats[1]))
                grad_norm = torch.nn.utils.clip_grad_norm_(params, p.max_grad_norm)
                self.optimizer.step()
                values_out = mb_stats.tolist()
                kls.append(values_out[3])
                for k, v in zip(("policy_loss", "value_loss", "entropy", "approx_kl",
                                 "clip_fraction"), values_out, strict=False):
                    stats[k].append(v)
                stats["grad_norm"].append(float(grad_norm))
            if p.target_kl and np.mean(kls) > p.target_kl:
                break
        return {k: float(np.mean(v)) for k, v in stats.items()}

    def _advantage_stats(self, batches: list[torch.Tensor]) -> list[tuple[float, float]]:
        """Mean and std (unbiased, as Tensor.std) of the advantages of each minibatch of
        this epoch over all workers' shares: one collective per epoch. A single process
        standardizes inside the loop instead (the same numbers as always)."""
        if self.world == 1 or not self.cfg.ppo.normalize_advantages:
            return [(0.0, 1.0)] * len(batches)
        rows = torch.zeros(len(batches), self.world, 3, dtype=torch.float64)
        for i, idx in enumerate(batches):
            rows[i, self.rank] = torch.tensor(_moments(self.buffer.advantages[:, idx].cpu()))
        self.group.sum_(rows)
        out = []
        for i in range(len(batches)):
            mean, var, count = combine_moments(rows[i])
            out.append((mean, math.sqrt(var * count / max(count - 1, 1))))
        return out

    def _average_gradients(self, params: list[torch.Tensor], mb_stats: torch.Tensor
                           ) -> torch.Tensor:
        """One all-reduce of every gradient with the minibatch statistics appended;
        returns the averaged statistics. Equal shares: the mean of the workers' mean
        losses is the loss of the whole minibatch."""
        grads = [q.grad if q.grad is not None else torch.zeros_like(q) for q in params]
        flat = torch.cat([g.reshape(-1) for g in grads] + [mb_stats.float()])
        self.group.sum_(flat).div_(self.world)
        offset = 0
        for q, g in zip(params, grads, strict=True):
            n = g.numel()
            q.grad = flat[offset:offset + n].view_as(q).clone()
            offset += n
        return flat[offset:]

    def _diverged(self, pg: float, vl: float) -> None:
        raise TrainingDiverged(
            f"non-finite loss at update {self.update} (policy {pg}, value {vl}); the last "
            f"good checkpoint is {self.ckpt_dir / 'latest.pt'}")

    # ------------------------------------------------------------------ bookkeeping

    def _log_row(self, lr: float, losses: dict[str, float], rollout_s: float,
                 update_s: float) -> dict[str, Any]:
        stats = summarize(self.recent) if self.recent else {}
        lengths = [r["steps"] for r in self.recent]
        terms = np.mean(self._ep_terms, axis=0) if self._ep_terms else \
            np.full(len(REWARD_TERMS), np.nan)
        row: dict[str, Any] = {
            "update": self.update, "timesteps": self.global_step,
            "fps": self.batch_steps / max(rollout_s + update_s, 1e-9),
            "wall_time": self.wall_time, "learning_rate": lr, "episodes": self.episodes_done,
            "ep_reward_mean": stats.get("mean_return", float("nan")),
            "ep_length_mean": float(np.mean(lengths)) if lengths else float("nan"),
        }
        for k in ("success_rate", "collision_rate", "human_collision_rate",
                  "obstacle_collision_rate", "wall_collision_rate", "timeout_rate"):
            row[k] = stats.get(k, float("nan"))
        for name, value in zip(REWARD_TERMS, terms, strict=True):
            row[f"term_{name}"] = float(value)
        row.update(losses)
        row["rollout_s"], row["update_s"] = rollout_s, update_s
        return row

    def _mix_rows(self) -> list[dict[str, Any]]:
        """Per world of a mix: the rates of its episodes in the recent window."""
        rows = []
        for name in [self.scenario.name, *self.mix_scenarios]:
            eps = [r for r in self.recent if r.get("scenario") == name]
            stats = summarize(eps) if eps else {}
            rows.append({"update": self.update, "timesteps": self.global_step,
                         "scenario": name, "episodes": len(eps),
                         **{k: stats.get(k, float("nan")) for k in MIX_FIELDS[4:]}})
        return rows

    def _open_csv(self, name: str, fields: list[str]):
        path = self.out / name
        new = not path.exists() or path.stat().st_size == 0
        if not new:
            # a resumed run appends; drop rows written after the checkpoint we resume from
            with open(path, newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(r["update"]) <= self.update]
            with open(path, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=fields)
                w.writeheader()
                w.writerows(rows)
        f = open(path, "a", newline="")
        writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        if new:
            writer.writeheader()
        return f, writer

    def _tensorboard(self):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:  # tensorboard is a dependency; tolerate its absence anyway
            return None
        return SummaryWriter(str(self.out / "tb"))

    def _progress_bar(self):
        if not self.progress:
            return None
        from tqdm import tqdm

        return tqdm(total=self.num_updates * self.batch_steps, initial=self.global_step,
                    unit="step", unit_scale=True, dynamic_ncols=True)

    def request_stop(self, signum: int) -> None:
        """Stop after the current update and write a checkpoint (what SIGINT/SIGTERM
        do). In a data-parallel run the request travels with the update's gather, so all
        ranks stop after the same update; alone, the run stops after this one."""
        self._signal_received = signum
        if self.world == 1:
            self._stop_signal = signum

    def _install_signal_handlers(self):
        def handler(signum, frame):
            if self._signal_received is not None:
                raise KeyboardInterrupt
            self.request_stop(signum)
            print(f"\nsignal {signum}: finishing this update, then writing a checkpoint")

        old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                old[sig] = signal.signal(sig, handler)
            except ValueError:  # not the main thread
                pass
        return old

    def _restore_signal_handlers(self, old) -> None:
        for sig, h in old.items():
            signal.signal(sig, h)

    def _restore(self, ckpt: dict[str, Any]) -> None:
        self.net.load_state_dict(ckpt["model"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        _prefer_fused(self.optimizer)  # a stored param group may name another kernel
        c = ckpt["counters"]
        self.update, self.global_step = int(c["update"]), int(c["global_step"])
        self.episodes_done = int(c["episodes_done"])
        self.wall_time = float(c.get("wall_time", 0.0))
        self.return_std.mean, self.return_std.var, self.return_std.count = ckpt["reward_norm"]
        recent = ckpt.get("recent", {})
        self.recent.extend(recent.get("episodes", []))
        self._saved_terms = [np.asarray(t) for t in recent.get("terms", [])]
        torch.set_rng_state(ckpt["rng"]["torch"])
        # a worker the stored run did not have (resumed with more workers) starts its own
        # seed block and keeps its seeded generator
        seeds = c.get("worker_next_seeds", [c["next_seed"]])
        gens = ckpt["rng"].get("worker_generators", [ckpt["rng"]["generator"]])
        self._worker_states = [{"next_seed": int(n), "generator": g}
                               for n, g in zip(seeds, gens, strict=False)]
        if self.rank < len(seeds):
            self.next_seed = int(seeds[self.rank])
        same_kind = ckpt["rng"].get("device", "cpu") == self.device.type
        if self.rank < len(gens) and same_kind:
            self.generator.set_state(gens[self.rank].to(self.generator.get_state().device))
        elif self.rank < len(gens):
            # a CUDA generator state does not load into a CPU generator (and back):
            # reseed deterministically from the run seed and the update reached
            self.generator.manual_seed(self.cfg.seed + 1000 * self.rank + self.update)

    def _load_init(self, init: str | Path) -> None:
        data = load_checkpoint(init)
        if data["config"]["policy"] != self.cfg.policy:
            raise CheckpointError(f"--init {init}: holds a {data['config']['policy']!r} "
                                  f"network, this run trains {self.cfg.policy!r}")
        self.net.load_state_dict(data["model"])


def _adam(net: torch.nn.Module, lr: float, eps: float) -> torch.optim.Adam:
    """Adam with torch's fused kernel where this torch has it for the device (one kernel
    for all parameters: 4x faster steps on CPU than the per-tensor loop, same rule)."""
    try:
        return torch.optim.Adam(net.parameters(), lr=lr, eps=eps, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(net.parameters(), lr=lr, eps=eps)


def _prefer_fused(optimizer: torch.optim.Optimizer) -> None:
    probe = next(iter(optimizer.param_groups[0]["params"]))
    try:
        torch.optim.Adam([torch.zeros(1, device=probe.device)], fused=True)
    except (RuntimeError, TypeError, ValueError):
        return
    for group in optimizer.param_groups:
        group["fused"], group["foreach"] = True, None


def _checksum(net: torch.nn.Module) -> float:
    """A float that changes with any weight (the workers' weights must stay equal)."""
    with torch.no_grad():
        return float(sum(p.double().sum() + p.double().square().sum()
                         for p in net.parameters()))


def _plain(obj: Any) -> Any:
    """An episode record in plain Python types (a checkpoint loads with weights_only)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _to_cpu(obj: Any) -> Any:
    if isinstance(obj, torch.Tensor):
        return obj.cpu()
    if isinstance(obj, dict):
        return {k: _to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_to_cpu(v) for v in obj]
    return obj


def _sample(logits: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Categorical sample from the trainer's own generator (reproducible, no global RNG)."""
    probs = torch.softmax(logits, dim=-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(-1)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def train(config: str | Path | TrainConfig | None = None, out: str | Path = "runs/height",
          overrides: list[str] | None = None, resume: bool = False,
          init: str | Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Entry point of ``heightnav train``. Under torchrun (``RANK`` / ``WORLD_SIZE`` /
    ``MASTER_ADDR`` / ``MASTER_PORT`` set) every process is one rank of the data-parallel
    group: rank 0 resolves the run (config, checkpoint) and writes it; the others train
    what it sends them."""
    from .workers import launched_rank

    launch = launched_rank()
    if launch is not None:
        return _train_launched(*launch, config, out, overrides, resume, init, progress)
    if resume:
        return Trainer(TrainConfig(), out, resume=True, progress=progress,
                       resume_overrides=overrides).train()
    return Trainer(_config(config, overrides), out, init=init, progress=progress).train()


def _config(config: str | Path | TrainConfig | None, overrides: list[str] | None
            ) -> TrainConfig:
    if isinstance(config, TrainConfig):
        return config.validate()
    return load_train_config(config, overrides)


def _train_launched(rank: int, world: int, config, out, overrides, resume, init,
                    progress) -> dict[str, Any]:
    """One rank of a torchrun launch (:func:`heightnav.rl.workers.join_launched_group`)."""
    from .workers import broadcast_start, join_launched_group

    group = join_launched_group(rank, world)
    if rank > 0:
        from .helper import launched_helper_main

        return launched_helper_main(rank, world, group)
    trainer = None
    # the ranks are the run's workers: the config's own rules check that they fit
    # (num_envs splits over them and the minibatches; CPU only)
    ranks = [*(overrides or []), f"workers={world}"]
    try:
        if resume:
            trainer = Trainer(TrainConfig(), out, resume=True, progress=progress,
                              resume_overrides=ranks, world=world)
        elif isinstance(config, TrainConfig):
            trainer = Trainer(dataclasses.replace(config, workers=world).validate(), out,
                              init=init, progress=progress, world=world)
        else:
            trainer = Trainer(load_train_config(config, ranks), out, init=init,
                              progress=progress, world=world)
        trainer.group, trainer.launched = group, True
        return trainer.train()
    except BaseException as err:
        if trainer is None or not trainer.start_sent:
            # the other ranks wait for rank 0's start: tell them why there is none
            broadcast_start(group, {"error": f"{type(err).__name__}: {err}"})
        raise
    finally:
        group.close()
