"""One way from a policy spec to a policy on its scenario: a planner's name, a shipped
model's name (``height``: the trained model in the package), ``untrained:<network>``, or
a checkpoint file, resolved once (a checkpoint is read once) with the
policy's sensor overrides applied to the scenario. The CLI, evaluation, the viewer and
video rendering all go through :func:`resolve`; :func:`load_trained` (weights on a
runtime) serves it and the Python API alike, :func:`network_from_checkpoint` builds the
torch network a checkpoint holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ScenarioConfig, SensorConfig
from ..extras import RUNTIMES, has_torch, require_torch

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
    from ..modelfile import shipped_model, shipped_names
    from ..sim.env import BatchedNavEnv
    from ..sim.world import build_world
    from . import NETWORKS, PLANNERS, make, sensor_override_args

    if runtime not in RUNTIMES:
        raise ValueError(f"runtime {runtime!r}: one of {', '.join(RUNTIMES)}")
    trained = None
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
        trained = load_trained(shipped or Path(spec), spec, runtime)
        name = trained.name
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
    extra = sensor_override_args(name)
    own = kept_settings(trained.scenario) if trained is not None else []
    world = build_world(scenario, [*own, *(overrides or []), *extra])
    cfg = world.cfg
    env = BatchedNavEnv(world, num_envs=num_envs, autoreset=autoreset)
    if trained is not None:
        policy = trained.network
        label = spec if shipped is not None else f"{name}:{spec}"
    elif untrained:
        policy, label = make(name, scenario=world).eval(), f"{name} (untrained)"
    else:
        policy, label = make(name, env), name
    return ResolvedPolicy(policy, env, name, label, cfg)


POINT_CLOUD_SENSING = ("point_cloud_source", "lidar_range_noise_std", "lidar_dropout",
                       "fused_tolerance")
"""The sensor settings a trained network keeps wherever it runs: what its point cloud
is made of (a network trained on the fused source is evaluated on it)."""


def point_cloud_sensing(trained: ScenarioConfig) -> list[str]:
    """Overrides for the point-cloud settings a network was trained with, where they are
    not the defaults (before the caller's own overrides, which win)."""
    default = SensorConfig()
    return [f"sensors.{k}={getattr(trained.sensors, k)}" for k in POINT_CLOUD_SENSING
            if getattr(trained.sensors, k) != getattr(default, k)]


KEPT_DESIGN = (("sensors", "grid_velocity"), ("robot", "reverse"))
"""Settings that are part of a network's design wherever it runs: the input channels it
reads and the robot it drives (DRL-VO as its authors define it: velocity channels, a
forward-only robot)."""


def kept_settings(trained: ScenarioConfig) -> list[str]:
    """Overrides for what a trained network keeps from its training scenario where that
    is not the default: its point-cloud sensing and :data:`KEPT_DESIGN`."""
    out = point_cloud_sensing(trained)
    for section, key in KEPT_DESIGN:
        value = getattr(getattr(trained, section), key)
        if value != getattr(getattr(ScenarioConfig(), section), key):
            out.append(f"{section}.{key}={value}")
    return out


@dataclass
class TrainedNetwork:
    name: str
    """The network's registered name (``height``, ``dsrnn``, ...)."""
    network: Any
    """A torch network in eval mode, or a NumPy runtime."""
    scenario: ScenarioConfig
    """The scenario it was trained on (as stored with the weights)."""
    runtime: str
    """``numpy`` or ``torch``."""


def load_trained(path: str | Path, spec: str, runtime: str = "auto") -> TrainedNetwork:
    """The network in a model file or checkpoint at ``path`` on ``runtime`` (``auto``:
    torch where installed, otherwise NumPy, which runs model files only); ``spec`` is
    how errors name it."""
    import heightnav.modelfile as modelfile

    if runtime == "numpy" or (runtime == "auto" and not has_torch()):
        if not modelfile.is_model_file(path):
            require_torch(f"policy {spec!r} (a training checkpoint)")
            raise ValueError(f"policy {spec!r}: the NumPy runtime runs model files "
                             f"({modelfile.SUFFIX}: shipped models, `heightnav sweep "
                             "--ship`), not training checkpoints")
        from .numpy_nets import numpy_network

        model = modelfile.load_model_file(path)
        scenario = ScenarioConfig.from_dict(model.scenario)
        net = numpy_network(model.policy, model.weights, model.policy_kwargs, scenario)
        return TrainedNetwork(model.policy, net, scenario, "numpy")
    require_torch(f"policy {spec!r} on the torch runtime")
    from ..core.checkpoint import load_checkpoint

    data = load_checkpoint(path)
    net, scenario = network_from_checkpoint(data, str(path))
    return TrainedNetwork(data["config"]["policy"], net, scenario, "torch")


def load_policy(path: str | Path) -> tuple[Any, ScenarioConfig]:
    """The network stored in a checkpoint or model file (torch, eval mode) and its
    scenario config."""
    from ..core.checkpoint import load_checkpoint

    return network_from_checkpoint(load_checkpoint(path), path)


def network_from_checkpoint(data: dict[str, Any], path: str | Path = "<memory>"
                            ) -> tuple[Any, ScenarioConfig]:
    """The torch network (eval mode) and scenario of a loaded checkpoint's contents."""
    from ..core.checkpoint import CheckpointError
    from ..sim.world import compile_world
    from . import make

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
        scenario = ScenarioConfig.from_dict(data["scenario"])  # validated here
        net = make(cfg["policy"], scenario=compile_world(scenario), **kwargs)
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
