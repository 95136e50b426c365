"""Checkpoints: atomic writes, clear errors on bad files, and policy loading.

A checkpoint is a ``torch.save`` dict with ``format == "heightnav-checkpoint"``; it is
loaded with ``weights_only=True`` (no arbitrary pickles). It holds the full training
config, the resolved scenario, the network weights, the optimizer, the schedule
counters, RNG states and the reward normalizer. Released models are model files
(:mod:`heightnav.modelfile`, ``.npz``, no torch needed); :func:`load_checkpoint` reads
them too, as a checkpoint with weights only.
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


def load_policy(path: str | Path):
    """The network stored in a checkpoint (eval mode) and its scenario config."""
    return network_from_checkpoint(load_checkpoint(path), path)


def network_from_checkpoint(data: dict[str, Any], path: str | Path = "<memory>"):
    """The network (eval mode) and scenario of a loaded checkpoint's contents."""
    from ..config import ScenarioConfig
    from ..policies import make

    name = f"checkpoint {str(path)!r}"
    missing = [k for k in ("config", "scenario", "model") if k not in data]
    cfg = data.get("config")
    if not missing and not (isinstance(cfg, dict) and isinstance(cfg.get("policy"), str)):
        missing = ["config.policy"]
    if missing:
        raise CheckpointError(f"{name}: not a heightnav policy checkpoint (no "
                              f"{', '.join(missing)})")
    kwargs = cfg.get("policy_kwargs") or {}
    if not isinstance(kwargs, dict) or not isinstance(data["model"], dict):
        raise CheckpointError(f"{name}: config.policy_kwargs and model must be mappings")
    try:
        scenario = ScenarioConfig.from_dict(data["scenario"])
        net = make(cfg["policy"], scenario=scenario, **kwargs)
    except (TypeError, ValueError, KeyError) as err:
        # a network the stored settings cannot build (renamed argument, other version)
        raise CheckpointError(f"{name}: its network {cfg['policy']!r} with "
                              f"policy_kwargs {kwargs} cannot be built here: "
                              f"{type(err).__name__}: {err}") from None
    try:
        net.load_state_dict(data["model"])
    except (RuntimeError, TypeError, KeyError, AttributeError) as err:
        raise CheckpointError(f"{name}: weights do not fit the {cfg['policy']!r} "
                              f"network: {str(err)[:500]}") from None
    bad = [k for k, v in net.state_dict().items()
           if v.is_floating_point() and not bool(v.isfinite().all())]
    if bad:
        # a diverged training run: every action from it would be argmax(NaN)
        raise CheckpointError(f"{name}: weights hold NaN or inf ({', '.join(bad[:3])}"
                              f"{', ...' if len(bad) > 3 else ''}); the training diverged "
                              "before this checkpoint: use an earlier one")
    return net.eval(), scenario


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
