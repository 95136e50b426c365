"""The optional parts of the install: torch (``pip install 'heightnav[train]'``).

The base install runs the simulator, the planners and every shipped model (the NumPy
runtime); training, checkpoints (``.pt``), graph export and the torch networks need
torch. A command that needs it and finds none says so in one line
(:class:`MissingExtraError`), never with an ImportError's traceback.
"""

from __future__ import annotations

import importlib.util
import sys
from typing import Any

TRAIN_EXTRA = "pip install 'heightnav[train]'"
RUNTIMES = ("auto", "torch", "numpy")
"""How a trained network runs: ``torch`` (the network itself), ``numpy`` (the NumPy
runtime, :mod:`heightnav.policies.numpy_nets`: model files only), ``auto`` (torch when
installed, else NumPy)."""


class MissingExtraError(RuntimeError):
    """A feature needs a package of an extra that is not installed."""


def has_torch() -> bool:
    """Whether torch can be imported here (without importing it)."""
    if "torch" in sys.modules:
        return sys.modules["torch"] is not None
    try:
        return importlib.util.find_spec("torch") is not None
    except (ImportError, ValueError):
        return False


def require_torch(what: str) -> None:
    """Raise :class:`MissingExtraError` naming ``what`` when torch is not installed."""
    if not has_torch():
        raise MissingExtraError(f"{what} needs torch, which is not installed: {TRAIN_EXTRA}")


def is_torch_module(obj: Any) -> bool:
    """Whether ``obj`` is a torch module (False without importing torch when it is not
    loaded: then nothing can be one)."""
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(obj, torch.nn.Module)
