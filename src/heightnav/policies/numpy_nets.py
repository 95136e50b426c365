"""Every shipped network in NumPy: trained models run without torch.

:func:`numpy_network` builds the runtime of a model file (:mod:`heightnav.modelfile`):
the same arithmetic as the torch network of the same name (the parity tests compare
logits, values and states on recorded observations), for a batch of any size, actor and
critic. The HEIGHT family runs on :class:`~heightnav.policies.numpy_height.
NumpyHeightPolicy` (the robot's batch-1 fast path); HomoGAT, DS-RNN, A*+CNN and DRL-VO
are written here on a few shared layers. ``dsrnn_circles`` (never shipped) is torch only.

A runtime has the run-time interface of :mod:`heightnav.policies.runtime`: ``obs_keys``,
``initial_state(batch)``, ``step(obs, state, episode_start) -> PolicyStep`` and ``act``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import ScenarioConfig
from ..sim.actions import N_ACTIONS
from ..sim.world import World, build_world
from .catalog import HEIGHT_SWITCHES, PADDING_VALUE, attention_score_scale
from .numpy_height import EXPORT_FORMAT, NumpyHeightPolicy
from .runtime import PolicyStep

CONV_STRIDE = 2
"""The stride of every layer of the point-cloud / lidar CNN and of DRL-VO's grid CNN
(``policies.base.conv1d_stack``, ``DRLVO``); not stored in the weights."""


class _Weights:
    """A state dict's arrays with the layer shapes the runtimes use."""

    def __init__(self, weights: dict[str, np.ndarray]) -> None:
        self.w = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in weights.items()}

    def has(self, name: str) -> bool:
        return f"{name}.weight" in self.w

    def linear(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(W^T, b) of the Linear ``name``."""
        try:
            return np.ascontiguousarray(self.w[f"{name}.weight"].T), self.w[f"{name}.bias"]
        except KeyError:
            raise ValueError(f"the model file lacks layer {name!r}: not the network its "
                             "config names") from None

    def mlp(self, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """The Linear layers of the ``policies.base.mlp`` Sequential ``name``, in order."""
        idx = sorted(int(k.split(".")[-2]) for k in self.w
                     if k.startswith(f"{name}.") and k.endswith(".weight")
                     and k.count(".") == name.count(".") + 2)
        if not idx:
            raise ValueError(f"the model file lacks layers {name}.*: not the network its "
                             "config names")
        return [self.linear(f"{name}.{i}") for i in idx]

    def conv(self, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """(kernel, bias) of each convolution of the Sequential ``name``."""
        idx = sorted(int(k.split(".")[-2]) for k in self.w
                     if k.startswith(f"{name}.") and k.endswith(".weight"))
        return [(self.w[f"{name}.{i}.weight"], self.w[f"{name}.{i}.bias"]) for i in idx]


# ------------------------------------------------------------------ layers
def _affine(x: np.ndarray, layer: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    weight_t, bias = layer
    return x @ weight_t + bias


def _mlp(x: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]], act=None) -> np.ndarray:
    """``policies.base.mlp``: every Linear followed by the activation (ReLU default)."""
    for layer in layers:
        x = _affine(x, layer)
        x = np.tanh(x) if act == "tanh" else np.maximum(x, 0.0)
    return x


def _conv1d_relu_stack(x: np.ndarray, convs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """(N, L) -> the CNN's flattened output (N, C * L') in torch's (C, L) order."""
    x = x[:, None, :]
    for kernel, bias in convs:
        c_out, c_in, k = kernel.shape
        n, _, length = x.shape
        l_out = (length - k) // CONV_STRIDE + 1
        idx = np.arange(l_out)[:, None] * CONV_STRIDE + np.arange(k)[None, :]
        cols = x[:, :, idx].transpose(0, 2, 1, 3).reshape(n, l_out, c_in * k)
        x = np.maximum(cols @ kernel.reshape(c_out, -1).T + bias, 0.0).transpose(0, 2, 1)
    return x.reshape(x.shape[0], -1)


def _conv2d_relu_stack(x: np.ndarray, convs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """(N, H, W) or (N, C, H, W) -> the CNN's flattened output (N, C' * H' * W') in
    torch's order."""
    x = x[:, None] if x.ndim == 3 else x
    for kernel, bias in convs:
        c_out, c_in, kh, kw = kernel.shape
        n, _, h, w = x.shape
        h_out, w_out = (h - kh) // CONV_STRIDE + 1, (w - kw) // CONV_STRIDE + 1
        rows = (np.arange(h_out)[:, None] * CONV_STRIDE + np.arange(kh)[None, :])
        cols = (np.arange(w_out)[:, None] * CONV_STRIDE + np.arange(kw)[None, :])
        # patches (N, C, H', kh, W', kw) -> (N, H', W', C * kh * kw)
        patches = x[:, :, rows[:, :, None, None], cols[None, None, :, :]]
        patches = patches.transpose(0, 2, 4, 1, 3, 5).reshape(n, h_out, w_out, -1)
        y = np.maximum(patches @ kernel.reshape(c_out, -1).T + bias, 0.0)
        x = y.transpose(0, 3, 1, 2)
    return x.reshape(x.shape[0], -1)


def _masked_softmax(scores: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``policies.base.masked_softmax``: zero weight on masked entries, all-zero rows
    where nothing is visible."""
    filled = np.where(mask, scores, -1e9)
    filled = filled - filled.max(-1, keepdims=True)
    e = np.exp(filled)
    return e / e.sum(-1, keepdims=True) * mask


def _robot_frame(robot: np.ndarray, humans: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """``policies.base.robot_frame``: egocentric robot features and humans."""
    px, py, gx, gy, theta, v, w = np.moveaxis(robot, -1, 0)
    c, s = np.cos(theta), np.sin(theta)
    dx, dy = gx - px, gy - py
    feats = np.stack([c * dx + s * dy, -s * dx + c * dy, np.sqrt(dx * dx + dy * dy),
                      v, w, c, s], axis=-1)
    if humans is None:
        return feats, None
    c2, s2 = c[:, None], s[:, None]
    hx, hy, hvx, hvy = np.moveaxis(humans, -1, 0)
    rel = np.stack([c2 * hx + s2 * hy, -s2 * hx + c2 * hy,
                    c2 * hvx + s2 * hvy, -s2 * hvx + c2 * hvy], axis=-1)
    return feats, rel


def _points_in_robot_frame(robot: np.ndarray, points: np.ndarray, absolute: bool) -> np.ndarray:
    """``policies.baselines._points_in_robot_frame``: (N, K, 2) points in the robot frame."""
    dx, dy = points[..., 0], points[..., 1]
    if absolute:
        dx, dy = dx - robot[:, 0:1], dy - robot[:, 1:2]
    c, s = np.cos(robot[:, 4:5]), np.sin(robot[:, 4:5])
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


def _gru_step(x_proj: np.ndarray, h: np.ndarray, hidden: tuple[np.ndarray, np.ndarray]
              ) -> np.ndarray:
    """``policies.gru.gru_step`` from the projected input; gate order r, z, n."""
    gh = _affine(h, hidden)
    size = h.shape[-1]
    r = 1.0 / (1.0 + np.exp(-(x_proj[:, :size] + gh[:, :size])))
    z = 1.0 / (1.0 + np.exp(-(x_proj[:, size:2 * size] + gh[:, size:2 * size])))
    n = np.tanh(x_proj[:, 2 * size:] + r * gh[:, 2 * size:])
    return (1.0 - z) * n + z * h


# ------------------------------------------------------------------ networks
class NumpyNetwork:
    """Base: ``encode`` (per network) -> GRU core -> actor and critic heads."""

    obs_keys: tuple[str, ...] = ()
    subgoal_lookahead = 0.0

    def __init__(self, weights: _Weights, kwargs: dict[str, Any], cfg: ScenarioConfig) -> None:
        self.cfg = cfg
        self.kwargs = kwargs
        self.actor = weights.mlp("actor")
        self.actor_out = weights.linear("actor_out")
        self.critic = weights.mlp("critic")
        self.critic_out = weights.linear("critic_out")
        if weights.has("gru_input"):
            self.gru_input, self.gru_hidden = (weights.linear("gru_input"),
                                               weights.linear("gru_hidden"))
            self.hidden_size = self.gru_hidden[0].shape[0]
        if self.actor_out[0].shape[1] != N_ACTIONS:
            raise ValueError(f"the model's actor has {self.actor_out[0].shape[1]} outputs, "
                             f"the simulator {N_ACTIONS} actions")
        self.last_attention: dict[str, np.ndarray] = {}

    def initial_state(self, batch: int = 1) -> np.ndarray:
        return np.zeros((batch, self.hidden_size), np.float32)

    def encode(self, obs: dict[str, np.ndarray]) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def _heads(self, out: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        logits = _affine(_mlp(out, self.actor, "tanh"), self.actor_out)
        value = _affine(_mlp(out, self.critic, "tanh"), self.critic_out)[:, 0]
        return logits, value

    def step(self, obs: dict[str, np.ndarray], state: np.ndarray,
             episode_start: np.ndarray | bool = False) -> PolicyStep:
        x = _affine(self.encode(_float_obs(obs, self.obs_keys)), self.gru_input)
        keep = ~np.broadcast_to(np.asarray(episode_start, bool), (x.shape[0],))
        h = _gru_step(x, np.asarray(state, np.float32) * keep[:, None], self.gru_hidden)
        logits, value = self._heads(h)
        return PolicyStep(logits.astype(np.float32), value.astype(np.float32),
                          h.astype(np.float32))

    def act(self, obs: dict[str, np.ndarray], state: np.ndarray,
            episode_start: np.ndarray | bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Greedy actions (B,) and the new state."""
        out = self.step(obs, state, episode_start)
        return out.logits.argmax(-1), out.state


def _float_obs(obs: dict[str, np.ndarray], keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    missing = [k for k in keys if k not in obs]
    if missing:
        raise KeyError(f"observation lacks {missing}: enable the matching sensors "
                       "(see the policy's sensor_overrides)")
    return {k: (np.asarray(obs[k], bool) if k.endswith("mask")
                else np.asarray(obs[k], np.float32)) for k in keys}


class NumpyHomoGAT(NumpyNetwork):
    obs_keys = ("robot", "point_cloud", "humans", "human_mask")

    def __init__(self, weights: _Weights, kwargs: dict[str, Any], cfg: ScenarioConfig) -> None:
        super().__init__(weights, kwargs, cfg)
        self.egocentric = bool(kwargs.get("egocentric", True))
        self.point_cloud_scale = float(kwargs.get("point_cloud_scale", 5.0))
        self.heads = int(kwargs.get("heads", 8))
        self.robot_token = weights.mlp("robot_token")
        self.human_token = weights.mlp("human_token")
        self.cnn = weights.conv("cnn")
        self.cloud_token = weights.mlp("cloud_token")
        self.q, self.k, self.v = (weights.linear(f"attention.{n}") for n in "qkv")
        self.out = weights.linear("attention.out")
        self.merge = weights.mlp("merge")

    def encode(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        robot, humans = obs["robot"], obs["humans"]
        if self.egocentric:
            robot, humans = _robot_frame(robot, humans)
        n = robot.shape[0]
        r = _mlp(robot, self.robot_token)[:, None, :]
        c = _mlp(_conv1d_relu_stack(obs["point_cloud"] / self.point_cloud_scale, self.cnn),
                 self.cloud_token)[:, None, :]
        tokens = np.concatenate([r, c, _mlp(humans, self.human_token)], axis=1)
        mask = np.concatenate([np.ones((n, 2), bool), obs["human_mask"]], axis=1)
        # the robot's row of the multi-head attention (MaskedMultiHeadAttention)
        dim = self.q[0].shape[1]
        dh = dim // self.heads
        q = _affine(r, self.q).reshape(n, 1, self.heads, dh).transpose(0, 2, 1, 3)
        k = _affine(tokens, self.k).reshape(n, -1, self.heads, dh).transpose(0, 2, 1, 3)
        v = _affine(tokens, self.v).reshape(n, -1, self.heads, dh).transpose(0, 2, 1, 3)
        wts = _masked_softmax(q @ k.transpose(0, 1, 3, 2) / math.sqrt(dh),
                              mask[:, None, None, :])
        self.last_attention = {"tokens": wts.mean(1)[:, 0]}
        out = _affine((wts @ v).transpose(0, 2, 1, 3).reshape(n, 1, dim), self.out)
        return _mlp(out[:, 0], self.merge)


class _NumpyLidarNetwork(NumpyNetwork):
    """A network with the lidar CNN (``cnn`` -> ``lidar_out``) and a state MLP."""

    def __init__(self, weights: _Weights, kwargs: dict[str, Any], cfg: ScenarioConfig) -> None:
        super().__init__(weights, kwargs, cfg)
        self.lidar_scale = float(kwargs.get("lidar_scale", 5.0))
        self.cnn = weights.conv("cnn")
        self.lidar_out = weights.mlp("lidar_out")
        self.state_embed = weights.mlp("state_embed")

    def _lidar(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return _mlp(_conv1d_relu_stack(obs["lidar"] / self.lidar_scale, self.cnn),
                    self.lidar_out)


class NumpyAStarCNN(_NumpyLidarNetwork):
    obs_keys = ("robot", "lidar", "waypoints")

    def encode(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        robot_raw = obs["robot"]
        robot, _ = _robot_frame(robot_raw, None)
        wp = _points_in_robot_frame(robot_raw, obs["waypoints"], absolute=True)
        state = np.concatenate([robot, wp.reshape(len(wp), -1) / self.lidar_scale], axis=-1)
        return np.concatenate([self._lidar(obs), _mlp(state, self.state_embed)], axis=-1)


class NumpyDRLVO(_NumpyLidarNetwork):
    obs_keys = ("robot", "lidar", "human_grid", "subgoal")

    def __init__(self, weights: _Weights, kwargs: dict[str, Any], cfg: ScenarioConfig) -> None:
        super().__init__(weights, kwargs, cfg)
        self.grid_cnn = weights.conv("grid_cnn")
        self.grid_out = weights.mlp("grid_out")

    def encode(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        robot_raw = obs["robot"]
        robot, _ = _robot_frame(robot_raw, None)
        sub = _points_in_robot_frame(robot_raw, obs["subgoal"][:, None, :], absolute=True)
        state = _mlp(np.concatenate([robot, sub[:, 0]], axis=-1), self.state_embed)
        grid = _mlp(_conv2d_relu_stack(obs["human_grid"], self.grid_cnn), self.grid_out)
        return np.concatenate([grid, self._lidar(obs), state], axis=-1)


class NumpyDSRNN(NumpyNetwork):
    """``policies.baselines.DSRNN``: the state is node | temporal edge | one edge state
    per spatial slot, sized by the scenario driven (:meth:`fit_scenario`)."""

    obs_keys = ("robot", "humans", "human_mask", "obstacle_vertices", "obstacle_vertex_mask")

    def __init__(self, weights: _Weights, kwargs: dict[str, Any], cfg: ScenarioConfig) -> None:
        super().__init__(weights, kwargs, cfg)
        self.human_to_edge = weights.linear("human_to_edge")
        self.spatial_embed = weights.mlp("spatial_embed")
        self.spatial_in, self.spatial_h = (weights.linear("spatial_gru.input"),
                                           weights.linear("spatial_gru.hidden"))
        self.temporal_embed = weights.mlp("temporal_embed")
        self.temporal_in, self.temporal_h = (weights.linear("temporal_gru.input"),
                                             weights.linear("temporal_gru.hidden"))
        self.attention_temporal = weights.linear("attention_temporal")
        self.attention_spatial = weights.linear("attention_spatial")
        self.node_embed = weights.mlp("node_embed")
        self.edges_embed = weights.mlp("edges_embed")
        self.node_in, self.node_h = (weights.linear("node_gru.input"),
                                     weights.linear("node_gru.hidden"))
        self.node_size = self.node_h[0].shape[0]
        self.edge_size = self.spatial_h[0].shape[0]
        fill = kwargs.get("pad_fill")
        self.pad_fill = None if fill is None else float(fill)
        self.temperature = kwargs.get("temperature", "sqrt")
        self.carry_padding = bool(kwargs.get("carry_padding", False))
        self.fit_scenario(cfg)

    def fit_scenario(self, scenario: ScenarioConfig | World) -> None:
        world = build_world(scenario)
        self.num_humans, self.num_obstacles = world.max_humans, world.max_obstacles
        self.num_spatial = self.num_humans + self.num_obstacles
        self.hidden_size = self.node_size + self.edge_size * (1 + self.num_spatial)

    def step(self, obs: dict[str, np.ndarray], state: np.ndarray,
             episode_start: np.ndarray | bool = False) -> PolicyStep:
        o = _float_obs(obs, self.obs_keys)
        slots = (o["humans"].shape[1], o["obstacle_vertices"].shape[1])
        if slots != (self.num_humans, self.num_obstacles):
            raise ValueError(f"the observation has {slots[0]} person and {slots[1]} obstacle "
                             f"slots, the network's states {self.num_humans} and "
                             f"{self.num_obstacles}: call fit_scenario with the scenario driven")
        robot_raw = o["robot"]
        n = robot_raw.shape[0]
        feats, humans = _robot_frame(robot_raw, o["humans"])
        corners = _points_in_robot_frame(
            robot_raw, o["obstacle_vertices"].reshape(n, self.num_obstacles * 4, 2), False)
        corners = corners.reshape(n, self.num_obstacles, 8)
        if self.pad_fill is not None:  # the authors' observation: padding is a value
            humans = np.where(o["human_mask"][..., None], humans, self.pad_fill)
            corners = np.where(o["obstacle_vertex_mask"][..., None], corners, self.pad_fill)
        spatial_in = np.concatenate([_affine(humans, self.human_to_edge), corners], axis=1)
        mask = np.concatenate([o["human_mask"], o["obstacle_vertex_mask"]], axis=1)
        keep = ~np.broadcast_to(np.asarray(episode_start, bool), (n,))
        state = np.asarray(state, np.float32) * keep[:, None]
        node, edge = self.node_size, self.edge_size
        node_h, temporal_h = state[:, :node], state[:, node:node + edge]
        spatial_h = state[:, node + edge:].reshape(n * self.num_spatial, edge)
        temporal_h = _gru_step(_affine(_mlp(feats[:, 3:5], self.temporal_embed),
                                       self.temporal_in), temporal_h, self.temporal_h)
        x_spatial = _affine(_mlp(spatial_in, self.spatial_embed), self.spatial_in)
        spatial_h = _gru_step(x_spatial.reshape(n * self.num_spatial, -1), spatial_h,
                              self.spatial_h).reshape(n, self.num_spatial, edge)
        query = _affine(temporal_h, self.attention_temporal)
        key = _affine(spatial_h, self.attention_spatial)
        scale = attention_score_scale(self.temperature, self.num_spatial, query.shape[-1])
        wts = _masked_softmax((key * query[:, None, :]).sum(-1) * scale,
                              mask if self.pad_fill is None else np.ones_like(mask))
        self.last_attention = {"rh": wts[:, :self.num_humans],
                               "obstacles": wts[:, self.num_humans:]}
        attended = (wts[..., None] * spatial_h).sum(1)
        robot_node = np.concatenate([feats, robot_raw[:, :2]], axis=-1)
        x_node = _affine(np.concatenate(
            [_mlp(robot_node, self.node_embed),
             _mlp(np.concatenate([temporal_h, attended], axis=-1), self.edges_embed)],
            axis=-1), self.node_in)
        node_h = _gru_step(x_node, node_h, self.node_h)
        logits, value = self._heads(node_h)
        if not self.carry_padding:
            spatial_h = spatial_h * mask[..., None]  # padding keeps no state
        new_state = np.concatenate([node_h, temporal_h, spatial_h.reshape(n, -1)], axis=-1)
        return PolicyStep(logits.astype(np.float32), value.astype(np.float32),
                          new_state.astype(np.float32))


class NumpyHeight(NumpyHeightPolicy):
    """The HEIGHT family (:class:`NumpyHeightPolicy`, with its critic) from a model file."""

    def __init__(self, weights: _Weights, kwargs: dict[str, Any], cfg: ScenarioConfig,
                 name: str) -> None:
        switches = {"hh_attention": True, "rh_attention": True, **HEIGHT_SWITCHES[name],
                    **{k: kwargs[k] for k in ("hh_attention", "rh_attention") if k in kwargs}}
        w = weights.w
        meta = {
            "format": EXPORT_FORMAT, **switches,
            "sum_padding": bool(kwargs.get("sum_padding", False)),
            "padding_value": PADDING_VALUE,
            "egocentric": bool(kwargs.get("egocentric", True)),
            "point_cloud_scale": float(kwargs.get("point_cloud_scale", 5.0)),
            "hh_heads": int(kwargs.get("hh_heads", 8)) if switches["hh_attention"] else 0,
            "hh_out_proj": bool(switches["hh_attention"] and "hh.out.weight" in w),
            "rh_size": int(kwargs.get("rh_size", 128)),
            "rh_value_proj": bool(kwargs.get("rh_value_proj", True)),
            "rh_temperature": str(kwargs.get("rh_temperature", "sqrt")),
            "hidden_size": int(w["gru_hidden.weight"].shape[1]),
            "conv_strides": [CONV_STRIDE] * len(weights.conv("cnn")),
            "num_rays": cfg.sensors.num_rays,
            "subgoal_lookahead": float(kwargs.get("subgoal_lookahead", 0.0)),
            "scenario": cfg.to_dict(),
        }
        super().__init__(w, meta)
        self.cfg = cfg
        self.critic = weights.mlp("critic") if weights.has("critic_out") else None
        self.critic_out = weights.linear("critic_out") if self.critic else None

    def step(self, obs: dict[str, np.ndarray], state: np.ndarray,
             episode_start: np.ndarray | bool = False) -> PolicyStep:
        out = super().step(obs, state, episode_start)
        if self.critic is None:
            return out
        value = _affine(_mlp(out.state, self.critic, "tanh"), self.critic_out)[:, 0]
        return PolicyStep(out.logits, value.astype(np.float32), out.state)


RUNTIMES = {"homogat": NumpyHomoGAT, "dsrnn": NumpyDSRNN, "astar_cnn": NumpyAStarCNN,
            "drl_vo": NumpyDRLVO}


def numpy_network(policy: str, weights: dict[str, np.ndarray], kwargs: dict[str, Any],
                  scenario: ScenarioConfig) -> NumpyNetwork | NumpyHeight:
    """The NumPy runtime of the network ``policy`` with these weights and settings."""
    w = _Weights(weights)
    if policy in HEIGHT_SWITCHES:
        return NumpyHeight(w, kwargs, scenario, policy)
    if policy not in RUNTIMES:
        raise ValueError(f"network {policy!r} has no NumPy runtime (runtimes: "
                         f"{', '.join([*HEIGHT_SWITCHES, *RUNTIMES])}); install "
                         "heightnav[train] to run it with torch")
    return RUNTIMES[policy](w, kwargs, scenario)


def load_numpy_network(path: str) -> tuple[NumpyNetwork | NumpyHeight, ScenarioConfig]:
    """The NumPy runtime of a model file (or shipped model name) and its scenario."""
    import heightnav.modelfile as modelfile

    shipped = modelfile.shipped_model(str(path))
    model = modelfile.load_model_file(shipped or path)
    scenario = ScenarioConfig.from_dict(model.scenario)
    return numpy_network(model.policy, model.weights, model.policy_kwargs, scenario), scenario
