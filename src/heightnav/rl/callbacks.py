"""What the training loop calls around each update (Stable-Baselines3's seam): logging,
periodic evaluation and checkpoints.

Every rank calls every callback; those that write act on rank 0 only (``trainer.rank``).
``on_update(trainer, row)`` runs after each update in list order (rank 0's ``row`` is
the update's logged values; ``{}`` elsewhere); ``on_end`` always runs, also after an
error. :func:`default_callbacks` is what ``heightnav train`` runs.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from ..sim.state import REWARD_TERMS

# the trainer is heightnav.rl.trainer.Trainer (not imported: the trainer imports this)
Trainer = Any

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


class Callback:
    def on_start(self, trainer: Trainer) -> None:
        """Before the first update of a ``train`` call."""

    def on_update(self, trainer: Trainer, row: dict[str, Any]) -> None:
        """After each update (counters already advanced)."""

    def on_end(self, trainer: Trainer) -> None:
        """After the last update, an interruption or an error."""


def open_csv(path: Path, fields: list[str], keep_through_update: int):
    """``path`` opened for appending rows of ``fields``; rows of updates after
    ``keep_through_update`` (written after the checkpoint a run resumes from) dropped."""
    new = not path.exists() or path.stat().st_size == 0
    if not new:
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["update"]) <= keep_through_update]
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)
    f = open(path, "a", newline="")
    writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
    if new:
        writer.writeheader()
    return f, writer


def finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


class TensorBoard(Callback):
    """``tb/``: the training row's scalars (``train/...``); :class:`Evaluation` adds
    ``eval/...`` through :meth:`scalars`."""

    def __init__(self) -> None:
        self.writer = None

    def on_start(self, trainer: Trainer) -> None:
        if trainer.rank != 0:
            return
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:  # installed with heightnav[train]; tolerate its absence anyway
            return
        self.writer = SummaryWriter(str(trainer.out / "tb"))

    def scalars(self, prefix: str, values: dict[str, Any], step: int) -> None:
        if self.writer is not None:
            for k, v in values.items():
                if finite(v):
                    self.writer.add_scalar(f"{prefix}/{k}", v, step)

    def on_update(self, trainer: Trainer, row: dict[str, Any]) -> None:
        if trainer.rank == 0 and trainer.log_due():
            self.scalars("train", {k: v for k, v in row.items()
                                   if k not in ("update", "timesteps")}, trainer.global_step)

    def on_end(self, trainer: Trainer) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


class ProgressCSV(Callback):
    """``progress.csv`` (every ``log_every`` updates and the last) and, for a run with a
    ``mix``, ``progress_mix.csv`` (each world's rates in the recent window)."""

    def __init__(self) -> None:
        self.files: list[Any] = []

    def on_start(self, trainer: Trainer) -> None:
        if trainer.rank != 0:
            return
        self.main = open_csv(trainer.out / "progress.csv", CSV_FIELDS, trainer.update)
        self.files = [self.main[0]]
        self.mix = None
        if trainer.mix_worlds:
            self.mix = open_csv(trainer.out / "progress_mix.csv", MIX_FIELDS, trainer.update)
            self.files.append(self.mix[0])

    def on_update(self, trainer: Trainer, row: dict[str, Any]) -> None:
        if trainer.rank != 0 or not trainer.log_due():
            return
        self.main[1].writerow(row)
        self.main[0].flush()
        if self.mix is not None:
            self.mix[1].writerows(trainer.mix_rows())
            self.mix[0].flush()

    def on_end(self, trainer: Trainer) -> None:
        for f in self.files:
            f.close()
        self.files = []


class ProgressBar(Callback):
    """A tqdm bar over the run's env steps (rank 0, with ``progress``)."""

    def __init__(self) -> None:
        self.bar = None

    def on_start(self, trainer: Trainer) -> None:
        if not trainer.progress:
            return
        from tqdm import tqdm

        self.bar = tqdm(total=trainer.num_updates * trainer.batch_steps,
                        initial=trainer.global_step, unit="step", unit_scale=True,
                        dynamic_ncols=True)

    def on_update(self, trainer: Trainer, row: dict[str, Any]) -> None:
        if self.bar is not None:
            self.bar.update(trainer.batch_steps)
            self.bar.set_postfix(fps=f"{row['fps']:.0f}", succ=f"{row['success_rate']:.2f}",
                                 rew=f"{row['ep_reward_mean']:.1f}")

    def on_end(self, trainer: Trainer) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class Evaluation(Callback):
    """Greedy validation episodes every ``eval_every`` updates (rank 0) into
    ``eval.csv`` (and TensorBoard's ``eval/...``)."""

    def __init__(self, tensorboard: TensorBoard | None = None) -> None:
        self.tensorboard = tensorboard
        self.file = None

    def on_start(self, trainer: Trainer) -> None:
        if trainer.rank == 0:
            self.file, self.writer = open_csv(trainer.out / "eval.csv", EVAL_FIELDS,
                                              trainer.update)

    def on_update(self, trainer: Trainer, row: dict[str, Any]) -> None:
        every = trainer.cfg.eval_every
        if trainer.rank != 0 or not every or trainer.update % every:
            return
        ev = trainer.evaluate()
        self.writer.writerow({k: ev.get(k, "") for k in EVAL_FIELDS})
        self.file.flush()
        if self.tensorboard is not None:
            self.tensorboard.scalars("eval", {k: ev.get(k) for k in EVAL_FIELDS[2:]},
                                     trainer.global_step)

    def on_end(self, trainer: Trainer) -> None:
        if self.file is not None:
            self.file.close()
            self.file = None


class Checkpoints(Callback):
    """A checkpoint every ``checkpoint_every`` updates (every rank takes part: the
    workers' seed counters and RNGs are gathered; rank 0 writes). The trainer itself
    writes one more at the end of a healthy run."""

    def on_update(self, trainer: Trainer, row: dict[str, Any]) -> None:
        if trainer.update % trainer.cfg.checkpoint_every == 0:
            trainer.save()


def default_callbacks() -> list[Callback]:
    """CSV, TensorBoard, the progress bar, validation and checkpoints, in that order."""
    tensorboard = TensorBoard()
    return [ProgressCSV(), tensorboard, ProgressBar(), Evaluation(tensorboard),
            Checkpoints()]
