"""The recurrent actor-critic interface every learned heightnav network implements.

A network is split in two so that training is fast:

* ``encode(obs) -> features`` is per time step and has no memory. During PPO updates it
  runs on all T x B samples of a rollout in one batch (the expensive part: attention,
  CNNs).
* a GRU core carries the memory; only its small hidden-to-hidden product runs in a
  Python loop over time. ``episode_start`` zeroes the hidden state *before* the step of
  the new episode is consumed.

Actor and critic heads are MLPs on the GRU output. Observations are dicts of tensors
with the keys and shapes of :func:`heightnav.sim.env.observation_shapes`; a network
lists the keys it reads in ``obs_keys`` and the sensor settings it needs in
``sensor_overrides``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import Tensor, nn
from torch.distributions import Categorical

from ..config import ScenarioConfig
from ..sim.actions import N_ACTIONS
from ..sim.world import World, build_world
from .gru import gru_step, masked_gru_sequence


class PolicyOutput(NamedTuple):
    logits: Tensor
    """(..., 9) unnormalized action log-probabilities."""
    value: Tensor
    """(...) state value."""
    state: Tensor
    """(B, hidden) recurrent state after the step (or the sequence)."""


def init_linear(layer: nn.Module, gain: float = math.sqrt(2.0)) -> nn.Module:
    """Orthogonal weights and zero bias, as in common PPO practice."""
    if isinstance(layer, (nn.Linear, nn.Conv1d, nn.Conv2d)):
        nn.init.orthogonal_(layer.weight, gain)
        if layer.bias is not None:
            nn.init.zeros_(layer.bias)
    return layer


def mlp(sizes: list[int], activation: type[nn.Module] = nn.ReLU,
        last_activation: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(init_linear(nn.Linear(sizes[i], sizes[i + 1])))
        if i < len(sizes) - 2 or last_activation:
            layers.append(activation())
    return nn.Sequential(*layers)


def masked_softmax(scores: Tensor, mask: Tensor) -> Tensor:
    """Softmax over the last axis restricted to ``mask``; rows with nothing visible get
    all-zero weights (not NaN, not uniform over padding).

    Masked entries get exactly zero weight (exp underflows), so padded values can never
    reach the output, whatever they hold (as long as they are finite).
    """
    filled = scores.masked_fill(~mask, -1e9)
    if filled.device.type == "cpu" and filled.dim() > 1:
        # On CPU a softmax along a short last axis (the ~11 humans) runs one row at a
        # time; along the leading axis of a contiguous copy it vectorizes across all
        # rows: 3.6x faster forward + backward at PPO minibatch sizes. Same function.
        # (No branch on the batch size: the ONNX export keeps the batch dynamic.)
        keys_first = filled.movedim(-1, 0).contiguous()
        weights = torch.softmax(keys_first, dim=0).movedim(0, -1)
    else:
        weights = torch.softmax(filled, dim=-1)
    return weights * mask.to(scores.dtype)


def robot_human_attention(key: Tensor, nodes: Tensor, query: nn.Linear,
                          value: nn.Linear | None, mask: Tensor,
                          scale: float | None = None) -> tuple[Tensor, Tensor]:
    """One-head attention of the robot over a masked set of nodes (HEIGHT's RH edge).

    key (N, d) from the robot, nodes (N, M, D), mask (N, M). The weights are
    softmax_i((query(node_i) . key) * scale) over the visible nodes (``scale`` default
    1 / sqrt(d)) and the result is sum_i w_i value(node_i) (``value`` None: the nodes
    themselves, as the authors' RH attention has it). Computed without projecting every
    node: the score of node i is node_i . (W_q^T key) + b_q . key, and the value of the
    weighted mean is W_v (sum_i w_i node_i) + b_v sum_i w_i (sum_i w_i is 1, or 0 with
    nothing visible).
    Same function as projecting each node, 4x cheaper forward + backward.
    Returns the pooled value (N, d) and the weights (N, M).
    """
    if scale is None:
        scale = 1.0 / math.sqrt(query.out_features)
    key_through_query = key @ query.weight.to(key.dtype)  # (N, D)
    # broadcast products, not bmm: a bmm of N tiny matrices is 2.5x slower on CPU
    scores = (nodes * key_through_query[:, None, :]).sum(-1)
    if query.bias is not None:
        scores = scores + (key @ query.bias.to(key.dtype))[:, None]
    weights = masked_softmax(scores * scale, mask)
    pooled = (weights[..., None] * nodes).sum(1)  # (N, D)
    if value is None:
        return pooled, weights
    out = pooled @ value.weight.to(pooled.dtype).t()
    if value.bias is not None:
        out = out + value.bias.to(out.dtype) * weights.sum(-1, keepdim=True)
    return out, weights


class MaskedMultiHeadAttention(nn.Module):
    """Multi-head scaled dot-product attention with a key padding mask.

    Scores are divided by sqrt(head size) only: nothing depends on the padded set size.
    ``forward`` returns the attended values and the head-averaged weights.
    """

    def __init__(self, query_dim: int, key_dim: int, dim: int, heads: int,
                 out_proj: bool = True, pre_proj: bool = False) -> None:
        """``out_proj=False`` drops the output projection: when a Linear follows the
        attention anyway, the two compose to one linear map (the projection is redundant).
        ``pre_proj=True`` puts a Linear of its own before each of the query, key and value
        projections, as the authors' code does before ``nn.MultiheadAttention`` (two
        Linears in a row: the same function class, more parameters)."""
        super().__init__()
        if dim % heads:
            raise ValueError(f"attention dim={dim} not divisible by heads={heads}")
        self.heads = heads
        self.dim = dim
        self.pre = nn.ModuleList(
            [init_linear(nn.Linear(d, d), 1.0) for d in (query_dim, key_dim, key_dim)]
        ) if pre_proj else None
        self.q = init_linear(nn.Linear(query_dim, dim), 1.0)
        self.k = init_linear(nn.Linear(key_dim, dim), 1.0)
        self.v = init_linear(nn.Linear(key_dim, dim), 1.0)
        self.out = init_linear(nn.Linear(dim, dim), 1.0) if out_proj else nn.Identity()

    def forward(self, query: Tensor, key: Tensor, key_mask: Tensor) -> tuple[Tensor, Tensor]:
        # query (N, Lq, Dq), key (N, Lk, Dk), key_mask (N, Lk) bool
        n, lq, _ = query.shape
        lk = key.shape[1]
        h, dh = self.heads, self.dim // self.heads
        q_in, k_in, v_in = ((p(x) for p, x in zip(self.pre, (query, key, key), strict=True))
                            if self.pre is not None else (query, key, key))
        q = self.q(q_in).view(n, lq, h, dh).transpose(1, 2)
        k = self.k(k_in).view(n, lk, h, dh).transpose(1, 2)
        v = self.v(v_in).view(n, lk, h, dh).transpose(1, 2)
        scores = q @ k.transpose(-1, -2) / math.sqrt(dh)
        weights = masked_softmax(scores, key_mask[:, None, None, :])
        out = (weights @ v).transpose(1, 2).reshape(n, lq, self.dim)
        return self.out(out), weights.mean(dim=1)


def robot_frame(robot: Tensor, humans: Tensor | None) -> tuple[Tensor, Tensor | None]:
    """Egocentric features: rotate the goal offset and the humans into the robot frame.

    robot (N, 7) = [px, py, gx, gy, theta, v, w] ->
    (N, 7) = [goal_x, goal_y, goal_dist, v, w, cos theta, sin theta] with the goal in the
    robot frame (x forward, y left); humans (N, M, 4) world-frame relative position and
    velocity -> the same quantities in the robot frame.
    """
    px, py, gx, gy, theta, v, w = robot.unbind(-1)
    c, s = torch.cos(theta), torch.sin(theta)
    dx, dy = gx - px, gy - py
    goal_x = c * dx + s * dy
    goal_y = -s * dx + c * dy
    dist = torch.sqrt(dx * dx + dy * dy)
    feats = torch.stack([goal_x, goal_y, dist, v, w, c, s], dim=-1)
    if humans is None:
        return feats, None
    c2, s2 = c[:, None], s[:, None]
    hx, hy, hvx, hvy = humans.unbind(-1)
    rel = torch.stack([c2 * hx + s2 * hy, -s2 * hx + c2 * hy,
                       c2 * hvx + s2 * hvy, -s2 * hvx + c2 * hvy], dim=-1)
    return feats, rel


def conv1d_stack(num_rays: int, channels: tuple[int, ...] = (16, 32, 32, 32),
                 kernels: tuple[int, ...] = (10, 5, 5, 5), strides: tuple[int, ...] = (2, 2, 2, 2),
                 in_channels: int = 1) -> tuple[nn.Sequential, int]:
    """The reference point-cloud CNN; returns it and its flattened output size."""
    layers: list[nn.Module] = []
    length, c_in = num_rays, in_channels
    for c_out, k, s in zip(channels, kernels, strides, strict=True):
        if length < k:
            raise ValueError(f"num_rays={num_rays} too small for the point-cloud CNN")
        layers += [init_linear(nn.Conv1d(c_in, c_out, k, s)), nn.ReLU()]
        length = (length - k) // s + 1
        c_in = c_out
    layers.append(nn.Flatten())
    return nn.Sequential(*layers), c_in * length


class RecurrentActorCritic(nn.Module):
    """Base class: subclasses define ``encode`` and set ``feature_size`` before calling
    :meth:`_build_core`."""

    obs_keys: tuple[str, ...] = ()
    sensor_overrides: dict[str, Any] = {}

    def __init__(self, scenario: str | ScenarioConfig | World = "train", hidden_size: int = 128,
                 head_sizes: tuple[int, ...] = (256, 256)) -> None:
        super().__init__()
        self.world = build_world(scenario)
        """The scenario the network is sized for (rays, padded slots)."""
        self.cfg = self.world.cfg
        self.hidden_size = int(hidden_size)
        self.head_sizes = tuple(int(h) for h in head_sizes)
        self.last_attention: dict[str, Tensor] = {}

    def _keep_attention(self, weights: dict[str, Tensor]) -> None:
        """Keep the last step's attention weights for the renderer. Not while a graph is
        exported: they are no part of the exported step, and an exporter warns about
        tensors assigned to a module during its trace."""
        if not torch.compiler.is_exporting():
            self.last_attention = weights

    def _build_core(self, feature_size: int) -> None:
        hs = self.hidden_size
        # GRU written out so the input projection runs once for all T x B samples
        self.gru_input = nn.Linear(feature_size, 3 * hs)
        self.gru_hidden = nn.Linear(hs, 3 * hs)
        for lin in (self.gru_input, self.gru_hidden):
            for i in range(3):
                nn.init.orthogonal_(lin.weight.data[i * hs:(i + 1) * hs])
            nn.init.zeros_(lin.bias)
        self._build_heads(hs)

    def _build_heads(self, input_size: int) -> None:
        """The actor (9 logits) and critic MLPs over the recurrent output."""
        self.actor = mlp([input_size, *self.head_sizes], nn.Tanh)
        self.actor_out = init_linear(nn.Linear(self.head_sizes[-1], N_ACTIONS), 0.01)
        self.critic = mlp([input_size, *self.head_sizes], nn.Tanh)
        self.critic_out = init_linear(nn.Linear(self.head_sizes[-1], 1), 1.0)

    # -- to be defined by subclasses ---------------------------------------------------
    def encode(self, obs: dict[str, Tensor]) -> Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- shared machinery --------------------------------------------------------------
    def initial_state(self, batch: int, device: torch.device | str | None = None) -> Tensor:
        return torch.zeros(batch, self.hidden_size, device=device)

    def _gru_step(self, x_proj: Tensor, h: Tensor) -> Tensor:
        return gru_step(x_proj, self.gru_hidden(h), h)

    def _heads(self, out: Tensor) -> tuple[Tensor, Tensor]:
        logits = self.actor_out(self.actor(out))
        value = self.critic_out(self.critic(out)).squeeze(-1)
        return logits, value

    def forward(self, obs: dict[str, Tensor], state: Tensor, episode_start: Tensor) -> PolicyOutput:
        """One step for B envs: obs (B, ...), state (B, H), episode_start (B,) bool."""
        x = self.gru_input(self.encode(obs))
        keep = (~episode_start.bool()).to(x.dtype)[:, None]
        h = self._gru_step(x, state.to(x.dtype) * keep)
        logits, value = self._heads(h)
        return PolicyOutput(logits, value, h)

    def forward_sequence(self, obs: dict[str, Tensor], state: Tensor,
                         episode_starts: Tensor) -> PolicyOutput:
        """T steps for B envs: obs (T, B, ...), state (B, H) before step 0,
        episode_starts (T, B). Returns logits (T, B, 9), values (T, B), final state."""
        t_len, batch = episode_starts.shape
        flat = {k: v.reshape(t_len * batch, *v.shape[2:]) for k, v in obs.items()}
        x = self.gru_input(self.encode(flat)).view(t_len, batch, -1)
        keep = (~episode_starts.bool()).float()[..., None]
        # the recurrence as one autograd node (policies/gru.py): the same steps as
        # _gru_step, 1.5-2x cheaper forward + backward at PPO minibatch sizes
        out = masked_gru_sequence(x, state, keep, self.gru_hidden.weight,
                                  self.gru_hidden.bias).to(x.dtype)
        logits, value = self._heads(out)
        return PolicyOutput(logits, value, out[-1])

    @torch.no_grad()
    def act(self, obs: dict[str, Tensor], state: Tensor, episode_start: Tensor,
            deterministic: bool = False) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Actions (B,), their log-probabilities, values and the new state."""
        out = self.forward(obs, state, episode_start)
        logits = out.logits.float()
        dist = Categorical(logits=logits)
        actions = logits.argmax(-1) if deterministic else dist.sample()
        return actions, dist.log_prob(actions), out.value.float(), out.state

    @property
    def param_dtype(self) -> torch.dtype:
        """Dtype of the weights (float32, or bfloat16 after ``.to(torch.bfloat16)``)."""
        return self.actor_out.weight.dtype

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())


def obs_to_tensors(obs: dict[str, np.ndarray], keys: tuple[str, ...],
                   device: torch.device | str | None = None) -> dict[str, Tensor]:
    """The network's observation keys as tensors (no copy on CPU)."""
    missing = [k for k in keys if k not in obs]
    if missing:
        raise KeyError(f"observation lacks {missing}: enable the matching sensors "
                       "(see the policy's sensor_overrides)")
    return {k: torch.as_tensor(obs[k], device=device) for k in keys}
