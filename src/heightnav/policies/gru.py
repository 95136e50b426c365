"""The recurrent core's GRU over a rollout sequence, with episode resets, as one autograd
node.

Every network's core is a GRU whose state is zeroed where an episode starts (``keep`` =
0), so PyTorch's fused ``nn.GRU`` cannot run it. Written as plain tensor ops, each of the
T steps adds a dozen small autograd nodes on (B, H) tensors; at PPO minibatch sizes
(T = 16, B = 32..64, H = 128) their bookkeeping costs more than their arithmetic. This
function runs the same recurrence forward and its back-propagation through time by hand:
one matrix product and a few element-wise ops per step, and the weight gradients as one
product over all T x B rows at the end. The math is the step of
:meth:`RecurrentActorCritic._gru_step` (gate order r, z, n as ``torch.nn.GRU``):

    h_in = h_prev * keep_t
    r = sigmoid(x_r + W_hr h_in + b_hr),  z = sigmoid(x_z + W_hz h_in + b_hz)
    n = tanh(x_n + r * (W_hn h_in + b_hn)),  h = (1 - z) * n + z * h_in

It always computes in float32 (autocast is switched off inside), so bf16 autocast of the
rest of the network never rounds the recurrent state.
"""

from __future__ import annotations

import torch
from torch import Tensor


class MaskedGRUSequence(torch.autograd.Function):
    """``apply(x_proj (T, B, 3H), h0 (B, H), keep (T, B, 1), weight (3H, H), bias (3H,))``
    -> the states after each step (T, B, H), float32."""

    @staticmethod
    def forward(ctx, x_proj: Tensor, h0: Tensor, keep: Tensor, weight: Tensor,
                bias: Tensor) -> Tensor:
        ctx.dtypes = (x_proj.dtype, h0.dtype, bias.dtype)
        with torch.autocast(x_proj.device.type, enabled=False):
            x_proj, h, keep = x_proj.float(), h0.float(), keep.float()
            t_len, batch, three_h = x_proj.shape
            hidden = three_h // 3
            weight_t, bias = weight.float().t(), bias.float()
            outs = x_proj.new_empty(t_len, batch, hidden)
            # what the backward needs, written in place step by step (no copies)
            h_in_all = torch.empty_like(outs)
            gh_all = torch.empty_like(x_proj)  # W_h h_in + b_h
            rz_all = x_proj.new_empty(t_len, batch, 2 * hidden)
            n_all = torch.empty_like(outs)
            for t in range(t_len):
                h_in = torch.mul(h, keep[t], out=h_in_all[t])
                gh = torch.addmm(bias, h_in, weight_t, out=gh_all[t])
                rz = torch.add(x_proj[t, :, :2 * hidden], gh[:, :2 * hidden], out=rz_all[t])
                rz.sigmoid_()
                n = torch.addcmul(x_proj[t, :, 2 * hidden:], rz[:, :hidden], gh[:, 2 * hidden:],
                                  out=n_all[t])
                n.tanh_()
                h = torch.lerp(n, h_in, rz[:, hidden:], out=outs[t])  # (1-z) n + z h_in
        ctx.save_for_backward(h_in_all, gh_all, rz_all, n_all, keep, weight)
        return outs

    @staticmethod
    def backward(ctx, grad_outs: Tensor):
        h_in_all, gh_all, rz_all, n_all, keep, weight = ctx.saved_tensors
        with torch.autocast(grad_outs.device.type, enabled=False):
            grad_outs = grad_outs.float()
            t_len, batch, hidden = grad_outs.shape
            w_rz, w_n = weight.float()[:2 * hidden], weight.float()[2 * hidden:]
            # gradients of the pre-activations: x_proj's, and W_h h_in + b_h's (they
            # differ only in the n gate, where the hidden part is multiplied by r)
            grad_x = grad_outs.new_empty(t_len, batch, 3 * hidden)
            grad_hn = torch.empty_like(grad_outs)
            dh = torch.zeros_like(grad_outs[0])
            for t in range(t_len - 1, -1, -1):
                dh = dh + grad_outs[t]
                rz, n, h_in = rz_all[t], n_all[t], h_in_all[t]
                r, z = rz[:, :hidden], rz[:, hidden:]
                gx = grad_x[t]
                d_pre_n = torch.mul(dh * (1.0 - z), 1.0 - n * n, out=gx[:, 2 * hidden:])
                torch.mul(d_pre_n * gh_all[t, :, 2 * hidden:], r * (1.0 - r),
                          out=gx[:, :hidden])
                torch.mul(dh * (h_in - n), z * (1.0 - z), out=gx[:, hidden:2 * hidden])
                d_hn = torch.mul(d_pre_n, r, out=grad_hn[t])
                dh_in = torch.addmm(dh * z, gx[:, :2 * hidden], w_rz)
                dh_in.addmm_(d_hn, w_n)
                dh = dh_in * keep[t]
            h_in_flat = h_in_all.view(-1, hidden)
            grad_rz = grad_x.view(-1, 3 * hidden)[:, :2 * hidden]
            grad_hn_flat = grad_hn.view(-1, hidden)
            grad_weight = torch.cat([grad_rz.t() @ h_in_flat, grad_hn_flat.t() @ h_in_flat])
            grad_bias = torch.cat([grad_rz.sum(0), grad_hn_flat.sum(0)])
        x_dtype, h_dtype, b_dtype = ctx.dtypes
        return (grad_x.to(x_dtype), dh.to(h_dtype), None, grad_weight.to(weight.dtype),
                grad_bias.to(b_dtype))


def gru_step(x_proj: Tensor, gh: Tensor, h: Tensor) -> Tensor:
    """One GRU step from the projected input (N, 3H), the projected state W_h h + b_h
    (N, 3H) and the state (N, H); gate order r, z, n."""
    xr, xz, xn = x_proj.chunk(3, dim=-1)
    hr, hz, hn = gh.chunk(3, dim=-1)
    r = torch.sigmoid(xr + hr)
    z = torch.sigmoid(xz + hz)
    n = torch.tanh(xn + r * hn)
    return (1.0 - z) * n + z * h


def masked_gru_sequence(x_proj: Tensor, h0: Tensor, keep: Tensor, weight: Tensor,
                        bias: Tensor) -> Tensor:
    """The GRU states after each of T steps (T, B, H); see the module docstring."""
    return MaskedGRUSequence.apply(x_proj, h0, keep, weight, bias)


class MaskedGRU(torch.nn.Module):
    """A GRU as the networks' cores write it (gate order r, z, n; orthogonal weights per
    gate, zero biases), for networks with more than one recurrence (``dsrnn``):
    ``project`` the inputs once for all rows, then ``step`` one step or run a
    ``sequence`` with :func:`masked_gru_sequence`."""

    def __init__(self, input_size: int, hidden_size: int) -> None:
        super().__init__()
        self.hidden_size = int(hidden_size)
        self.input = torch.nn.Linear(input_size, 3 * hidden_size)
        self.hidden = torch.nn.Linear(hidden_size, 3 * hidden_size)
        for lin in (self.input, self.hidden):
            for i in range(3):
                torch.nn.init.orthogonal_(lin.weight.data[i * hidden_size:(i + 1) * hidden_size])
            torch.nn.init.zeros_(lin.bias)

    def project(self, x: Tensor) -> Tensor:
        return self.input(x)

    def step(self, x_proj: Tensor, h: Tensor) -> Tensor:
        """One step from the projected input (N, 3H) and the state (N, H)."""
        return gru_step(x_proj, self.hidden(h), h)

    def sequence(self, x_proj: Tensor, h0: Tensor, keep: Tensor) -> Tensor:
        """T steps: x_proj (T, N, 3H), h0 (N, H), keep (T, N, 1) -> states (T, N, H)."""
        return masked_gru_sequence(x_proj, h0, keep, self.hidden.weight, self.hidden.bias)
