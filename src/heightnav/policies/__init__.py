"""Policies and planners behind one registry.

Learned networks (``height`` and its ablations, ``homogat``, ``dsrnn`` (and
``dsrnn_circles``), ``astar_cnn``, ``drl_vo``) are
:class:`~heightnav.policies.base.RecurrentActorCritic` modules built with
``make(name, scenario=..., **overrides)``. Model-based controllers (``dwa``,
``orca`` - heightnav's tuned ones -, ``dwa_reference``, ``orca_reference`` - the paper's
baselines as the authors ran them -, ``social_force``, ``astar`` and the demo's
``goal_seeker``, and ``stand_still``, the unavoidable-collision baseline) are callables
``policy(obs) -> actions`` built with ``make(name, env)``.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from .astar import AStarPurePursuit
from .catalog import HEIGHT_SWITCHES, NETWORK_SENSORS, NETWORKS
from .planners import DWA, ORCAPlanner, SocialForce
from .reference_planners import DWAReference, ORCAReference
from .simple import GoalSeeker, StandStill


def _network_registry() -> dict[str, Any]:
    # torch is imported only when a network is asked for: the simulator works without it
    from .baselines import DRLVO, DSRNN, AStarCNN, DSRNNCircles, HomoGAT
    from .height import HeightNet

    return {
        **{name: partial(HeightNet, **switches) if switches else HeightNet
           for name, switches in HEIGHT_SWITCHES.items()},
        "homogat": HomoGAT,
        "dsrnn": DSRNN,
        "dsrnn_circles": DSRNNCircles,
        "astar_cnn": AStarCNN,
        "drl_vo": DRLVO,
    }


PLANNERS = {"goal_seeker": GoalSeeker, "dwa": DWA, "orca": ORCAPlanner,
            "social_force": SocialForce, "astar": AStarPurePursuit,
            "dwa_reference": DWAReference, "orca_reference": ORCAReference,
            "stand_still": StandStill}

PLANNER_SUMMARIES = {
    "goal_seeker": "heads for the goal, ignores everyone (the demo's fallback)",
    "dwa": "dynamic window approach, heightnav's tuned costs",
    "orca": "the robot as an ORCA agent (the simulator's ORCA kernel)",
    "social_force": "the robot as a social-force agent (Helbing-Molnar)",
    "astar": "A* on the static map + pure pursuit; ignores humans",
    "dwa_reference": "the paper's DWA baseline as the authors ran it",
    "orca_reference": "the paper's ORCA baseline as the authors ran it",
    "stand_still": "never moves: the collisions no policy can be blamed for",
}
"""One line per planner, for ``heightnav models``."""


def names() -> list[str]:
    return sorted([*NETWORKS, *PLANNERS])


def is_network(name: str) -> bool:
    return name in NETWORKS


def network_class(name: str) -> Any:
    """The class (or partial) behind a registered network name."""
    if name not in NETWORKS:
        raise KeyError(f"unknown network {name!r} (networks: {', '.join(NETWORKS)})")
    return _network_registry()[name]


def sensor_overrides(name: str) -> dict[str, Any]:
    """Scenario overrides a policy needs (e.g. obstacle circles for DS-RNN)."""
    if name in NETWORKS:
        return dict(NETWORK_SENSORS.get(name, {}))
    if name in PLANNERS:
        return dict(getattr(PLANNERS[name], "sensor_overrides", {}))
    return {}


def sensor_override_args(name: str) -> list[str]:
    """:func:`sensor_overrides` as ``section.field=value`` override strings, in the form
    ``build_world`` and ``load_scenario`` take (after the caller's own overrides)."""
    return [f"{k}={v}" for k, v in sensor_overrides(name).items()]


def make(name: str, env: Any = None, **overrides: Any):
    """Build the registered policy ``name``.

    Networks: ``make("height", scenario="train", hidden_size=128, ...)``; passing a
    :class:`BatchedNavEnv` as ``env`` takes the scenario from it. Planners:
    ``make("goal_seeker", env)``.
    """
    if name in NETWORKS:
        if env is not None and "scenario" not in overrides:
            overrides["scenario"] = env.cfg
        return network_class(name)(**overrides)
    if name in PLANNERS:
        if env is None:
            raise ValueError(f"planner {name!r} needs the env it will drive: make({name!r}, env)")
        return PLANNERS[name](env, **overrides)
    raise KeyError(f"unknown policy {name!r} (registered: {', '.join(names())})")
