"""Drivers that make every network and planner a :class:`~heightnav.core.protocols.Policy`.

    state = policy.initial_state(batch)
    actions, state = policy.act(obs, state, episode_start)   # obs: (B, ...) arrays

A torch network (:class:`TorchPolicy`), a network's NumPy runtime (:class:`RuntimePolicy`)
and a planner (:class:`PlannerPolicy`, no state) are all driven this way by the episode
runner, recordings (video, viewer) and the Python API; :func:`as_policy` wraps any of
them. ``episode_start`` (B,) bool zeroes a recurrent state before the step consumes it.
Networks also expose ``last_value`` (B,) and ``last_attention`` of the last call, for
viewers. No torch import unless a torch network is wrapped.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.protocols import Policy
from ..extras import is_torch_module

__all__ = ["Policy", "PlannerPolicy", "RuntimePolicy", "TorchPolicy", "as_policy",
           "is_network", "sample_actions"]


class PlannerPolicy:
    """A planner ``planner(obs) -> actions`` (bound to its env) as a :class:`Policy`."""

    obs_keys: tuple[str, ...] = ()

    def __init__(self, planner: Any) -> None:
        self.planner = planner

    def initial_state(self, batch: int) -> None:
        return None

    def act(self, obs: dict[str, np.ndarray], state: Any,
            episode_start: np.ndarray) -> tuple[np.ndarray, None]:
        return np.asarray(self.planner(obs)).reshape(-1), None


class RuntimePolicy:
    """A NumPy runtime (:mod:`heightnav.policies.numpy_nets`): greedy actions, or drawn
    from the softmax with ``rng`` (seed 0 unless given)."""

    def __init__(self, runtime: Any, deterministic: bool = True,
                 rng: np.random.Generator | None = None) -> None:
        self.network = runtime
        self.obs_keys = tuple(runtime.obs_keys)
        self.deterministic = deterministic
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.last_value: np.ndarray | None = None

    @property
    def last_attention(self) -> dict[str, np.ndarray]:
        return getattr(self.network, "last_attention", {})

    def initial_state(self, batch: int) -> np.ndarray:
        return self.network.initial_state(batch)

    def act(self, obs: dict[str, np.ndarray], state: Any,
            episode_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = self.network.step(obs, state, np.asarray(episode_start, bool))
        if out.value is not None:
            self.last_value = np.asarray(out.value, np.float32).reshape(-1)
        if self.deterministic:
            return out.logits.argmax(-1), out.state
        return sample_actions(out.logits, self.rng), out.state


class TorchPolicy:
    """A torch :class:`~heightnav.policies.base.RecurrentActorCritic` on its device
    (bf16 autocast on request): greedy or sampled (torch's generator) actions."""

    def __init__(self, net: Any, deterministic: bool = True, bf16: bool = False) -> None:
        self.network = net.eval()
        self.obs_keys = tuple(net.obs_keys)
        self.device = next(net.parameters()).device
        self.deterministic = deterministic
        self.bf16 = bf16
        self.last_value: np.ndarray | None = None

    @property
    def last_attention(self) -> dict[str, Any]:
        return getattr(self.network, "last_attention", {})

    def initial_state(self, batch: int) -> Any:
        return self.network.initial_state(batch, self.device)

    def act(self, obs: dict[str, np.ndarray], state: Any,
            episode_start: np.ndarray) -> tuple[np.ndarray, Any]:
        import torch

        from .base import obs_to_tensors

        o = obs_to_tensors(obs, self.network.obs_keys, self.device)
        start = torch.as_tensor(np.asarray(episode_start, bool), device=self.device)
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            actions, _, values, state = self.network.act(o, state, start, self.deterministic)
        self.last_value = values.float().reshape(-1).cpu().numpy()
        return actions.cpu().numpy(), state


def sample_actions(logits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row, drawn from the softmax of ``logits`` (B, A)."""
    z = np.asarray(logits, np.float64)
    p = np.exp(z - z.max(-1, keepdims=True))
    cdf = np.cumsum(p / p.sum(-1, keepdims=True), axis=-1)
    u = rng.random((len(z), 1))
    return np.minimum((u > cdf).sum(-1), z.shape[-1] - 1)


def is_network(policy: Any) -> bool:
    """A learned network (torch or NumPy runtime), as opposed to a planner callable."""
    return hasattr(policy, "obs_keys") and hasattr(policy, "initial_state") \
        and not isinstance(policy, (PlannerPolicy, RuntimePolicy, TorchPolicy))


def as_policy(obj: Any, deterministic: bool = True, bf16: bool = False,
              rng: np.random.Generator | None = None) -> Policy:
    """``obj`` as a :class:`Policy`: a torch network, a NumPy runtime, a planner callable
    or a policy already."""
    if isinstance(obj, (PlannerPolicy, RuntimePolicy, TorchPolicy)):
        return obj
    if is_torch_module(obj):
        return TorchPolicy(obj, deterministic, bf16)
    if bf16:
        raise ValueError("bf16: a torch network's option; the NumPy runtime and planners "
                         "run float32")
    if is_network(obj):
        return RuntimePolicy(obj, deterministic, rng)
    if callable(obj):
        return PlannerPolicy(obj)
    raise TypeError(f"{type(obj).__name__} is no policy: a network, a NumPy runtime or a "
                    "planner callable")
