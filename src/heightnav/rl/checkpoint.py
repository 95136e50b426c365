"""Checkpoints: atomic writes, clear errors on bad files, and policy loading.

A checkpoint is a ``torch.save`` dict with ``format == "heightnav-checkpoint"``; it is
loaded with ``weights_only=True`` (no arbitrary pickles). It holds the full training
config, the resolved scenario, the network weights, the optimizer, the schedule
counters, RNG states and the reward normalizer.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

FORMAT = "heightnav-checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, truncated, foreign or from another version."""


def save_checkpoint(data: dict[str, Any], path: str | Path) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + rename), so
    an interrupted write never leaves a half checkpoint under the final name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "version": VERSION, **data}
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            torch.save(payload, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """A checkpoint's contents: from a file, a run folder (its latest) or the name of a
    model shipped in the package (``height``)."""
    shipped = None if Path(path).exists() else shipped_checkpoint(str(path))
    path = Path(shipped or path)
    if path.is_dir():
        latest = path / "checkpoints" / "latest.pt"
        if not latest.exists():
            latest = path / "latest.pt"
        path = latest
    if not path.exists():
        raise CheckpointError(f"checkpoint {str(path)!r}: no such file")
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

    cfg = data["config"]
    scenario = ScenarioConfig.from_dict(data["scenario"])
    net = make(cfg["policy"], scenario=scenario, **cfg.get("policy_kwargs", {}))
    try:
        net.load_state_dict(data["model"])
    except RuntimeError as err:
        raise CheckpointError(f"checkpoint {str(path)!r}: weights do not fit the "
                              f"{cfg['policy']!r} network: {err}") from None
    return net.eval(), scenario


def strip_checkpoint(src: str | Path, dst: str | Path) -> Path:
    """A weights-only copy (config, scenario, weights, counters; no optimizer or RNG):
    what ships with the package and what ``heightnav eval`` / ``demo`` need."""
    data = load_checkpoint(src)
    keep = {k: data[k] for k in ("config", "scenario", "model", "counters") if k in data}
    return save_checkpoint(keep, dst)


SHIPPED_DIR = Path(__file__).resolve().parent.parent / "models"


def shipped_checkpoint(name: str = "height") -> Path | None:
    """The trained checkpoint shipped inside the package, if any."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return None  # a path, not a name
    path = SHIPPED_DIR / f"{name}.pt"
    return path if path.exists() else None


def shipped_names() -> list[str]:
    """Names of the trained models shipped in the package (``--policy NAME``)."""
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.pt"))
