"""The checkpoint format: atomic writes and clear errors on bad files.

A checkpoint is a ``torch.save`` dict with ``format == "heightnav-checkpoint"``; it is
loaded with ``weights_only=True`` (no arbitrary pickles). It holds the full training
config, the resolved scenario, the network weights, the optimizer, the schedule
counters, RNG states and the reward normalizer. Released models are model files
(:mod:`heightnav.modelfile`, ``.npz``, no torch needed); :func:`load_checkpoint` reads
them too, as a checkpoint with weights only. The network a checkpoint holds is built by
:func:`heightnav.policies.spec.network_from_checkpoint`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

import heightnav.modelfile as modelfile

from ..modelfile import ModelFileError

FORMAT = "heightnav-checkpoint"
VERSION = 1


class CheckpointError(ModelFileError):
    """A checkpoint file is missing, truncated, foreign or from another version."""


def save_checkpoint(data: dict[str, Any], path: str | Path) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + rename), so
    an interrupted write never leaves a half checkpoint under the final name."""
    payload = {"format": FORMAT, "version": VERSION, **data}
    return modelfile.atomic_write(Path(path), lambda f: torch.save(payload, f))


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """A checkpoint's contents: from a file, a run folder (its latest), a model file
    (weights only) or the name of a model shipped in the package (``height``)."""
    shipped = None if Path(path).exists() else shipped_checkpoint(str(path))
    path = Path(shipped or path)
    if path.is_dir():
        latest = path / "checkpoints" / "latest.pt"
        if not latest.exists():
            latest = path / "latest.pt"
        path = latest
    if not path.exists():
        raise CheckpointError(f"checkpoint {str(path)!r}: no such file")
    if modelfile.is_model_file(path):
        return checkpoint_of_model_file(modelfile.load_model_file(path))
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises many types for a bad file; say it plainly
        raise CheckpointError(
            f"checkpoint {str(path)!r}: cannot be read (truncated, corrupt, or not a "
            f"heightnav checkpoint): {type(err).__name__}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {str(path)!r}: not a heightnav checkpoint")
    if data.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {str(path)!r}: format version "
                              f"{data.get('version')!r}, this heightnav reads {VERSION}")
    for key in ("config", "scenario", "model"):
        if key not in data:
            raise CheckpointError(f"checkpoint {str(path)!r}: missing {key!r}")
    return data


def checkpoint_of_model_file(model: modelfile.ModelFile) -> dict[str, Any]:
    """A model file's contents in the checkpoint layout (weights as tensors)."""
    return {"format": FORMAT, "version": VERSION, "config": model.config,
            "scenario": model.scenario, "counters": model.counters,
            "model": {k: torch.from_numpy(v.copy()) for k, v in model.weights.items()}}


def write_model_file(src: str | Path, dst: str | Path) -> Path:
    """A checkpoint's network as a model file (``.npz``: config, scenario, weights,
    counters; no optimizer or RNG): what ships and what ``eval`` / ``demo`` need."""
    data = load_checkpoint(src)
    weights = {k: v.detach().float().cpu().numpy() for k, v in data["model"].items()}
    return modelfile.save_model_file(dst, data["config"], data["scenario"], weights,
                                     data.get("counters"))


def strip_checkpoint(src: str | Path, dst: str | Path) -> Path:
    """A weights-only copy (config, scenario, weights, counters; no optimizer or RNG):
    what ships with the package and what ``heightnav eval`` / ``demo`` need."""
    data = load_checkpoint(src)
    keep = {k: data[k] for k in ("config", "scenario", "model", "counters") if k in data}
    return save_checkpoint(keep, dst)


def shipped_checkpoint(name: str = "height") -> Path | None:
    """The model file shipped inside the package under ``name``, if any."""
    return modelfile.shipped_model(name)


def shipped_names() -> list[str]:
    """Names of the trained models shipped in the package (``--policy NAME``)."""
    return modelfile.shipped_names()
