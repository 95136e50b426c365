"""Episode recordings: every step of seeded episodes, in a documented JSON format.

One stepping loop (:func:`play_episode`) drives a policy through a batch-of-one env and
hands each step to callbacks; the GIF renderer (:mod:`heightnav.viz.render`) and the
recorder here both use it, so a recording and a video of the same seed show the same
episode. The format (``docs/recording_format.md``) is what the HTML viewer
(:mod:`heightnav.viz.viewer`) draws from, and nothing else: other tools can read it with
:func:`load_recording` or any JSON + base64 + gzip reader.

Arrays are stored as ``{"dtype", "shape", "scale"?, "data"}`` where ``data`` is the
base64 of the gzip of the little-endian C-order bytes, and the value is ``raw * scale``
when ``scale`` is given (quantized arrays: the point cloud in millimetres, attention
weights in 1/255).
"""

from __future__ import annotations

import base64
import gzip
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "heightnav-recording"
VERSION = 1
POINT_CLOUD_SCALE = 0.001  # stored as uint16 millimetres (ray ranges up to 65 m)
ATTENTION_SCALE = 1 / 255  # attention weights stored as uint8

_DTYPES = {"float32": np.float32, "float64": np.float64, "uint8": np.uint8,
           "uint16": np.uint16, "int32": np.int32, "int64": np.int64}


@dataclass
class StepView:
    """What the policy saw and did at step ``k`` of an episode.

    ``action`` is None on the final call (the state after the last step)."""

    k: int
    env: Any
    obs: dict[str, np.ndarray]
    action: int | None = None
    attention: dict[str, np.ndarray] | None = None
    value: float | None = None
    reward: float | None = None
    reward_terms: dict[str, float] = field(default_factory=dict)


def _numpy(value: Any) -> np.ndarray:
    """A torch tensor or a NumPy array (the two runtimes' attention weights) as NumPy."""
    if hasattr(value, "detach"):
        return value.detach().float().cpu().numpy()
    return np.asarray(value)


def play_episode(env: Any, policy: Any, seed: int, max_steps: int | None = None,
                 on_step: Callable[[StepView], None] | None = None,
                 on_reward: Callable[[StepView], None] | None = None) -> dict[str, Any]:
    """Run one episode of ``seed`` in the batch-of-one ``env`` and return its record.

    ``policy`` is a planner ``policy(obs) -> actions`` or a network (greedy actions).
    ``on_step(view)`` is called while ``env`` holds state k, with observation k, the
    action chosen from it and the network's attention and value; then once more after
    the last step (``view.action is None``). ``on_reward(view)`` is called right after
    action k was applied, with the reward and reward terms it earned (``env`` then holds
    state k+1 and the executed velocities of step k). The record is ``{}`` if
    ``max_steps`` ran out first.
    """
    if env.num_envs != 1:
        raise ValueError("play_episode needs a BatchedNavEnv with num_envs=1")
    env.autoreset = False
    from ..policies.episodes import bind_to_env
    from ..policies.protocol import as_policy, is_network

    network = is_network(policy)
    env = bind_to_env(policy, env)
    driver = as_policy(policy)
    state = driver.initial_state(1)
    obs, _ = env.reset(seeds=[seed])
    limit = max_steps or env.cfg.world.max_steps
    start = np.ones(1, np.bool_)
    record: dict[str, Any] = {}
    for k in range(limit):
        view = StepView(k, env, obs)
        actions, state = driver.act(obs, state, start)
        if network:
            view.attention = {key: np.asarray(_numpy(val)[0], np.float32)
                              for key, val in driver.last_attention.items()
                              if key in ("rh", "hh")} or None
            view.value = None if driver.last_value is None else float(driver.last_value[0])
        view.action = int(np.asarray(actions).reshape(-1)[0])
        if on_step is not None:
            on_step(view)
        obs, reward, _, _, info = env.step(actions)
        view.reward = float(reward[0])
        view.reward_terms = {name: float(v[0]) for name, v in info["reward_terms"].items()}
        if on_reward is not None:
            on_reward(view)
        start[:] = False
        if info["episodes"]:  # autoreset is off: obs is the ending episode's last one
            record = info["episodes"][0]
            break
    if on_step is not None:
        on_step(StepView(k + 1, env, obs))
    return record


class EpisodeRecorder:
    """Collects the arrays of one episode from :func:`play_episode` callbacks."""

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {}
        self.world: dict[str, Any] | None = None
        self.reward_names: list[str] = []

    def _add(self, name: str, value: Any) -> None:
        # a copy: state rows are views that the next step overwrites
        self.rows.setdefault(name, []).append(np.array(value))

    def __call__(self, view: StepView) -> None:
        env, s = view.env, view.env.state
        H = env.max_humans
        if self.world is None:
            self.world = episode_static(env)
        # state k (before action k), observation k
        self._add("robot", [s.pos[0, H, 0], s.pos[0, H, 1], s.theta[0]])
        self._add("humans", np.concatenate([s.pos[0, :H], s.vel[0, :H]], axis=1))
        self._add("human_active", s.active[0, :H])
        self._add("detected", env.detected[0])
        self._add("point_cloud", view.obs["point_cloud"][0])
        self._add("obs_robot", view.obs["robot"][0])
        if "humans" in view.obs:
            self._add("obs_humans", view.obs["humans"][0])
            self._add("obs_human_mask", view.obs["human_mask"][0])
        if view.action is None:
            return
        # what was chosen at step k from observation k
        self._add("action", view.action)
        if view.value is not None:
            self._add("value", view.value)
        if view.attention:
            m = view.obs["humans"].shape[1]
            self._add("attention_rh", view.attention.get("rh", np.zeros(m)))
            self._add("attention_hh", view.attention.get("hh", np.zeros((m, m))))

    def reward(self, view: StepView) -> None:
        """After action k: the executed (v, w) and what the action earned."""
        self._add("executed_vw", view.env.state.exec_vw[0])
        self._add("reward", view.reward)
        self._add("reward_terms", list(view.reward_terms.values()))
        self.reward_names = list(view.reward_terms)

    def episode(self, policy: str, scenario: str, seed: int,
                record: dict[str, Any]) -> dict[str, Any]:
        """The recorded episode as a format-ready dict (arrays still numpy)."""
        a = {k: np.stack(v) for k, v in self.rows.items()}
        arrays: dict[str, Any] = {
            "robot": a["robot"].astype(np.float32),
            "humans": a["humans"].astype(np.float32),
            "human_active": a["human_active"].astype(np.uint8),
            "detected": a["detected"].astype(np.uint8),
            "point_cloud": (np.clip(a["point_cloud"], 0, 65.0) / POINT_CLOUD_SCALE
                            ).round().astype(np.uint16),
            "obs_robot": a["obs_robot"].astype(np.float32),
        }
        if "obs_humans" in a:
            arrays["obs_humans"] = a["obs_humans"].astype(np.float32)
            arrays["obs_human_mask"] = a["obs_human_mask"].astype(np.uint8)
        steps = len(a.get("action", []))
        if steps:
            arrays["action"] = a["action"].astype(np.uint8)
            arrays["executed_vw"] = a["executed_vw"].astype(np.float32)
            arrays["reward"] = a["reward"].astype(np.float32)
            arrays["reward_terms"] = a["reward_terms"].astype(np.float32)
        if "value" in a:
            arrays["value"] = a["value"].astype(np.float32)
        for key in ("attention_rh", "attention_hh"):
            if key in a:
                arrays[key] = (np.clip(a[key], 0, 1) / ATTENTION_SCALE).round().astype(np.uint8)
        metrics = {k: v for k, v in record.items()
                   if isinstance(v, (int, float, bool, str)) and k not in ("env",)}
        return {
            "policy": policy,
            "scenario": scenario,
            "seed": int(seed),
            "outcome": record.get("outcome", "unfinished"),
            "metrics": _finite(metrics),
            "num_steps": steps,
            "reward_names": self.reward_names,
            "world": self.world,
            "arrays": arrays,
        }


def episode_static(env: Any) -> dict[str, Any]:
    """The static part of env 0's episode: arena, obstacles, goal, sizes, sensor."""
    s, cfg = env.state, env.cfg
    H = env.max_humans
    obstacles = [s.verts[0, 4 * k:4 * k + 4].round(4).tolist() for k in range(int(s.n_rects[0]))]
    static = {
        "arena_size": float(cfg.world.arena_size),
        "time_step": float(cfg.world.time_step),
        "robot_radius": float(cfg.robot.radius),
        "human_radius": float(cfg.humans.radius),
        "goal": [float(s.goal[0, H, 0]), float(s.goal[0, H, 1])],
        "goal_radius": float(cfg.goal_radius),
        "obstacles": obstacles,
        "reactive": s.reactive[0, :H].astype(bool).tolist(),
        "num_rays": int(cfg.sensors.num_rays),
        "ray_range": float(cfg.sensors.ray_range),
        "detection_fov_deg": float(cfg.sensors.detection_fov),
        "detection_range": float(cfg.sensors.detection_range_max),
        "actions": _action_table(env),
    }
    if cfg.drift.enabled:  # the robot's map, where it can differ from the world
        static["map_obstacles"] = [s.map_verts[0, 4 * k:4 * k + 4].round(4).tolist()
                                   for k in range(int(s.n_map_rects[0]))]
    return static


def _action_table(env: Any) -> list[str]:
    """Human-readable meaning of each discrete action, from the robot config."""
    from ..sim.actions import N_ACTIONS, action_deltas

    r = env.cfg.robot
    names = []
    for a in range(N_ACTIONS):
        dv, dw = action_deltas(a)
        names.append(f"dv {dv * r.delta_speed:+.2f} m/s, dw {dw * r.delta_rotation:+.2f} rad/s")
    return names


def _finite(d: dict[str, Any]) -> dict[str, Any]:
    # JSON has no NaN: missing values (no human ever seen) become null
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in d.items()}


def record_episodes(specs: list[tuple[Any, Any, str, str, int]],
                    progress: Callable[[dict[str, Any]], None] | None = None
                    ) -> list[dict[str, Any]]:
    """Record ``(policy, env, policy_label, scenario_label, seed)`` episodes."""
    out = []
    for policy, env, label, scenario, seed in specs:
        rec = EpisodeRecorder()
        record = play_episode(env, policy, seed, on_step=rec, on_reward=rec.reward)
        out.append(rec.episode(label, scenario, seed, record))
        if progress is not None:
            progress(out[-1])
    return out


# ---------------------------------------------------------------------------- format

def encode_array(arr: np.ndarray) -> dict[str, Any]:
    arr = np.ascontiguousarray(arr)
    name = arr.dtype.name
    if name not in _DTYPES:
        raise TypeError(f"recording arrays must be one of {sorted(_DTYPES)}, got {name}")
    raw = arr.astype(arr.dtype.newbyteorder("<"), copy=False).tobytes()
    # mtime=0: the same episode always gives the same bytes
    data = base64.b64encode(gzip.compress(raw, compresslevel=6, mtime=0)).decode("ascii")
    return {"dtype": name, "shape": list(arr.shape), "data": data}


def decode_array(spec: dict[str, Any]) -> np.ndarray:
    dtype = np.dtype(_DTYPES[spec["dtype"]]).newbyteorder("<")
    raw = gzip.decompress(base64.b64decode(spec["data"]))
    arr = np.frombuffer(raw, dtype=dtype).reshape(spec["shape"])
    return arr * spec["scale"] if "scale" in spec else arr


_SCALES = {"point_cloud": POINT_CLOUD_SCALE, "attention_rh": ATTENTION_SCALE,
           "attention_hh": ATTENTION_SCALE}


def to_document(episodes: list[dict[str, Any]], title: str = "") -> dict[str, Any]:
    """The JSON document of ``episodes`` (format ``heightnav-recording`` version 1)."""
    from .._version import __version__

    docs = []
    for ep in episodes:
        arrays = {}
        for name, arr in ep["arrays"].items():
            spec = encode_array(arr)
            if name in _SCALES:
                spec["scale"] = _SCALES[name]
            arrays[name] = spec
        docs.append({**ep, "arrays": arrays})
    return {"format": FORMAT, "version": VERSION, "created_by": f"heightnav {__version__}",
            "title": title, "episodes": docs}


def save_recording(episodes: list[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(to_document(episodes, title)))
    tmp.replace(path)
    return path


def load_recording(source: str | Path | dict[str, Any]) -> dict[str, Any]:
    """A recording document with its arrays decoded to numpy (scaled to real units)."""
    doc = source if isinstance(source, dict) else json.loads(Path(source).read_text())
    if doc.get("format") != FORMAT:
        raise ValueError(f"not a heightnav recording (format {doc.get('format')!r})")
    if int(doc.get("version", 0)) > VERSION:
        raise ValueError(f"recording version {doc['version']} is newer than this "
                         f"heightnav reads ({VERSION}): upgrade heightnav")
    episodes = [{**ep, "arrays": {k: decode_array(v) for k, v in ep["arrays"].items()}}
                for ep in doc["episodes"]]
    return {**doc, "episodes": episodes}
