"""Policy export: a trained HEIGHT network as a NumPy-only runtime.

On a robot the policy runs one step at a time (batch 1) at 10 Hz; eager PyTorch spends
most of such a step in per-operator overhead (~2 ms). :class:`NumpyHeightPolicy` runs
the same arithmetic (actor side only, critic dropped) with pre-transposed, fused
weights in ~25 NumPy calls, and needs no torch at run time. ``export_height`` writes
a ``.npz`` (weights + a JSON header) that ``NumpyHeightPolicy.load`` reads; the tests
check parity with the torch network.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .catalog import attention_score_scale
from .runtime import PolicyStep

EXPORT_FORMAT = "heightnav-numpy-policy-v1"


def height_arrays(net: Any, scenario: dict[str, Any] | None = None
                  ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(actor weights, header) of a :class:`~heightnav.policies.height.HeightNet`: what
    the .npz holds and :class:`NumpyHeightPolicy` runs."""
    from .catalog import PADDING_VALUE
    from .height import HeightNet

    if not isinstance(net, HeightNet):
        raise ValueError(f"the NumPy runtime runs HEIGHT networks and their ablations, "
                         f"not {type(net).__name__}: export it with --format onnx or pt2")
    sd = {k: v.detach().float().numpy().copy() for k, v in net.state_dict().items()}
    meta = {
        "format": EXPORT_FORMAT,
        "hh_attention": net.hh_attention, "rh_attention": net.rh_attention,
        "sum_padding": net.sum_padding, "padding_value": PADDING_VALUE,
        "egocentric": net.egocentric, "point_cloud_scale": net.point_cloud_scale,
        "hh_heads": net.hh.heads if net.hh_attention else 0,
        "hh_out_proj": bool(net.hh_attention and "hh.out.weight" in sd),
        "rh_size": net.rh_size, "hidden_size": net.hidden_size,
        "rh_value_proj": bool(net.rh_attention and net.rh_value is not None),
        "rh_temperature": net.rh_temperature,
        "conv_strides": [m.stride[0] for m in net.cnn if hasattr(m, "stride")],
        "num_rays": net.cfg.sensors.num_rays,
        "subgoal_lookahead": net.subgoal_lookahead,
        "scenario": scenario if scenario is not None else net.cfg.to_dict(),
    }
    return {k: v for k, v in sd.items() if not k.startswith("critic")}, meta


def export_height(net: Any, path: str | Path, scenario: dict[str, Any] | None = None) -> Path:
    """Write a :class:`~heightnav.policies.height.HeightNet` to ``path`` (.npz)."""
    weights, meta = height_arrays(net, scenario)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, __meta__=np.frombuffer(json.dumps(meta).encode(), np.uint8), **weights)
    return path


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


def _lin(x: np.ndarray, layer: tuple[np.ndarray, np.ndarray], act: int) -> np.ndarray:
    """act(x @ W + b) over the last axis; act 0 none, 1 relu, 2 tanh. Small inputs go
    through the compiled loop (no BLAS call overhead), large ones through BLAS."""
    weight, bias = layer
    lead = x.shape[:-1]
    x2 = np.ascontiguousarray(x.reshape(-1, x.shape[-1]), dtype=np.float32)
    if x2.shape[0] <= 16:
        y = _dense(x2, weight, bias, act)
    else:
        y = x2 @ weight + bias
        if act == 1:
            _relu(y)
        elif act == 2:
            np.tanh(y, out=y)
    return y.reshape(*lead, weight.shape[1])


class NumpyHeightPolicy:
    """Greedy HEIGHT actor in NumPy: ``step(obs, state, start) -> PolicyStep`` (value None).

    ``obs`` holds the simulator's keys for a batch (``robot`` (B, 7), ``point_cloud``
    (B, R), ``humans`` (B, M, 4), ``human_mask`` (B, M)).
    """

    def __init__(self, weights: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        if meta.get("format") != EXPORT_FORMAT:
            raise ValueError(f"not a heightnav NumPy policy (format {meta.get('format')!r})")
        self.meta = meta
        w = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in weights.items()}
        self.hidden_size = int(meta["hidden_size"])
        self.subgoal_lookahead = float(meta.get("subgoal_lookahead", 0.0))
        self.obs_keys = ("robot", "point_cloud", "humans", "human_mask") + (
            ("subgoal",) if self.subgoal_lookahead > 0 else ())

        def lin(name: str) -> tuple[np.ndarray, np.ndarray]:
            return np.ascontiguousarray(w[f"{name}.weight"].T), w[f"{name}.bias"]

        self.robot_embed, self.robot_out = lin("robot_embed.0"), lin("robot_out.0")
        self.human_embed, self.human_out = lin("human_embed.0"), lin("human_out.0")
        if meta["hh_attention"]:
            qkv = [lin(f"hh.{n}") for n in "qkv"]
            if "hh.pre.0.weight" in w:  # the authors' Linear before each: one map composed
                qkv = [(pw @ qw, pb @ qw + qb) for (pw, pb), (qw, qb) in
                       zip((lin(f"hh.pre.{i}") for i in range(3)), qkv, strict=True)]
            self.hh_qkv = (np.ascontiguousarray(np.concatenate([q[0] for q in qkv], axis=1)),
                           np.concatenate([q[1] for q in qkv]))
            self.hh_out = lin("hh.out") if meta["hh_out_proj"] else None
        if meta["rh_attention"]:
            self.rh_key, self.rh_query = lin("rh_key"), lin("rh_query")
            self.rh_value = lin("rh_value") if meta.get("rh_value_proj", True) else None
        self.rh_out = lin("rh_out.0")
        self.convs = []
        for i, stride in zip(range(0, 8, 2), meta["conv_strides"], strict=True):
            k = w[f"cnn.{i}.weight"]  # (C_out, C_in, K)
            self.convs.append((np.ascontiguousarray(k.reshape(k.shape[0], -1).T),
                               w[f"cnn.{i}.bias"], k.shape[2], stride))
        self.obstacle_out = [lin(f"obstacle_out.{i}") for i in sorted(
            int(k.split(".")[1]) for k in w if k.startswith("obstacle_out.")
            and k.endswith(".weight"))]
        self.gru_input, self.gru_hidden = lin("gru_input"), lin("gru_hidden")
        actor_layers = sorted(int(k.split(".")[1]) for k in w if k.startswith("actor.")
                              and k.endswith(".weight"))
        self.actor = [lin(f"actor.{i}") for i in actor_layers]
        self.actor_out = lin("actor_out")

    # -------------------------------------------------------------- io
    @classmethod
    def from_network(cls, net: Any) -> NumpyHeightPolicy:
        """The runtime of a HEIGHT network in memory (no file; the same arrays as the
        .npz would hold)."""
        weights, meta = height_arrays(net)
        # through the header's JSON, as a loaded file's header is
        return cls(weights, json.loads(json.dumps(meta)))

    @classmethod
    def load(cls, path: str | Path) -> NumpyHeightPolicy:
        try:
            data = np.load(path, allow_pickle=False)
            meta = json.loads(bytes(data["__meta__"]).decode())
        except (OSError, ValueError, KeyError) as err:
            raise ValueError(f"{path}: not a heightnav NumPy policy ({err})") from None
        return cls({k: data[k] for k in data.files if k != "__meta__"}, meta)

    def initial_state(self, batch: int = 1) -> np.ndarray:
        return np.zeros((batch, self.hidden_size), np.float32)

    # -------------------------------------------------------------- forward
    def _features(self, robot: np.ndarray, humans: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.meta["egocentric"]:
            return robot.astype(np.float32), humans.astype(np.float32)
        return _ego_features(robot, humans)

    def _cnn(self, pc: np.ndarray) -> np.ndarray:
        if pc.shape[0] == 1:  # compiled loops: no im2col copies
            x = np.ascontiguousarray(pc.reshape(-1, 1), dtype=np.float32)
            for weight, bias, k, stride in self.convs:
                x = _conv_relu(x, weight, bias, k, stride)
            return np.ascontiguousarray(x.T).reshape(1, -1)  # torch flattens (C, L)
        x = pc[:, None, :]  # (B, C, L)
        for weight, bias, k, stride in self.convs:
            b, c, length = x.shape
            l_out = (length - k) // stride + 1
            idx = np.arange(l_out)[:, None] * stride + np.arange(k)[None, :]
            cols = x[:, :, idx].transpose(0, 2, 1, 3).reshape(b, l_out, c * k)
            x = _relu(cols @ weight + bias).transpose(0, 2, 1)
        return x.reshape(x.shape[0], -1)

    def step(self, obs: dict[str, np.ndarray], state: np.ndarray,
             episode_start: np.ndarray | bool = False) -> PolicyStep:
        """PolicyStep(logits, None, new state): the actor only (no critic weights)."""
        m = self.meta
        mask = np.asarray(obs["human_mask"], bool)
        robot = np.asarray(obs["robot"], np.float64)
        if self.subgoal_lookahead > 0:  # steer by the A* sub-goal (see HeightNet)
            robot = robot.copy()
            robot[:, 2:4] = obs["subgoal"]
        robot, humans = self._features(robot, np.asarray(obs["humans"], np.float64))
        if m.get("sum_padding"):  # the authors' dummy person in the empty slots
            humans = np.where(mask[..., None], humans, m["padding_value"])
        robot_emb = _lin(robot, self.robot_embed, 1)
        v_r = _lin(robot_emb, self.robot_out, 1)
        h = _lin(humans, self.human_embed, 1)
        self.last_attention: dict[str, np.ndarray] = {}
        neg = np.where(mask, 0.0, -1e9).astype(np.float32)
        if m["hh_attention"] and h.shape[0] == 1:
            out, w_hh = _mha_rows(h[0], self.hh_qkv[0], self.hh_qkv[1], m["hh_heads"], mask[0])
            self.last_attention["hh"] = w_hh[None]
            h = out[None]
            if self.hh_out is not None:
                h = _lin(h, self.hh_out, 0)
        elif m["hh_attention"]:
            b, n, d = h.shape
            heads = m["hh_heads"]
            dh = d // heads
            qkv = _lin(h, self.hh_qkv, 0).reshape(b, n, 3, heads, dh)
            q, k, v = (qkv[:, :, i].transpose(0, 2, 1, 3) for i in range(3))
            scores = q @ k.transpose(0, 1, 3, 2) / math.sqrt(dh) + neg[:, None, None, :]
            scores -= scores.max(-1, keepdims=True)
            wts = np.exp(scores)
            wts *= mask[:, None, None, :] / wts.sum(-1, keepdims=True)
            self.last_attention["hh"] = wts.mean(1)
            h = (wts @ v).transpose(0, 2, 1, 3).reshape(b, n, d)
            if self.hh_out is not None:
                h = _lin(h, self.hh_out, 0)
        h = _lin(h, self.human_out, 1)
        if m["rh_attention"]:
            key = _lin(robot_emb, self.rh_key, 0)
            q = _lin(h, self.rh_query, 0)
            scale = attention_score_scale(m.get("rh_temperature", "sqrt"), h.shape[1],
                                          m["rh_size"])
            scores = np.einsum("bnd,bd->bn", q, key) * scale + neg
            scores -= scores.max(-1, keepdims=True)
            wts = np.exp(scores)
            wts *= mask / wts.sum(-1, keepdims=True)
            self.last_attention["rh"] = wts
            v_h = np.einsum("bn,bnd->bd", wts, h if self.rh_value is None
                            else _lin(h, self.rh_value, 0))
        elif m.get("sum_padding"):
            v_h = h.sum(1)
        else:
            v_h = (h * mask[..., None]).sum(1)  # policies.height.masked_sum
        v_rh = _lin(v_h, self.rh_out, 1)
        pc = np.asarray(obs["point_cloud"], np.float32) / m["point_cloud_scale"]
        v_o = self._cnn(pc)
        for layer in self.obstacle_out:
            v_o = _lin(v_o, layer, 1)
        x = np.concatenate([v_rh, v_r, v_o], axis=1)
        # GRU step (gates r, z, n as in torch)
        keep = ~np.broadcast_to(np.asarray(episode_start, bool), (x.shape[0],))
        hid = state.astype(np.float32) * keep[:, None]
        gx = _lin(x, self.gru_input, 0)
        gh = _lin(hid, self.gru_hidden, 0)
        hs = self.hidden_size
        r = 1.0 / (1.0 + np.exp(-(gx[:, :hs] + gh[:, :hs])))
        z = 1.0 / (1.0 + np.exp(-(gx[:, hs:2 * hs] + gh[:, hs:2 * hs])))
        n = np.tanh(gx[:, 2 * hs:] + r * gh[:, 2 * hs:])
        new_state = (1.0 - z) * n + z * hid
        a = new_state
        for weight, bias in self.actor:
            a = _lin(a, (weight, bias), 2)
        logits = _lin(a, self.actor_out, 0)
        return PolicyStep(logits, None, new_state)

    def act(self, obs: dict[str, np.ndarray], state: np.ndarray,
            episode_start: np.ndarray | bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Greedy actions (B,) and the new state."""
        out = self.step(obs, state, episode_start)
        return out.logits.argmax(-1), out.state


# ------------------------------------------------------------------ compiled batch-1 path
# The NumPy version above pays ~100 array calls of overhead per step (~0.6 ms). The
# same arithmetic as plain loops compiled by numba runs a batch-1 step in a fraction.

from numba import njit  # noqa: E402


@njit(cache=True, fastmath=False)
def _dense(x, w, b, act):
    """y = act(x @ w + b) for x (N, I), w (I, O); act 0 none, 1 relu, 2 tanh."""
    n, i_dim = x.shape
    o_dim = w.shape[1]
    y = np.empty((n, o_dim), np.float32)
    for r in range(n):
        for o in range(o_dim):
            y[r, o] = b[o]
        for i in range(i_dim):
            xi = x[r, i]
            if xi != 0.0:
                for o in range(o_dim):
                    y[r, o] += xi * w[i, o]
        if act == 1:
            for o in range(o_dim):
                if y[r, o] < 0.0:
                    y[r, o] = 0.0
        elif act == 2:
            for o in range(o_dim):
                y[r, o] = np.tanh(y[r, o])
    return y


@njit(cache=True)
def _conv_relu(x, w, b, k, stride):
    """x (L, C) -> relu(conv1d) (L_out, O); w (C*K, O) with row c*K + j. Channels last,
    so the innermost loop runs over contiguous output channels."""
    length, c = x.shape
    o_dim = w.shape[1]
    l_out = (length - k) // stride + 1
    y = np.empty((l_out, o_dim), np.float32)
    for t in range(l_out):
        for o in range(o_dim):
            y[t, o] = b[o]
        for ci in range(c):
            for j in range(k):
                xv = x[t * stride + j, ci]
                row = ci * k + j
                for o in range(o_dim):
                    y[t, o] += xv * w[row, o]
        for o in range(o_dim):
            if y[t, o] < 0.0:
                y[t, o] = 0.0
    return y


@njit(cache=True)
def _masked_softmax_rows(scores, mask):
    n, m = scores.shape
    out = np.zeros((n, m), np.float32)
    for r in range(n):
        best = -1e30
        for j in range(m):
            if mask[j] and scores[r, j] > best:
                best = scores[r, j]
        if best == -1e30:
            continue
        total = 0.0
        for j in range(m):
            if mask[j]:
                e = np.exp(scores[r, j] - best)
                out[r, j] = e
                total += e
        for j in range(m):
            out[r, j] /= total
    return out


@njit(cache=True)
def _mha_rows(h, wqkv, bqkv, heads, mask):
    """HH self-attention of one sample: h (M, D) -> (M, D), weights (M, M) head-mean."""
    m, d = h.shape
    qkv = _dense(h, wqkv, bqkv, 0)
    dh = d // heads
    out = np.zeros((m, d), np.float32)
    mean_w = np.zeros((m, m), np.float32)
    scale = 1.0 / np.sqrt(dh)
    scores = np.empty((m, m), np.float32)
    for hd in range(heads):
        q0, k0, v0 = hd * dh, d + hd * dh, 2 * d + hd * dh
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for c in range(dh):
                    acc += qkv[i, q0 + c] * qkv[j, k0 + c]
                scores[i, j] = acc * scale
        w = _masked_softmax_rows(scores, mask)
        for i in range(m):
            for j in range(m):
                wij = w[i, j]
                mean_w[i, j] += wij / heads
                if wij != 0.0:
                    for c in range(dh):
                        out[i, q0 + c] += wij * qkv[j, v0 + c]
    return out, mean_w


@njit(cache=True)
def _ego_features(robot, humans):
    """Egocentric robot features and humans for a batch (same as policies.base.robot_frame)."""
    b, m = humans.shape[0], humans.shape[1]
    feats = np.empty((b, 7), np.float32)
    rel = np.empty((b, m, 4), np.float32)
    for i in range(b):
        px, py, gx, gy, th, v, w = robot[i, 0], robot[i, 1], robot[i, 2], robot[i, 3], \
            robot[i, 4], robot[i, 5], robot[i, 6]
        c, s = np.cos(th), np.sin(th)
        dx, dy = gx - px, gy - py
        feats[i, 0] = c * dx + s * dy
        feats[i, 1] = -s * dx + c * dy
        feats[i, 2] = np.sqrt(dx * dx + dy * dy)
        feats[i, 3] = v
        feats[i, 4] = w
        feats[i, 5] = c
        feats[i, 6] = s
        for j in range(m):
            hx, hy, hvx, hvy = humans[i, j, 0], humans[i, j, 1], humans[i, j, 2], humans[i, j, 3]
            rel[i, j, 0] = c * hx + s * hy
            rel[i, j, 1] = -s * hx + c * hy
            rel[i, j, 2] = c * hvx + s * hvy
            rel[i, j, 3] = -s * hvx + c * hvy
    return feats, rel
