"""The one interface of a policy at run time (robot side): NumPy HEIGHT runtime, ONNX
and torch.export graphs alike.

``step(obs, state, episode_start) -> PolicyStep(logits, value, state)`` on (B, ...)
arrays; ``value`` is None for a runtime that carries no critic (the NumPy one: a robot
needs the actor only). ``act`` returns the greedy actions and the new state.
:func:`as_graph_inputs` converts observations to the dtypes a graph declares, so a
Gymnasium observation (int8 masks) runs as well as the simulator's (bool masks).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class PolicyStep(NamedTuple):
    logits: np.ndarray
    """(B, N_ACTIONS) unnormalized action log-probabilities."""
    value: np.ndarray | None
    """(B,) the critic's value, or None for an actor-only runtime."""
    state: np.ndarray
    """(B, hidden) the recurrent state after this step."""


def as_graph_inputs(obs: dict[str, np.ndarray], keys: tuple[str, ...]) -> list[np.ndarray]:
    """The observation arrays in ``keys`` order: masks as bool (any integer or bool
    input), everything else as contiguous float32."""
    out = []
    for key in keys:
        a = np.asarray(obs[key])
        if key.endswith("mask"):
            a = a.astype(np.bool_, copy=False)
        elif a.dtype != np.float32:
            a = a.astype(np.float32)
        out.append(np.ascontiguousarray(a))
    return out
