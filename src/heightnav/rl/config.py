"""Typed configuration of a training run: PPO's hyperparameters and the run's settings
(``heightnav train --config``). Validated at load time like scenarios
(:mod:`heightnav.config`), with the same ``field=value`` overrides.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..config import (
    ConfigError,
    _apply_overrides,
    _check,
    _from_dict,
    load_scenario,
    read_yaml_mapping,
)
from ..seeds import MAX_WORKERS


@dataclass
class PPOConfig:
    learning_rate: float = 3e-4
    """Adam step size at the start of training."""
    anneal_lr: bool = True
    """Decay the learning rate linearly to 0 over total_steps."""
    adam_eps: float = 1e-5
    """Adam epsilon."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    epochs: int = 4
    """Passes over each rollout."""
    num_minibatches: int = 4
    """Minibatches per epoch; each holds whole env sequences (num_envs / num_minibatches)."""
    clip_coef: float = 0.2
    """PPO ratio clip."""
    clip_value: bool = True
    """Clip the value update around the rollout's values (same clip_coef)."""
    value_coef: float = 0.5
    """Weight of the value loss."""
    entropy_coef: float = 0.01
    """Weight of the entropy bonus."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip."""
    normalize_advantages: bool = True
    """Standardize advantages per minibatch."""
    normalize_rewards: bool = False
    """Divide rewards by a running std of the discounted return."""
    target_kl: float = 0.0
    """Stop an update's epochs early once the approximate KL exceeds this (0: off)."""
    bootstrap_truncated: bool = True
    """On a time-out, bootstrap with the value of the final observation (not a terminal)."""


@dataclass
class TrainConfig:
    scenario: str = "train"
    """Scenario name or YAML path to train on."""
    scenario_overrides: list[str] = field(default_factory=list)
    """``section.field=value`` overrides of the scenario."""
    mix: dict[str, Any] = field(default_factory=dict)
    """Other worlds trained on at once, each with its share of the envs (on every
    worker): ``{replay_univ3: 0.25}`` (scenario name or YAML path -> share), or a world
    of its own name, ``{univ3_fast: {scenario: replay_univ3, share: 0.25, overrides:
    [humans.replay.playback_rate=1.5]}}``. ``scenario`` runs the rest and is the one of
    validation episodes and of the checkpoint. Every world must observe the same shapes:
    cap a larger crowd with ``sensors.max_humans`` (``mix_overrides``)."""
    mix_overrides: list[str] = field(default_factory=list)
    """``section.field=value`` overrides of every ``mix`` world (before its own)."""
    policy: str = "height"
    """Registered network name (heightnav.policies.NETWORKS)."""
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the network (sizes, ablation switches)."""
    seed: int = 0
    """Run seed: torch init and the training episode seeds (0 <= seed < 1000)."""
    total_steps: int = 20_000_000
    """Environment steps to train for."""
    num_envs: int = 64
    """Environments stepped together in one batched simulator."""
    rollout_steps: int = 32
    """Steps per env per update (the PPO sequence length)."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    bf16: str = "auto"
    """bfloat16 autocast of the PPO update (weights and optimizer stay fp32): ``on``,
    ``off`` or ``auto``. ``auto`` is on for a GPU; on a CPU it is off unless the CPU has
    bf16 units (AMX / AVX512-BF16) *and* a timed update step of the network is >= 10%
    faster under bf16 (on an AVX2-only CPU torch's bf16 matmul is ~45x slower). The
    rollout's batched forwards stay fp32 on a CPU: bf16 did not speed them up there.
    (``true`` / ``false`` read as on / off.)"""
    device: str = "auto"
    """Where the networks, rollout storage and update run: ``auto`` (a GPU when there is
    one), ``cpu``, ``cuda`` or ``cuda:N``. The simulator always runs on the CPU.
    Checkpoints load on either."""
    workers: int = 0
    """Trainer processes on the CPU (data-parallel PPO): each steps num_envs / workers
    envs and computes the gradient of its share of every minibatch; the shares are
    averaged before one Adam step, the same on every process, so the learning per sample
    is the one of a single process. 0 = one per usable core, at most one per 64 envs
    (1 on a GPU). A run keeps its worker count on --resume (the episode seeds of each
    worker are a stream of their own)."""
    torch_threads: int = 0
    """torch intra-op threads per worker; 0: the usable cores divided among the workers."""
    weight_average: float = 0.0
    """Decay per update of a moving average of the network's weights, which is then the
    policy: evaluated during training, stored as the checkpoint's model, shipped (0: off;
    0.99 averages over ~the last 100 updates). Training goes on from the last weights."""
    checkpoint_every: int = 50
    """Write a checkpoint every this many updates (and on Ctrl-C / SIGTERM / the end)."""
    keep_checkpoints: int = 5
    """Numbered checkpoints kept (the paper selects the best of the last five)."""
    keep_every: int = 0
    """Also keep, beyond the last ``keep_checkpoints``, every numbered checkpoint whose
    update is a multiple of this (0: none): the milestones of a long run, e.g. to test
    it at several budgets."""
    eval_every: int = 200
    """Greedy evaluation on validation seeds every this many updates (0: off)."""
    eval_episodes: int = 100
    """Episodes per evaluation."""
    log_every: int = 1
    """Write a CSV / TensorBoard row every this many updates."""
    stats_window: int = 200
    """Recent episodes behind the logged success / collision / timeout rates."""

    def validate(self) -> TrainConfig:
        _check(self.total_steps >= 1, "total_steps", self.total_steps, "must be >= 1")
        _check(self.num_envs >= 1, "num_envs", self.num_envs, "must be >= 1")
        _check(self.rollout_steps >= 1, "rollout_steps", self.rollout_steps, "must be >= 1")
        _check(0 <= self.seed < 1000, "seed", self.seed, "must be in [0, 1000)")
        p = self.ppo
        _check(p.num_minibatches >= 1 and self.num_envs % p.num_minibatches == 0,
               "ppo.num_minibatches", p.num_minibatches,
               f"must be >= 1 and divide num_envs={self.num_envs}")
        _check(p.epochs >= 1, "ppo.epochs", p.epochs, "must be >= 1")
        _check(p.learning_rate > 0, "ppo.learning_rate", p.learning_rate, "must be > 0")
        _check(0 <= p.gamma <= 1, "ppo.gamma", p.gamma, "must be in [0, 1]")
        _check(0 <= p.gae_lambda <= 1, "ppo.gae_lambda", p.gae_lambda, "must be in [0, 1]")
        _check(p.clip_coef > 0, "ppo.clip_coef", p.clip_coef, "must be > 0")
        _check(p.max_grad_norm > 0, "ppo.max_grad_norm", p.max_grad_norm, "must be > 0")
        for name in ("value_coef", "entropy_coef", "target_kl"):
            _check(getattr(p, name) >= 0, f"ppo.{name}", getattr(p, name), "must be >= 0")
        for name in ("checkpoint_every", "keep_checkpoints", "log_every", "stats_window"):
            _check(getattr(self, name) >= 1, name, getattr(self, name), "must be >= 1")
        for name in ("eval_every", "eval_episodes", "torch_threads", "workers", "keep_every"):
            _check(getattr(self, name) >= 0, name, getattr(self, name), "must be >= 0")
        _check(self.workers <= MAX_WORKERS, "workers", self.workers,
               f"must be <= {MAX_WORKERS}")
        if self.workers:
            _check(self.num_envs % (self.workers * p.num_minibatches) == 0, "workers",
                   self.workers, f"workers x ppo.num_minibatches must divide num_envs="
                   f"{self.num_envs}")
        _check(0 <= self.weight_average < 1, "weight_average", self.weight_average,
               "must be in [0, 1)")
        _check(self.bf16 in ("auto", "on", "off"), "bf16", self.bf16,
               "must be auto, on or off")
        dev = self.device.strip().lower()
        _check(dev in ("auto", "cpu", "cuda") or (dev.startswith("cuda:")
               and dev[5:].isdigit()), "device", self.device,
               "must be auto, cpu, cuda or cuda:N")
        from ..policies import NETWORKS, sensor_override_args

        _check(self.policy in NETWORKS, "policy", self.policy,
               f"not a trainable network ({', '.join(NETWORKS)})")
        # the worlds as the trainer builds them: the network's sensors after the overrides
        sensors = sensor_override_args(self.policy)
        load_scenario(self.scenario, [*self.scenario_overrides, *sensors])
        self.mix_worlds(sensors)  # the worlds load
        self.mix_counts(self.num_envs)
        return self

    def _mix_specs(self) -> list[tuple[str, str, float, list[str]]]:
        """(world name, scenario, share, own overrides) of each ``mix`` entry, checked."""
        out = []
        for name, entry in self.mix.items():
            spec = entry if isinstance(entry, dict) else {"scenario": name, "share": entry}
            unknown = set(spec) - {"scenario", "share", "overrides"}
            _check(not unknown, f"mix.{name}", entry,
                   f"unknown keys {sorted(unknown)}: use scenario, share, overrides")
            share = spec.get("share")
            _check(isinstance(share, int | float) and not isinstance(share, bool)
                   and 0 < share < 1, f"mix.{name}", share,
                   "must be a share of the envs in (0, 1)")
            own = spec.get("overrides", [])
            _check(isinstance(own, list), f"mix.{name}.overrides", own,
                   "must be a list of section.field=value")
            out.append((name, spec.get("scenario", name), float(share), own))
        return out

    def mix_worlds(self, extra: list[str] | None = None) -> list[tuple[Any, float]]:
        """(scenario config, share) of each ``mix`` world, in order, named by its key;
        ``extra`` overrides come last (e.g. the network's sensors)."""
        return [(dataclasses.replace(load_scenario(
            scenario, [*self.mix_overrides, *own, *(extra or [])]), name=name), share)
            for name, scenario, share, own in self._mix_specs()]

    def mix_counts(self, envs: int) -> list[tuple[str, int]]:
        """(world name, envs) of each world of the run for ``envs`` envs (a worker's
        share): ``scenario`` first, then ``mix`` in order. Each share must give a whole
        number of envs, at least one."""
        out = []
        for name, _, share, _ in self._mix_specs():
            count = share * envs
            _check(abs(count - round(count)) < 1e-9 and round(count) >= 1,
                   f"mix.{name}", share,
                   f"gives {count:g} of {envs} envs: must be a whole number >= 1")
            out.append((name, int(round(count))))
        rest = envs - sum(n for _, n in out)
        _check(rest >= 1, "mix", self.mix, f"leaves {rest} of {envs} envs for "
               f"{self.scenario!r}: the shares must sum to less than 1")
        return [(self.scenario, rest), *out]

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))


# the shipped training configs (``configs/`` of a source checkout links here): the
# package owns them, so an installed wheel can train and bench with them by name
TRAIN_CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


def train_config_names() -> list[str]:
    """Names of the shipped training configs (``heightnav train --config NAME``)."""
    return sorted(p.stem for p in TRAIN_CONFIG_DIR.glob("*.yaml")
                  if "grid" not in (yaml.safe_load(p.read_text()) or {}))


def train_config_path(name_or_path: str | Path) -> Path:
    """A YAML path as given, or the shipped config of that name (no suffix)."""
    path = Path(name_or_path)
    if path.suffix:
        return path
    shipped = TRAIN_CONFIG_DIR / f"{name_or_path}.yaml"
    if not shipped.exists():
        raise ConfigError(f"training config {str(name_or_path)!r}: not a file and not a "
                          f"shipped config ({', '.join(train_config_names())})")
    return shipped


def load_train_config(
    path: str | Path | dict[str, Any] | None = None,
    overrides: dict[str, Any] | list[str] | None = None,
) -> TrainConfig:
    """A training config from a YAML file, a shipped config's name (``height``) or a
    dict, with ``a.b=value`` overrides."""
    if path is None:
        data: dict[str, Any] = {}
    elif isinstance(path, dict):
        data = dict(path)
    else:
        data = read_yaml_mapping(train_config_path(path), "training config")
    _apply_overrides(data, overrides)
    if isinstance(data.get("bf16"), bool):  # configs and checkpoints before "auto"
        data["bf16"] = "on" if data["bf16"] else "off"
    return _from_dict(TrainConfig, data, "").validate()
