"""One way from a policy spec to a policy on its scenario: a registered planner or
network name, or a checkpoint file, resolved once (a checkpoint is read once) with the
policy's sensor overrides applied to the scenario. The CLI, evaluation, the viewer and
video rendering all go through :func:`resolve`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ScenarioConfig, load_scenario


@dataclass
class ResolvedPolicy:
    policy: Any
    """A network in eval mode, or a planner ``policy(obs) -> actions`` (bound to env)."""
    env: Any
    """A ``BatchedNavEnv`` of the scenario (``num_envs`` of :func:`resolve`)."""
    name: str
    """The registered name (a checkpoint's network)."""
    label: str
    """How results name it: ``dwa``, ``height (untrained)``, ``height:<path>``."""
    scenario: ScenarioConfig
    """The scenario as the policy sees it (its sensor overrides applied)."""


def resolve(spec: str, scenario: str | Path | ScenarioConfig = "train",
            overrides: list[str] | dict[str, Any] | None = None, num_envs: int = 1,
            autoreset: bool = False) -> ResolvedPolicy:
    """The policy named by ``spec`` on ``scenario`` (with ``overrides`` first, then the
    policy's sensor overrides), and an env of it."""
    from ..sim.env import BatchedNavEnv
    from . import NETWORKS, PLANNERS, make, sensor_overrides

    data = None
    if spec in NETWORKS or spec in PLANNERS:
        name = spec
    elif Path(spec).exists():
        from ..rl.checkpoint import load_checkpoint

        data = load_checkpoint(spec)
        name = data["config"]["policy"]
    else:
        raise FileNotFoundError(f"policy {spec!r}: neither a registered policy "
                                f"({', '.join([*NETWORKS, *PLANNERS])}) nor a checkpoint")
    if isinstance(overrides, dict):
        overrides = [f"{k}={v}" for k, v in overrides.items()]
    extra = [f"{k}={v}" for k, v in sensor_overrides(name).items()]
    cfg = load_scenario(scenario, [*(overrides or []), *extra])
    env = BatchedNavEnv(cfg, num_envs=num_envs, autoreset=autoreset)
    if data is not None:
        from ..rl.checkpoint import network_from_checkpoint

        policy = network_from_checkpoint(data, spec)[0]
        label = f"{name}:{spec}"
    elif name in NETWORKS:
        policy, label = make(name, scenario=cfg).eval(), f"{name} (untrained)"
    else:
        policy, label = make(name, env), name
    return ResolvedPolicy(policy, env, name, label, cfg)
