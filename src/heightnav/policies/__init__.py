"""Policies and planners behind one interface: ``policy(obs) -> actions`` on batches.

Learned networks (HEIGHT and baselines) and model-based planners arrive with their
issues; today the registry holds the simple goal-seeking controller used by the demo.
"""

from __future__ import annotations

from typing import Any

from .simple import GoalSeeker

_REGISTRY = {"goal_seeker": GoalSeeker}


def names() -> list[str]:
    return sorted(_REGISTRY)


def make(name: str, env: Any, **overrides: Any):
    """Build the registered policy ``name`` for a :class:`BatchedNavEnv`."""
    if name not in _REGISTRY:
        raise KeyError(f"unknown policy {name!r} (registered: {', '.join(names())})")
    return _REGISTRY[name](env, **overrides)
