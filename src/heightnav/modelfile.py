"""Model files: a trained network's weights as a ``.npz`` with a JSON header.

What ships (``heightnav/models/NAME.npz``) and what ``heightnav ship`` writes. Reading
one needs numpy only (no torch, no pickle: ``allow_pickle=False``), so the NumPy runtime
(:mod:`heightnav.policies.numpy_nets`) runs shipped models on a machine without torch,
and torch builds the same network from the same arrays. Training checkpoints (with the
optimizer and RNG states for ``--resume``) stay ``torch.save`` files
(:mod:`heightnav.core.checkpoint`).

The header (array ``__meta__``, UTF-8 JSON) holds ``format``, ``version``, the training
``config`` (``policy``, ``policy_kwargs``, ...), the resolved ``scenario`` and the
``counters`` (steps, wall time); every other array is one entry of the network's
``state_dict``, float32.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

FORMAT = "heightnav-model"
VERSION = 1
SUFFIX = ".npz"
META_KEY = "__meta__"
SHIPPED_DIR = Path(__file__).resolve().parent / "models"


class ModelFileError(RuntimeError):
    """A model or checkpoint file is missing, truncated, foreign or from another version."""


@dataclass(frozen=True)
class ModelFile:
    """A model file's contents."""

    config: dict[str, Any]
    """The training config; ``config["policy"]`` names the network."""
    scenario: dict[str, Any]
    """The resolved training scenario (``ScenarioConfig.to_dict()``)."""
    weights: dict[str, np.ndarray]
    """The network's ``state_dict`` as float32 arrays."""
    counters: dict[str, Any] = field(default_factory=dict)
    """Training counters (``global_step``, ``wall_time``, ...)."""

    @property
    def policy(self) -> str:
        return str(self.config["policy"])

    @property
    def policy_kwargs(self) -> dict[str, Any]:
        return dict(self.config.get("policy_kwargs") or {})


def save_model_file(path: str | Path, config: dict[str, Any], scenario: dict[str, Any],
                    weights: dict[str, np.ndarray], counters: dict[str, Any] | None = None
                    ) -> Path:
    """Write a model file atomically (a temp file in the same folder, then a rename)."""
    path = Path(path)
    if path.suffix != SUFFIX:
        raise ModelFileError(f"{path}: a model file ends in {SUFFIX}")
    bad = [k for k in weights if k == META_KEY or not k]
    if bad:
        raise ModelFileError(f"{path}: weight names {bad} are reserved")
    meta = {"format": FORMAT, "version": VERSION, "config": config, "scenario": scenario,
            "counters": counters or {}}
    header = np.frombuffer(json.dumps(meta, default=_plain).encode(), np.uint8)
    arrays = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in weights.items()}
    return atomic_write(path, lambda f: np.savez(f, **{META_KEY: header}, **arrays))


def atomic_write(path: Path, write: Callable[[BinaryIO], None]) -> Path:
    """``write(file)`` into a temp file beside ``path``, synced, then renamed to it: an
    interrupted write never leaves a half file under the final name."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _plain(value: Any) -> Any:
    """JSON for the numpy scalars and tuples a config may hold."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (tuple, set)):
        return list(value)
    raise TypeError(f"not JSON: {type(value).__name__}")


def read_header(path: str | Path) -> dict[str, Any]:
    """A model file's header alone (format, config, scenario, counters), weights unread."""
    return _read(Path(path), weights=False)[0]


def _read(path: Path, weights: bool) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, weights or {}) of a model file; the format is checked, not the version."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(bytes(data[META_KEY]).decode())
            arrays = {k: data[k] for k in data.files if k != META_KEY} if weights else {}
    except Exception as err:  # zipfile, json and numpy raise many types: say it plainly
        raise ModelFileError(f"model file {str(path)!r}: cannot be read (truncated, corrupt "
                             f"or not a heightnav model): {type(err).__name__}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelFileError(f"model file {str(path)!r}: not a heightnav model file")
    return meta, arrays


def load_model_file(path: str | Path) -> ModelFile:
    """A model file's contents, with a clear :class:`ModelFileError` for a bad file."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"model file {str(path)!r}: no such file")
    meta, weights = _read(path, weights=True)
    if meta.get("version") != VERSION:
        raise ModelFileError(f"model file {str(path)!r}: format version "
                             f"{meta.get('version')!r}, this heightnav reads {VERSION}")
    config, scenario = meta.get("config"), meta.get("scenario")
    if not (isinstance(config, dict) and isinstance(config.get("policy"), str)
            and isinstance(scenario, dict)):
        raise ModelFileError(f"model file {str(path)!r}: its header lacks the config's "
                             "policy or the scenario")
    bad = [k for k, v in weights.items() if v.dtype.kind == "f" and not np.isfinite(v).all()]
    if bad:
        raise ModelFileError(f"model file {str(path)!r}: weights hold NaN or inf "
                             f"({', '.join(bad[:3])}); the training diverged before it was "
                             "written")
    return ModelFile(config, scenario, weights, meta.get("counters") or {})


def is_model_file(path: str | Path) -> bool:
    """Whether ``path`` names a model file (by suffix; its contents are checked on load)."""
    return Path(path).suffix == SUFFIX


MANIFEST = SHIPPED_DIR / "manifest.yaml"
"""The model store: name -> weights, SHA-256, network, training, card, run, commit, test
success (written by ``dev/manifest.py``)."""


@lru_cache(maxsize=1)
def _manifest() -> dict[str, dict[str, Any]]:
    import yaml

    try:
        data = yaml.safe_load(MANIFEST.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ModelFileError(f"{MANIFEST}: the model store's manifest cannot be read "
                             f"({err}); reinstall heightnav") from None
    if not isinstance(data, dict):
        raise ModelFileError(f"{MANIFEST}: expected a mapping of model names")
    return data


def manifest() -> dict[str, dict[str, Any]]:
    """The shipped models' manifest entries by name (a copy)."""
    return {name: dict(e) for name, e in _manifest().items()}


def shipped_model(name: str) -> Path | None:
    """The weights of the shipped model ``name`` (``height``), if the manifest lists it."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return None  # a path, not a name
    e = _manifest().get(name)
    if e is None:
        return None
    path = SHIPPED_DIR / e["weights"]
    return path if path.is_file() else None


def shipped_names() -> list[str]:
    """Names of the trained models shipped in the package (``--policy NAME``)."""
    return sorted(_manifest())
