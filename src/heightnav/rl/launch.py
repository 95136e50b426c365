"""``heightnav train``'s entry point: one process (with spawned helper ranks for
``workers`` > 1), or one rank of a torchrun launch (``RANK`` / ``WORLD_SIZE`` /
``MASTER_ADDR`` / ``MASTER_PORT`` set; any number of machines)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from .config import TrainConfig, load_train_config
from .helper import launched_helper_main
from .trainer import Trainer
from .workers import broadcast_start, join_launched_group, launched_rank


def train(config: str | Path | TrainConfig | None = None, out: str | Path = "runs/height",
          overrides: list[str] | None = None, resume: bool = False,
          init: str | Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Train ``config`` (a YAML path, a shipped config's name or a :class:`TrainConfig`)
    with ``overrides`` into ``out``, or continue the run in ``out`` (``resume``). Under
    torchrun every process is one rank of the data-parallel group: rank 0 resolves the
    run (config, checkpoint) and writes it; the others train what it sends them."""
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
    group = join_launched_group(rank, world)
    if rank > 0:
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
