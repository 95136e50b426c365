"""Recurrent PPO straight on the batched simulator (no subprocess envs).

Read top to bottom: ``Trainer.train`` loops over updates; each update collects a
rollout of ``rollout_steps`` x ``num_envs`` steps (:meth:`Trainer._collect`), computes
GAE, and runs ``epochs`` passes of clipped PPO over minibatches of whole env sequences
(:meth:`Trainer._update`). Checkpoints hold everything needed to continue the same
schedule (``--resume``); Ctrl-C / SIGTERM write one before stopping.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.distributions import Categorical

from ..config import (
    TRAIN_SEED_STRIDE,
    VALIDATION_SEED_BASE,
    ScenarioConfig,
    TrainConfig,
    load_scenario,
    load_train_config,
)
from ..eval.metrics import summarize
from ..eval.runner import run_episodes
from ..policies import make, sensor_overrides
from ..policies.astar import PLANNER_SHAPES, PlannerInputs
from ..policies.base import RecurrentActorCritic
from ..sim.env import BatchedNavEnv, observation_shapes
from ..sim.state import REWARD_TERMS
from .checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from .storage import RolloutBuffer, compute_gae


class TrainingDiverged(RuntimeError):
    """A loss became NaN/inf; the last good checkpoint is kept."""


class RunningStd:
    """Running variance of the discounted return (for reward scaling)."""

    def __init__(self) -> None:
        self.mean, self.var, self.count = 0.0, 1.0, 1e-4

    def update(self, x: np.ndarray) -> None:
        b_mean, b_var, b_count = float(x.mean()), float(x.var()), x.size
        delta, total = b_mean - self.mean, self.count + b_count
        self.mean += delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var, self.count = m2 / total, total

    @property
    def std(self) -> float:
        return math.sqrt(self.var + 1e-8)


CSV_FIELDS = [
    "update", "timesteps", "fps", "wall_time", "learning_rate", "episodes",
    "ep_reward_mean", "ep_length_mean", "success_rate", "collision_rate",
    "human_collision_rate", "obstacle_collision_rate", "wall_collision_rate", "timeout_rate",
    *[f"term_{t}" for t in REWARD_TERMS],
    "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction",
    "explained_variance", "grad_norm", "rollout_s", "update_s",
]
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
    """Trains ``cfg.policy`` on ``cfg.scenario``; writes everything under ``out_dir``."""

    def __init__(self, cfg: TrainConfig, out_dir: str | Path, resume: bool = False,
                 init: str | Path | None = None, progress: bool = True,
                 resume_overrides: list[str] | None = None) -> None:
        self.out = Path(out_dir)
        self.ckpt_dir = self.out / "checkpoints"
        ckpt = None
        if resume:
            ckpt = load_checkpoint(self.ckpt_dir / "latest.pt")
            # the stored config, optionally amended (e.g. total_steps=... to train longer)
            cfg = load_train_config(ckpt["config"], resume_overrides)
        elif (self.ckpt_dir / "latest.pt").exists():
            raise FileExistsError(f"{self.out} already holds a run: use --resume or a new --out")
        self.cfg = cfg
        self.progress = progress
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        overrides = [*cfg.scenario_overrides,
                     *[f"{k}={v}" for k, v in sensor_overrides(cfg.policy).items()]]
        self.scenario: ScenarioConfig = load_scenario(cfg.scenario, overrides)
        torch.manual_seed(cfg.seed)
        self.net: RecurrentActorCritic = make(cfg.policy, scenario=self.scenario,
                                              **cfg.policy_kwargs)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=cfg.ppo.learning_rate,
                                          eps=cfg.ppo.adam_eps)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.batch_steps = cfg.num_envs * cfg.rollout_steps
        self.num_updates = math.ceil(cfg.total_steps / self.batch_steps)
        self.update = 0
        self.global_step = 0
        self.episodes_done = 0
        self.next_seed = cfg.seed * TRAIN_SEED_STRIDE
        self.return_std = RunningStd()
        self.wall_time = 0.0
        if init is not None:
            self._load_init(init)
        if ckpt is not None:
            self._restore(ckpt)
        self.env = BatchedNavEnv(self.scenario, cfg.num_envs, autoreset=True)
        # A* waypoints / pure-pursuit sub-goals for the networks that read them
        self.planner_inputs = PlannerInputs.for_policy(self.env, self.net)
        keys = self.net.obs_keys
        shapes = {k: v for k, v in observation_shapes(self.scenario).items() if k in keys}
        shapes.update({k: v for k, v in PLANNER_SHAPES.items() if k in keys})
        self.buffer = RolloutBuffer(shapes, cfg.rollout_steps, cfg.num_envs,
                                    self.net.hidden_size)
        self.recent: deque[dict[str, Any]] = deque(maxlen=cfg.stats_window)
        self._stop_signal: int | None = None

    # ------------------------------------------------------------------ public

    def train(self, max_updates: int | None = None) -> dict[str, Any]:
        """Train to the end of the schedule, or for at most ``max_updates`` updates in
        this call (the schedule stays the full run's; ``--resume`` continues it)."""
        cfg = self.cfg
        last_update = self.num_updates if max_updates is None else \
            min(self.num_updates, self.update + max_updates)
        self.out.mkdir(parents=True, exist_ok=True)
        lock = lock_run_dir(self.out)  # one trainer per run folder
        # temp files of checkpoint writes a killed process left (save_checkpoint names
        # them .NAME.tmpPID); under the lock nobody else is writing
        for stray in self.ckpt_dir.glob(".*.tmp*") if self.ckpt_dir.is_dir() else ():
            stray.unlink()
        cfg.save(self.out / "config.yaml")
        self.scenario.save(self.out / "scenario.yaml")
        csv_file, csv_writer = self._open_csv("progress.csv", CSV_FIELDS)
        eval_file, eval_writer = self._open_csv("eval.csv", EVAL_FIELDS)
        tb = self._tensorboard()
        old_handlers = self._install_signal_handlers()
        bar = self._progress_bar()
        obs = self._start_envs()
        state = self.net.initial_state(cfg.num_envs)
        start = torch.ones(cfg.num_envs, dtype=torch.bool)
        ep_return = np.zeros(cfg.num_envs)
        ep_terms = np.zeros((cfg.num_envs, len(REWARD_TERMS)))
        self._ep_terms: deque[np.ndarray] = deque(maxlen=cfg.stats_window)
        self._disc_return = np.zeros(cfg.num_envs)
        row: dict[str, Any] = {}
        diverged = False
        try:
            while self.update < last_update and self._stop_signal is None:
                t0 = time.perf_counter()
                frac = 1.0 - self.update / self.num_updates
                lr = cfg.ppo.learning_rate * (frac if cfg.ppo.anneal_lr else 1.0)
                for group in self.optimizer.param_groups:
                    group["lr"] = lr
                obs, state, start = self._collect(obs, state, start, ep_return, ep_terms)
                t1 = time.perf_counter()
                losses = self._update()
                t2 = time.perf_counter()
                self.update += 1
                self.global_step += self.batch_steps
                self.wall_time += t2 - t0
                row = self._log_row(lr, losses, t1 - t0, t2 - t1)
                if self.update % cfg.log_every == 0 or self.update == self.num_updates:
                    csv_writer.writerow(row)
                    csv_file.flush()
                    if tb is not None:
                        for k, v in row.items():
                            if k not in ("update", "timesteps") and _finite(v):
                                tb.add_scalar(f"train/{k}", v, self.global_step)
                if bar is not None:
                    bar.update(self.batch_steps)
                    bar.set_postfix(fps=f"{row['fps']:.0f}", succ=f"{row['success_rate']:.2f}",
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
            diverged = True  # keep the last good checkpoint: do not save these weights
            raise
        finally:
            if not diverged:
                self.save()
            if bar is not None:
                bar.close()
            csv_file.close()
            eval_file.close()
            if tb is not None:
                tb.close()
            self._restore_signal_handlers(old_handlers)
            lock.close()  # releases the lock
        return {"update": self.update, "timesteps": self.global_step,
                "stopped_by_signal": self._stop_signal, **row}

    @torch.no_grad()
    def evaluate(self, episodes: int | None = None) -> dict[str, Any]:
        """Greedy episodes on validation seeds (never used for training)."""
        n = self.cfg.eval_episodes if episodes is None else episodes
        seeds = VALIDATION_SEED_BASE + np.arange(n)
        records = run_episodes(self.net, self.scenario, seeds, num_envs=min(64, n),
                               deterministic=True, bf16=self.cfg.bf16, shortest_paths=False)
        self.net.train()
        out = summarize(records)
        out.update(update=self.update, timesteps=self.global_step)
        return out

    def save(self) -> Path:
        """Write ``checkpoints/update_NNNNNNN.pt`` and ``latest.pt``; keep the last few."""
        data = {
            "config": self.cfg.to_dict(),
            "scenario": self.scenario.to_dict(),
            "model": self.net.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "counters": {"update": self.update, "global_step": self.global_step,
                         "episodes_done": self.episodes_done, "next_seed": self.next_seed,
                         "wall_time": self.wall_time},
            "reward_norm": [self.return_std.mean, self.return_std.var, self.return_std.count],
            "rng": {"torch": torch.get_rng_state(), "generator": self.generator.get_state()},
        }
        path = save_checkpoint(data, self.ckpt_dir / f"update_{self.update:07d}.pt")
        save_checkpoint(data, self.ckpt_dir / "latest.pt")
        numbered = sorted(self.ckpt_dir.glob("update_*.pt"))
        for old in numbered[: -self.cfg.keep_checkpoints]:
            old.unlink()
        return path

    # ------------------------------------------------------------------ rollout

    def _start_envs(self) -> dict[str, np.ndarray]:
        b = self.cfg.num_envs
        seeds = self.next_seed + np.arange(b)
        self.next_seed += b
        obs, _ = self.env.reset(seeds=seeds)
        # the env hands later episodes the next seeds after these
        return self.planner_inputs(obs)

    def _tensors(self, obs: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        return {k: torch.from_numpy(obs[k]) for k in self.net.obs_keys}

    @torch.no_grad()
    def _collect(self, obs, state, start, ep_return, ep_terms):
        cfg, buf, net = self.cfg, self.buffer, self.net
        gamma = cfg.ppo.gamma
        buf.initial_state.copy_(state.float())
        for t in range(cfg.rollout_steps):
            o = self._tensors(obs)
            for k, v in o.items():
                buf.obs[k][t].copy_(v)
            buf.episode_starts[t] = start
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
                out = net(o, state, start)
            logits = out.logits.float()
            dist = Categorical(logits=logits)
            actions = _sample(logits, self.generator)
            buf.actions[t] = actions
            buf.log_probs[t] = dist.log_prob(actions)
            buf.values[t] = out.value.float()
            state = out.state
            obs, reward, term, trunc, info = self.env.step(actions.numpy())
            obs = self.planner_inputs(obs)
            if "final_obs" in info:
                info["final_obs"] = self.planner_inputs(info["final_obs"])
            done = term | trunc
            ep_return += reward
            ep_terms += np.stack([info["reward_terms"][n] for n in REWARD_TERMS], axis=1)
            reward = reward.astype(np.float64)
            if cfg.ppo.bootstrap_truncated and trunc.any():
                idx = np.flatnonzero(trunc)
                final = {k: torch.from_numpy(info["final_obs"][k][idx]) for k in net.obs_keys}
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
                    v_final = net(final, state[idx], torch.zeros(len(idx), dtype=torch.bool))
                reward[idx] += gamma * v_final.value.float().numpy() * self._reward_scale()
            if cfg.ppo.normalize_rewards:
                self._disc_return = self._disc_return * gamma + reward
                self.return_std.update(self._disc_return)
                self._disc_return[done] = 0.0
                reward = reward / self.return_std.std
            buf.rewards[t] = torch.from_numpy(reward.astype(np.float32))
            buf.dones[t] = torch.from_numpy(done)
            start = torch.from_numpy(done.copy())
            if done.any():
                for rec in info["episodes"]:
                    self.recent.append(rec)
                    self._ep_terms.append(ep_terms[rec["env"]].copy())
                self.episodes_done += len(info["episodes"])
                ep_return[done] = 0.0
                ep_terms[done] = 0.0
                self.next_seed += int(done.sum())
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
            last_value = net(self._tensors(obs), state, start).value.float()
        adv, ret = compute_gae(buf.rewards, buf.values, buf.dones, last_value, gamma,
                               cfg.ppo.gae_lambda)
        buf.advantages.copy_(adv)
        buf.returns.copy_(ret)
        return obs, state, start

    def _reward_scale(self) -> float:
        # values are learned on the normalized scale; undo it before adding to a raw reward
        return self.return_std.std if self.cfg.ppo.normalize_rewards else 1.0

    # ------------------------------------------------------------------ update

    def _update(self) -> dict[str, float]:
        cfg, p, buf, net = self.cfg, self.cfg.ppo, self.buffer, self.net
        stats: dict[str, list[float]] = {k: [] for k in (
            "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "grad_norm")}
        for _epoch in range(p.epochs):
            kls = []
            for idx, obs in buf.minibatches(p.num_minibatches, self.generator):
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
                    out = net.forward_sequence(obs, buf.initial_state[idx],
                                               buf.episode_starts[:, idx])
                logits, values = out.logits.float(), out.value.float()
                dist = Categorical(logits=logits)
                actions = buf.actions[:, idx]
                log_ratio = dist.log_prob(actions) - buf.log_probs[:, idx]
                ratio = log_ratio.exp()
                adv = buf.advantages[:, idx]
                if p.normalize_advantages:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg_loss = torch.max(-adv * ratio,
                                    -adv * ratio.clamp(1 - p.clip_coef, 1 + p.clip_coef)).mean()
                ret, old_v = buf.returns[:, idx], buf.values[:, idx]
                v_loss = (values - ret) ** 2
                if p.clip_value:
                    v_clipped = old_v + (values - old_v).clamp(-p.clip_coef, p.clip_coef)
                    v_loss = torch.max(v_loss, (v_clipped - ret) ** 2)
                v_loss = 0.5 * v_loss.mean()
                entropy = dist.entropy().mean()
                loss = pg_loss + p.value_coef * v_loss - p.entropy_coef * entropy
                if not torch.isfinite(loss):
                    raise TrainingDiverged(
                        f"non-finite loss at update {self.update} (policy {pg_loss.item()}, "
                        f"value {v_loss.item()}); the last good checkpoint is "
                        f"{self.ckpt_dir / 'latest.pt'}")
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                grad_norm = torch.nn.utils.clip_grad_norm_(net.parameters(), p.max_grad_norm)
                self.optimizer.step()
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - log_ratio).mean().item()
                    clip_frac = ((ratio - 1).abs() > p.clip_coef).float().mean().item()
                kls.append(approx_kl)
                for k, v in (("policy_loss", pg_loss.item()), ("value_loss", v_loss.item()),
                             ("entropy", entropy.item()), ("approx_kl", approx_kl),
                             ("clip_fraction", clip_frac), ("grad_norm", float(grad_norm))):
                    stats[k].append(v)
            if p.target_kl and np.mean(kls) > p.target_kl:
                break
        y, v = buf.returns.flatten(), buf.values.flatten()
        var_y = y.var().item()
        ev = float("nan") if var_y == 0 else 1.0 - (y - v).var().item() / var_y
        out = {k: float(np.mean(v)) for k, v in stats.items()}
        out["explained_variance"] = ev
        return out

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

    def _install_signal_handlers(self):
        def handler(signum, frame):
            if self._stop_signal is not None:
                raise KeyboardInterrupt
            self._stop_signal = signum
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
        c = ckpt["counters"]
        self.update, self.global_step = int(c["update"]), int(c["global_step"])
        self.episodes_done, self.next_seed = int(c["episodes_done"]), int(c["next_seed"])
        self.wall_time = float(c.get("wall_time", 0.0))
        self.return_std.mean, self.return_std.var, self.return_std.count = ckpt["reward_norm"]
        torch.set_rng_state(ckpt["rng"]["torch"])
        self.generator.set_state(ckpt["rng"]["generator"])

    def _load_init(self, init: str | Path) -> None:
        data = load_checkpoint(init)
        if data["config"]["policy"] != self.cfg.policy:
            raise CheckpointError(f"--init {init}: holds a {data['config']['policy']!r} "
                                  f"network, this run trains {self.cfg.policy!r}")
        self.net.load_state_dict(data["model"])


def _sample(logits: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Categorical sample from the trainer's own generator (reproducible, no global RNG)."""
    probs = torch.softmax(logits, dim=-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(-1)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def train(config: str | Path | TrainConfig | None = None, out: str | Path = "runs/height",
          overrides: list[str] | None = None, resume: bool = False,
          init: str | Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Entry point of ``heightnav train``."""
    if resume:
        return Trainer(TrainConfig(), out, resume=True, progress=progress,
                       resume_overrides=overrides).train()
    if isinstance(config, TrainConfig):
        cfg = config.validate()
    else:
        cfg = load_train_config(config, overrides)
    return Trainer(cfg, out, init=init, progress=progress).train()
