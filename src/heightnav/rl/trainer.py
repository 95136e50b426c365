"""The training loop around :class:`~heightnav.rl.ppo.PPO`: updates to the end of the
schedule, resume, signals, the data-parallel group, and the callbacks
(:mod:`heightnav.rl.callbacks`) that log, evaluate and checkpoint.

Checkpoints hold everything needed to continue the same schedule (``--resume``);
Ctrl-C / SIGTERM write one before stopping. With ``workers`` > 1 the same loop runs in
W processes on W cores (:mod:`heightnav.rl.workers`): each holds num_envs / W envs. With
``device`` cuda the networks, the rollout storage and the update run on the GPU, the
simulator on the CPU.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..config import ScenarioConfig
from ..core.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from ..core.metrics import summarize
from ..policies import make, sensor_override_args
from ..policies.astar import PlannerObservations
from ..policies.base import RecurrentActorCritic
from ..policies.episodes import run_episodes
from ..seeds import TRAIN_SEED_STRIDE, VALIDATION_SEED_BASE, WORKER_SEED_STRIDE
from ..sim.env import BatchedNavEnv
from ..sim.mixture import MixedNavEnv
from ..sim.state import REWARD_TERMS
from ..sim.world import World, build_world, compile_world
from . import hardware, precision
from .average import WeightAverage
from .callbacks import MIX_FIELDS, Callback, default_callbacks
from .config import TrainConfig, load_train_config
from .ppo import PPO, RunningStd, TrainingDiverged, prefer_fused
from .workers import Group, Helpers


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
    worker count itself. ``callbacks``: :func:`~heightnav.rl.callbacks.default_callbacks`
    unless given.
    """

    def __init__(self, cfg: TrainConfig, out_dir: str | Path, resume: bool = False,
                 init: str | Path | None = None, progress: bool = True,
                 resume_overrides: list[str] | None = None, rank: int = 0,
                 world: int | None = None, bf16: bool | None = None,
                 callbacks: list[Callback] | None = None) -> None:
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
        self.rank, self.workers = rank, world
        self.callbacks = default_callbacks() if callbacks is None else list(callbacks)
        self.launched = False
        """True when torchrun started every rank (set with ``group`` by ``train``)."""
        self.start_sent = False  # a launched rank 0 has sent the others their start
        self.local_envs = cfg.num_envs // world
        self.progress = progress and rank == 0
        threads = cfg.torch_threads or (max(1, hardware.usable_cores() // world)
                                        if world > 1 else 0)
        if threads:
            torch.set_num_threads(threads)
        # the sensors the network reads, in every world it trains in
        policy_sensors = sensor_override_args(cfg.policy)
        self.world: World = build_world(cfg.scenario, [*cfg.scenario_overrides,
                                                        *policy_sensors])
        """The training scenario, compiled once; its envs, network and evaluation share it."""
        self.scenario: ScenarioConfig = self.world.cfg
        self.mix_worlds: dict[str, World] = {
            mixed.name: compile_world(mixed) for mixed, _ in cfg.mix_worlds(policy_sensors)}
        torch.manual_seed(cfg.seed)  # the same initial weights on every worker
        net: RecurrentActorCritic = make(cfg.policy, scenario=self.world,
                                         **cfg.policy_kwargs).to(self.device)
        # worker 0 keeps the single-process run's seeds (one worker trains as before)
        generator = torch.Generator(self.device).manual_seed(cfg.seed + 1000 * rank)
        self.ppo = PPO(net, cfg.ppo, cfg.rollout_steps, self.device, generator,
                       Group(rank, world))  # helpers get their joined group before train()
        # the policy the run evaluates and stores, when it is an average (rank 0's)
        self.average = WeightAverage(net, make(cfg.policy, scenario=self.world,
                                               **cfg.policy_kwargs).to(self.device),
                                     cfg.weight_average) \
            if cfg.weight_average and rank == 0 else None
        self.batch_steps = cfg.num_envs * cfg.rollout_steps
        self.num_updates = math.ceil(cfg.total_steps / self.batch_steps)
        self.update = 0
        self.global_step = 0
        self.episodes_done = 0
        self.next_seed = cfg.seed * TRAIN_SEED_STRIDE + rank * WORKER_SEED_STRIDE
        self.wall_time = 0.0
        self.recent: deque[dict[str, Any]] = deque(maxlen=cfg.stats_window)
        if init is not None:
            self._load_init(init)
            if self.average is not None:
                self.average.net.load_state_dict(self.net.state_dict())
        if ckpt is not None:
            self._restore(ckpt)
        # observations with the A* waypoints / pure-pursuit sub-goals the network reads;
        # final_obs of a truncated episode carries its own (for the bootstrap)
        self.env = self._make_env(cfg)
        self.ppo.make_buffer(self.env.observation_shapes(), self.local_envs)
        if bf16 is None and ckpt is not None and cfg.bf16 == "auto" and \
                ckpt.get("runtime", {}).get("device") == self.device.type:
            bf16 = precision.resumed_bf16(bool(ckpt["runtime"]["bf16"]), self.device)
        self.ppo.bf16 = precision.choose_bf16(cfg.bf16, self.device,
                                              self.ppo.timed_update_step) \
            if bf16 is None else bf16
        self.precision_history = precision.history(ckpt, self.update + 1, self.bf16)
        # a signal sets _signal_received at any moment; _stop_signal is the decision to
        # stop, taken by every rank at the same update from rank 0's gathered flag (a
        # rank that stopped on its own flag, read after the gather, would leave the
        # others in a collective it never joins)
        self._signal_received: int | None = None
        self._stop_signal: int | None = None

    # the algorithm's state, by the names the rest of heightnav reads
    net = property(lambda self: self.ppo.net)
    optimizer = property(lambda self: self.ppo.optimizer)
    buffer = property(lambda self: self.ppo.buffer)
    generator = property(lambda self: self.ppo.generator)
    return_std = property(lambda self: self.ppo.return_std)
    bf16 = property(lambda self: self.ppo.bf16)

    @property
    def policy_net(self) -> RecurrentActorCritic:
        """The policy the run evaluates and stores: the weights' average, if kept."""
        return self.average.net if self.average is not None else self.net

    @property
    def group(self) -> Group:
        return self.ppo.group

    @group.setter
    def group(self, group: Group) -> None:
        self.ppo.group = group

    def _make_env(self, cfg: TrainConfig) -> Any:
        """This worker's envs: of ``scenario``, or the worlds of ``mix`` side by side."""
        parts = cfg.mix_counts(self.local_envs)
        if len(parts) == 1:
            return PlannerObservations.for_policy(
                BatchedNavEnv(self.world, self.local_envs, autoreset=True), self.net)
        worlds = [self.world, *self.mix_worlds.values()]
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

    # ------------------------------------------------------------------ the loop

    def train(self, max_updates: int | None = None) -> dict[str, Any]:
        """Train to the end of the schedule, or for at most ``max_updates`` updates in
        this call (the schedule stays the full run's; ``--resume`` continues it)."""
        cfg = self.cfg
        last_update = self.num_updates if max_updates is None else \
            min(self.num_updates, self.update + max_updates)
        lead = self.rank == 0
        lock = helpers = None
        old_handlers: dict = {}
        started: list[Callback] = []
        if lead:
            lock = self._prepare_run_dir()
            old_handlers = self._install_signal_handlers()
            helpers = self._start_helpers(max_updates)
        healthy = False
        try:
            if helpers is not None:
                self.group = helpers.start()
            for cb in self.callbacks:
                cb.on_start(self)
                started.append(cb)
            obs = self._start_envs()
            state = self.net.initial_state(self.local_envs, self.device)
            start = torch.ones(self.local_envs, dtype=torch.bool, device=self.device)
            ep_return = np.zeros(self.local_envs)
            ep_terms = np.zeros((self.local_envs, len(REWARD_TERMS)))
            disc_return = np.zeros(self.local_envs)
            self._ep_terms: deque[np.ndarray] = deque(getattr(self, "_saved_terms", []),
                                                      maxlen=cfg.stats_window)
            row: dict[str, Any] = {}
            healthy = True
            while self.update < last_update and self._stop_signal is None:
                t0 = time.perf_counter()
                frac = 1.0 - self.update / self.num_updates
                lr = cfg.ppo.learning_rate * (frac if cfg.ppo.anneal_lr else 1.0)
                self.ppo.set_learning_rate(lr)
                obs, state, start, finished = self.ppo.collect(
                    self.env, obs, state, start, ep_return, ep_terms, disc_return)
                self.next_seed += self.ppo.episodes_ended
                t1 = time.perf_counter()
                try:
                    losses = self.ppo.update()
                except TrainingDiverged as err:
                    raise TrainingDiverged(
                        f"{err} at update {self.update}; the last good checkpoint is "
                        f"{self.ckpt_dir / 'latest.pt'}") from None
                self._share_episodes(finished)
                losses["explained_variance"] = self.ppo.explained_variance
                t2 = time.perf_counter()
                self.update += 1
                self.global_step += self.batch_steps
                if self.average is not None:
                    self.average.update(self.net, self.update)
                self.wall_time += t2 - t0
                row = self._log_row(lr, losses, t1 - t0, t2 - t1) if lead else {}
                for cb in self.callbacks:
                    cb.on_update(self, row)
        except TrainingDiverged:
            healthy = False  # keep the last good checkpoint: do not save these weights
            raise
        except BaseException as err:
            # one process alone may save (its own run); a group whose collectives broke
            # cannot agree on a state: its last periodic checkpoint stands
            healthy = healthy and self.workers == 1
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
            for cb in started:
                cb.on_end(self)
            if lead:
                self._restore_signal_handlers(old_handlers)
            if helpers is not None:
                helpers.stop(graceful=healthy)
                self.group.close()
            if lock is not None:
                lock.close()  # releases the lock
        return {"update": self.update, "timesteps": self.global_step,
                "stopped_by_signal": self._stop_signal, **row}

    def log_due(self) -> bool:
        """Whether this update's row is written (every ``log_every`` and the last)."""
        return self.update % self.cfg.log_every == 0 or self.update == self.num_updates

    def _prepare_run_dir(self):
        """Rank 0, before training: the folder locked, stray temp files gone, the run's
        config and scenarios written."""
        self.out.mkdir(parents=True, exist_ok=True)
        lock = lock_run_dir(self.out)  # one trainer per run folder
        # temp files of checkpoint writes a killed process left (save_checkpoint
        # names them .NAME.tmpPID); under the lock nobody else is writing
        for stray in self.ckpt_dir.glob(".*.tmp*") if self.ckpt_dir.is_dir() else ():
            stray.unlink()
        self.cfg.save(self.out / "config.yaml")
        self.scenario.save(self.out / "scenario.yaml")
        for k, mixed in enumerate(self.mix_worlds.values()):
            mixed.cfg.save(self.out / f"scenario_mix{k + 1}.yaml")  # the mix's worlds as run
        return lock

    def _start_helpers(self, max_updates: int | None) -> Helpers | None:
        """Rank 0 of a data-parallel run: the other ranks get rank 0's state (weights,
        optimizer, counters and their own seed counters / RNGs as last gathered): the
        same whether this is a fresh run, a resumed one or a later ``train`` call. Spawned
        helpers are returned (started inside the loop's ``try``); torchrun's ranks wait
        for a broadcast."""
        if self.workers == 1:
            return None
        start_args = {"cfg": self.cfg.to_dict(), "out": str(self.out), "bf16": self.bf16,
                      "max_updates": max_updates, "state": self._checkpoint_data()}
        if self.launched:
            from .workers import broadcast_start

            broadcast_start(self.group, start_args)
            self.start_sent = True
            return None
        return Helpers(self.workers, start_args)

    @torch.no_grad()
    def evaluate(self, episodes: int | None = None) -> dict[str, Any]:
        """Greedy episodes on validation seeds (never used for training)."""
        n = self.cfg.eval_episodes if episodes is None else episodes
        seeds = VALIDATION_SEED_BASE + np.arange(n)
        records = run_episodes(self.policy_net, self.world, seeds, num_envs=min(64, n),
                               deterministic=True, shortest_paths=False)
        self.net.train()
        out = summarize(records)
        out.update(update=self.update, timesteps=self.global_step)
        return out

    # ------------------------------------------------------------------ checkpoints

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
        every = self.cfg.keep_every
        for old in numbered[: -self.cfg.keep_checkpoints]:
            if not (every and int(old.stem.split("_")[1]) % every == 0):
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
            # the policy (the average, with weight_average); the optimizer's own
            # weights as train_model when they differ
            "model": {k: v.cpu() for k, v in self.policy_net.state_dict().items()},
            **({"train_model": {k: v.cpu() for k, v in self.net.state_dict().items()}}
               if self.average is not None else {}),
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

    def _restore(self, ckpt: dict[str, Any]) -> None:
        self.net.load_state_dict(ckpt.get("train_model", ckpt["model"]))
        if self.average is not None:
            # a run that had no average starts it from its last weights
            self.average.net.load_state_dict(ckpt["model"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        prefer_fused(self.optimizer)
        c = ckpt["counters"]
        self.update, self.global_step = int(c["update"]), int(c["global_step"])
        self.episodes_done = int(c["episodes_done"])
        self.wall_time = float(c.get("wall_time", 0.0))
        std = RunningStd()
        std.mean, std.var, std.count = ckpt["reward_norm"]
        self.ppo.return_std = std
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

    # ------------------------------------------------------------------ rollouts

    def _start_envs(self) -> dict[str, np.ndarray]:
        seeds = self.next_seed + np.arange(self.local_envs)
        self.next_seed += self.local_envs
        obs, _ = self.env.reset(seeds=seeds)
        # the env hands later episodes the next seeds after these
        return obs

    def _share_episodes(self, finished: list[tuple[dict[str, Any], np.ndarray]]) -> None:
        """Once per update, one gather: every worker's finished episodes (to rank 0's
        statistics), rank 0's stop flag (all stop after the same update) and the
        rollout's moments (:meth:`PPO.merge_rollout_moments`)."""
        if self.workers > 1:
            shared = self.group.gather((finished, self._signal_received,
                                        *self.ppo.rollout_moments()))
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
        self.ppo.merge_rollout_moments([m for _, _, m, _ in shared],
                                       [e for *_, e in shared])

    # ------------------------------------------------------------------ logged rows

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

    def mix_rows(self) -> list[dict[str, Any]]:
        """Per world of a mix: the rates of its episodes in the recent window."""
        rows = []
        for name in [self.scenario.name, *self.mix_worlds]:
            eps = [r for r in self.recent if r.get("scenario") == name]
            stats = summarize(eps) if eps else {}
            rows.append({"update": self.update, "timesteps": self.global_step,
                         "scenario": name, "episodes": len(eps),
                         **{k: stats.get(k, float("nan")) for k in MIX_FIELDS[4:]}})
        return rows

    # ------------------------------------------------------------------ signals

    def request_stop(self, signum: int) -> None:
        """Stop after the current update and write a checkpoint (what SIGINT/SIGTERM
        do). In a data-parallel run the request travels with the update's gather, so all
        ranks stop after the same update; alone, the run stops after this one."""
        self._signal_received = signum
        if self.workers == 1:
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
