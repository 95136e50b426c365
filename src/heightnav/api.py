"""The Python API: load a shipped model (or a planner) and act on Gymnasium observations.

    import heightnav

    policy = heightnav.load("height")          # NumPy runtime without torch
    env = policy.make_env("more_crowded")      # gymnasium env with the policy's sensors
    obs, info = env.reset(seed=0)
    state, start = None, True
    while True:
        action, state = policy.predict(obs, state, episode_start=start)
        obs, reward, terminated, truncated, info = env.step(action)
        start = False
        if terminated or truncated:
            break

``predict`` takes one observation (a dict of arrays, as ``env.reset`` gives) or a batch
(a leading axis, as a vector env gives) and returns the action(s) and the recurrent
state to pass back, in Stable-Baselines3's style. A planner (``dwa``, ``orca``, ...)
and a network that reads planner inputs (``astar_cnn``'s A* waypoints, ``drl_vo``'s
sub-goal) act on the env they were bound to by :meth:`LoadedPolicy.make_env` (or
:meth:`LoadedPolicy.bind`): they read its map and state.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .config import ScenarioConfig, load_scenario

__all__ = ["LoadedPolicy", "load", "make_env"]


class LoadedPolicy:
    """A trained network or a planner behind one ``predict`` call."""

    def __init__(self, name: str, label: str, network: Any | None, scenario: ScenarioConfig,
                 runtime: str, seed: int = 0) -> None:
        self.name = name
        """The registered network or planner name (``height``, ``dwa``)."""
        self.label = label
        """How results name it (a shipped model's own name, ``height_robust``)."""
        self.network = network
        """The NumPy runtime or the torch network; None for a planner."""
        self.scenario = scenario
        """The scenario it was trained on (a planner: ``train``)."""
        self.runtime = runtime
        """``numpy``, ``torch`` or ``planner``."""
        self.planner: Any = None
        self.inputs: Any = None
        self.engine: Any = None
        self.rng = np.random.default_rng(seed)
        """Draws the actions of ``predict(..., deterministic=False)`` (NumPy runtime)."""
        self._driver: Any = None

    # ------------------------------------------------------------ environments
    @property
    def sensor_overrides(self) -> dict[str, Any]:
        """The scenario settings this policy's inputs need (DS-RNN's obstacle vertices)."""
        from .policies import sensor_overrides

        return sensor_overrides(self.name)

    def make_env(self, scenario: str | Path | ScenarioConfig | None = None,
                 num_envs: int | None = None, overrides: dict[str, Any] | None = None,
                 render_mode: str | None = None) -> Any:
        """A Gymnasium env of ``scenario`` (default: the policy's training scenario) with
        the sensors this policy reads, bound to it; ``num_envs``: a vector env (same-step
        autoreset) of that many."""
        return make_env(scenario if scenario is not None else self.scenario, num_envs,
                        overrides, render_mode, policy=self)

    def bind(self, env: Any) -> LoadedPolicy:
        """Act on ``env`` (a heightnav Gymnasium env, or its ``BatchedNavEnv``): planners
        and planner inputs read its map and state; DS-RNN sizes its states for it."""
        engine = getattr(getattr(env, "unwrapped", env), "engine", env)
        missing = {k: v for k, v in self.sensor_overrides.items()
                   if _setting(engine.cfg, k) != v}
        if missing:
            raise ValueError(f"{self.label} reads sensors the env lacks: make it with "
                             f"policy.make_env(...) or the overrides {missing}")
        self.engine = engine
        if self.network is None:
            from .policies import make

            self.planner = make(self.name, engine)
        else:
            from .policies.astar import PlannerInputs

            self.inputs = PlannerInputs.for_policy(engine, self.network)
            if not self.inputs.keys:
                self.inputs = None
            if hasattr(self.network, "fit_scenario"):
                self.network.fit_scenario(engine.world)
        return self

    # ------------------------------------------------------------ acting
    def initial_state(self, batch: int = 1) -> Any:
        """The recurrent state before an episode (None for a planner)."""
        if self.network is None:
            return None
        return self.network.initial_state(batch)

    def predict(self, obs: dict[str, Any], state: Any = None,
                episode_start: Any = None, deterministic: bool = True) -> tuple[Any, Any]:
        """(actions, state) for one observation (an int action) or a batch (an array).

        ``state``: what the last call returned (None: the start of an episode);
        ``episode_start``: True where an episode begins (default: True when ``state`` is
        None, else False)."""
        single = np.ndim(obs["robot"]) == 1
        batch = {k: np.asarray(v)[None] if single else np.asarray(v) for k, v in obs.items()}
        n = len(batch["robot"])
        if self.network is None:
            if self.planner is None:
                raise RuntimeError(f"planner {self.name!r} acts on an env: "
                                   "policy.make_env(...) or policy.bind(env) first")
            actions = np.asarray(self.planner(batch)).reshape(-1)
            return (int(actions[0]) if single else actions), None
        if self.inputs is not None:
            batch = self.inputs(dict(batch))
        elif any(k in ("waypoints", "subgoal") for k in self.network.obs_keys) \
                and not all(k in batch for k in self.network.obs_keys):
            raise RuntimeError(f"{self.label} reads planner inputs ("
                               f"{', '.join(self.network.obs_keys)}): policy.make_env(...) "
                               "or policy.bind(env) first")
        if state is None:
            state = self.initial_state(n)
        start = np.broadcast_to(np.asarray(state is None if episode_start is None
                                           else episode_start, bool).reshape(-1), (n,))
        actions, state = self._act(batch, state, start, deterministic)
        return (int(actions[0]) if single else actions), state

    def _act(self, obs: dict[str, np.ndarray], state: Any, start: np.ndarray,
             deterministic: bool) -> tuple[np.ndarray, Any]:
        if self._driver is None:
            from .policies.protocol import as_policy

            self._driver = as_policy(self.network, rng=self.rng)
        self._driver.deterministic = deterministic
        if self.runtime == "torch":
            import torch

            state = torch.as_tensor(state)
        return self._driver.act(obs, state, start.copy())

    def __repr__(self) -> str:
        return f"LoadedPolicy({self.label!r}, runtime={self.runtime!r})"


def _setting(cfg: ScenarioConfig, dotted: str) -> Any:
    value: Any = cfg
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def load(spec: str | Path = "height", runtime: str = "auto", seed: int = 0) -> LoadedPolicy:
    """A shipped model by name (``height``, ``height_robust``, ``homogat``, ...), a model
    file (``.npz``), a training checkpoint (``.pt``, run folder: torch), or a planner
    (``dwa``, ``orca``, ``astar``, ...). ``runtime``: ``auto`` (torch where installed,
    else NumPy), ``numpy`` or ``torch``; ``seed``: the NumPy runtime's sampling."""
    import heightnav.modelfile as modelfile

    from .extras import RUNTIMES
    from .policies import PLANNERS
    from .policies.spec import load_trained

    spec = str(spec)
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime {runtime!r}: one of {', '.join(RUNTIMES)}")
    if spec in PLANNERS:
        return LoadedPolicy(spec, spec, None, load_scenario("train"), "planner", seed)
    shipped = modelfile.shipped_model(spec)
    path = shipped or Path(spec)
    if shipped is None and not path.exists():
        raise FileNotFoundError(
            f"policy {spec!r}: not a planner ({', '.join(PLANNERS)}), a shipped model "
            f"({', '.join(modelfile.shipped_names())}) or a model / checkpoint file")
    label = spec if shipped is not None else f"{path.name}"
    trained = load_trained(path, spec, runtime)
    return LoadedPolicy(trained.name, label, trained.network, trained.scenario,
                        trained.runtime, seed)


def make_env(scenario: str | Path | ScenarioConfig = "train", num_envs: int | None = None,
             overrides: dict[str, Any] | None = None, render_mode: str | None = None,
             policy: LoadedPolicy | None = None) -> Any:
    """``gymnasium.make("heightnav/CrowdNav-v0", ...)`` (``num_envs``: the vector env)
    with ``policy``'s sensors switched on, and ``policy`` bound to it."""
    import gymnasium

    from .gym import ENV_ID, CrowdNavVectorEnv
    from .sim.world import build_world

    settings = dict(overrides or {})
    if policy is not None:
        settings.update(policy.sensor_overrides)
    if isinstance(scenario, ScenarioConfig):
        # compiled here, once, with the policy's sensors: the env takes the World
        scenario = build_world(scenario, [f"{k}={v}" for k, v in settings.items()])
        settings = {}
    if num_envs is None:
        env = gymnasium.make(ENV_ID, scenario=scenario, overrides=settings or None,
                             render_mode=render_mode)
    else:
        env = CrowdNavVectorEnv(int(num_envs), scenario=scenario, overrides=settings or None)
    if policy is not None:
        policy.bind(env)
    return env
