"""One way from a policy spec to a policy on its scenario: a planner's name, a shipped
model's name (``height``: the trained model in the package), ``untrained:<network>``, or
a checkpoint file, resolved once (a checkpoint is read once) with the
policy's sensor overrides applied to the scenario. The CLI, evaluation, the viewer and
video rendering all go through :func:`resolve`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ScenarioConfig, load_scenario
from ..extras import RUNTIMES

UNTRAINED = "untrained:"
"""Prefix of a spec for a randomly initialised network (``untrained:height``)."""


@dataclass
class ResolvedPolicy:
    policy: Any
    """A network in eval mode, or a planner ``policy(obs) -> actions`` (bound to env)."""
    env: Any
    """A ``BatchedNavEnv`` of the scenario (``num_envs`` of :func:`resolve`)."""
    name: str
    """The registered name (a checkpoint's network)."""
    label: str
    """How results name it: ``dwa``, ``height`` (the shipped model), ``height:<path>``,
    ``height (untrained)``."""
    scenario: ScenarioConfig
    """The scenario as the policy sees it (its sensor overrides applied)."""


def resolve(spec: str, scenario: str | Path | ScenarioConfig = "train",
            overrides: list[str] | dict[str, Any] | None = None, num_envs: int = 1,
            autoreset: bool = False, runtime: str = "auto") -> ResolvedPolicy:
    """The policy named by ``spec`` on ``scenario`` (with ``overrides`` first, then the
    policy's sensor overrides), and an env of it; a trained network runs on ``runtime``
    (:data:`RUNTIMES`)."""
    import heightnav.modelfile as modelfile

    from ..extras import has_torch, require_torch
    from ..modelfile import shipped_model, shipped_names
    from ..sim.env import BatchedNavEnv
    from . import NETWORKS, PLANNERS, make, sensor_overrides

    if runtime not in RUNTIMES:
        raise ValueError(f"runtime {runtime!r}: one of {', '.join(RUNTIMES)}")
    data = model = None
    untrained = spec.startswith(UNTRAINED)
    shipped = None if untrained or spec in PLANNERS else shipped_model(spec)
    if untrained:
        name = spec[len(UNTRAINED):]
        if name not in NETWORKS:
            raise ValueError(f"policy {spec!r}: {name!r} is not a network "
                             f"({', '.join(NETWORKS)})")
        require_torch(f"policy {spec!r} (a randomly initialised network)")
    elif spec in PLANNERS:
        name = spec
    elif shipped is not None or Path(spec).exists():
        # a shipped model by name (height, height_hallway, ...), a model file or a
        # checkpoint (file or run folder)
        path = shipped or Path(spec)
        if runtime == "numpy" or (runtime == "auto" and not has_torch()):
            if not modelfile.is_model_file(path):
                require_torch(f"policy {spec!r} (a training checkpoint)")
                raise ValueError(f"policy {spec!r}: the NumPy runtime runs model files "
                                 f"({modelfile.SUFFIX}: shipped models, `heightnav sweep "
                                 "--ship`), not training checkpoints")
            model = modelfile.load_model_file(path)
            name = model.policy
        else:
            require_torch(f"policy {spec!r} on the torch runtime")
            from ..rl.checkpoint import load_checkpoint

            data = load_checkpoint(path)
            name = data["config"]["policy"]
    elif spec in NETWORKS:
        # a network name with no trained model: never an untrained network by accident
        raise FileNotFoundError(
            f"policy {spec!r}: no trained {spec} ships with heightnav (shipped: "
            f"{', '.join(shipped_names())}); pass a checkpoint file, or "
            f"{UNTRAINED}{spec} for the randomly initialised network")
    else:
        raise FileNotFoundError(
            f"policy {spec!r}: not a planner ({', '.join(PLANNERS)}), a shipped model "
            f"({', '.join(shipped_names())}), {UNTRAINED}<network> or a checkpoint file")
    if isinstance(overrides, dict):
        overrides = [f"{k}={v}" for k, v in overrides.items()]
    extra = [f"{k}={v}" for k, v in sensor_overrides(name).items()]
    cfg = load_scenario(scenario, [*(overrides or []), *extra])
    env = BatchedNavEnv(cfg, num_envs=num_envs, autoreset=autoreset)
    if model is not None:
        from .numpy_nets import numpy_network

        policy = numpy_network(name, model.weights, model.policy_kwargs,
                               ScenarioConfig.from_dict(model.scenario))
        label = spec if shipped is not None else f"{name}:{spec}"
    elif data is not None:
        from ..rl.checkpoint import network_from_checkpoint

        policy = network_from_checkpoint(data, str(shipped or spec))[0]
        label = spec if shipped is not None else f"{name}:{spec}"
    elif untrained:
        policy, label = make(name, scenario=cfg).eval(), f"{name} (untrained)"
    else:
        policy, label = make(name, env), name
    return ResolvedPolicy(policy, env, name, label, cfg)
