"""Recurrent PPO, the algorithm: rollout, GAE, losses, update.

Read top to bottom. :meth:`PPO.collect` steps the batched simulator ``rollout_steps``
times with actions sampled from the network (the GRU state carried, zeroed where an
episode starts), scales rewards by the running std of the discounted return, folds a
time-out's bootstrap value into its reward and computes GAE. :meth:`PPO.update` runs
``epochs`` passes of clipped PPO over minibatches of whole env sequences. Everything
around it (the loop over updates, resume, signals, worker processes, logging,
evaluation and checkpoints) is :mod:`heightnav.rl.trainer` and its callbacks
(:mod:`heightnav.rl.callbacks`).

Data-parallel (``group.world`` > 1, :mod:`heightnav.rl.workers`): each process holds its
share of the envs; the advantage normalization, the gradient and the reward normalizer
are those of all envs (one all-reduce per minibatch, one gather per update).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import torch
from torch.distributions import Categorical

from ..policies.base import RecurrentActorCritic
from ..sim.state import REWARD_TERMS
from .config import PPOConfig
from .storage import RolloutBuffer, compute_gae
from .workers import Group


class TrainingDiverged(RuntimeError):
    """A loss became NaN/inf; the last good checkpoint is kept."""


class RunningStd:
    """Running variance of the discounted return (for reward scaling)."""

    def __init__(self) -> None:
        self.mean, self.var, self.count = 0.0, 1.0, 1e-4

    def update(self, x: np.ndarray) -> None:
        self.update_moments(float(x.mean()), float(x.var()), x.size)

    def update_moments(self, b_mean: float, b_var: float, b_count: int) -> None:
        delta, total = b_mean - self.mean, self.count + b_count
        self.mean += delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var, self.count = m2 / total, total

    @property
    def std(self) -> float:
        return math.sqrt(self.var + 1e-8)


def clipped_policy_loss(advantages: torch.Tensor, ratio: torch.Tensor,
                        clip_coef: float) -> torch.Tensor:
    """PPO's clipped surrogate, as a loss: mean of max(-A r, -A clip(r, 1-c, 1+c)).

    The pessimistic bound: a ratio moved past 1 +- c in the direction the advantage
    favours earns nothing more (and no gradient)."""
    unclipped = -advantages * ratio
    clipped = -advantages * ratio.clamp(1 - clip_coef, 1 + clip_coef)
    return torch.max(unclipped, clipped).mean()


def value_loss(values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor,
               clip_coef: float | None) -> torch.Tensor:
    """0.5 * mean squared error to the returns; with ``clip_coef`` the larger of the
    errors of the new value and of the new value clipped to old +- clip_coef."""
    err = (values - returns) ** 2
    if clip_coef is not None:
        clipped = old_values + (values - old_values).clamp(-clip_coef, clip_coef)
        err = torch.max(err, (clipped - returns) ** 2)
    return 0.5 * err.mean()


def combine_moments(rows: torch.Tensor) -> tuple[float, float, int]:
    """Mean, population variance and count of the union of groups given as rows of
    (count, mean, M2 = sum of squared deviations), combined in row order (Chan et al.),
    so every rank computes the same numbers."""
    n, mean, m2 = 0.0, 0.0, 0.0
    for count, m, s2 in rows.tolist():
        if count == 0:
            continue
        total = n + count
        delta = m - mean
        mean += delta * count / total
        m2 += s2 + delta * delta * n * count / total
        n = total
    return mean, (m2 / n if n else 0.0), int(n)


def moments(x: torch.Tensor) -> list[float]:
    """(count, mean, M2) of ``x``, the rows :func:`combine_moments` merges."""
    x = x.double()
    mean = x.mean()
    return [float(x.numel()), float(mean), float(((x - mean) ** 2).sum())]


LOSS_NAMES = ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction")


class PPO:
    """The algorithm's state (network, Adam, rollout buffer, sampling generator, reward
    normalizer) and its two steps, :meth:`collect` and :meth:`update`."""

    def __init__(self, net: RecurrentActorCritic, ppo: PPOConfig, rollout_steps: int,
                 device: torch.device, generator: torch.Generator, group: Group) -> None:
        self.net, self.p, self.rollout_steps = net, ppo, rollout_steps
        self.device, self.generator, self.group = device, generator, group
        self.optimizer = adam(net, ppo.learning_rate, ppo.adam_eps)
        self.return_std = RunningStd()
        self.bf16 = False
        self.buffer: RolloutBuffer | None = None  # sized once the env's shapes are known
        self.explained_variance = float("nan")

    def make_buffer(self, obs_shapes: dict[str, Any], num_envs: int) -> None:
        keys = self.net.obs_keys
        shapes = {k: v for k, v in obs_shapes.items() if k in keys}
        self.buffer = RolloutBuffer(shapes, self.rollout_steps, num_envs,
                                    self.net.hidden_size, self.device)

    def set_learning_rate(self, lr: float) -> None:
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    # ------------------------------------------------------------------ rollout

    def tensors(self, obs: dict[str, np.ndarray], idx: np.ndarray | None = None
                ) -> dict[str, torch.Tensor]:
        out = {}
        for k in self.net.obs_keys:
            arr = obs[k] if idx is None else obs[k][idx]
            out[k] = torch.from_numpy(arr).to(self.device, non_blocking=True)
        return out

    @torch.no_grad()
    def collect(self, env: Any, obs: dict[str, np.ndarray], state: torch.Tensor,
                start: torch.Tensor, ep_return: np.ndarray, ep_terms: np.ndarray,
                disc_return: np.ndarray) -> tuple[Any, ...]:
        """One rollout into the buffer, then GAE. ``ep_return`` / ``ep_terms`` (each
        env's running episode return and reward terms) and ``disc_return`` (its
        discounted return, for the normalizer) are updated in place. Returns the next
        obs, state and episode starts, and the finished episodes as (record, terms);
        ``episodes_ended`` counts the envs that ended (each takes the next seed)."""
        p, buf, net = self.p, self.buffer, self.net
        finished: list[tuple[dict[str, Any], np.ndarray]] = []
        self.return_moments: list[list[float]] = []
        self.rollout_start_std = copy.copy(self.return_std)
        self.episodes_ended = 0
        buf.initial_state.copy_(state.float())
        for t in range(self.rollout_steps):
            o = self.tensors(obs)
            for k, v in o.items():
                buf.obs[k][t].copy_(v)
            buf.episode_starts[t] = start
            out = net(o, state, start)
            logits = out.logits.float()
            dist = Categorical(logits=logits)
            actions = sample(logits, self.generator)
            buf.actions[t] = actions
            buf.log_probs[t] = dist.log_prob(actions)
            buf.values[t] = out.value.float()
            state = out.state
            obs, reward, term, trunc, info = env.step(actions.cpu().numpy())
            done = term | trunc
            ep_return += reward
            ep_terms += np.stack([info["reward_terms"][n] for n in REWARD_TERMS], axis=1)
            reward = reward.astype(np.float64)
            if p.bootstrap_truncated and trunc.any():
                # a time-out is no terminal state: its value joins the last reward
                idx = np.flatnonzero(trunc)
                final = self.tensors(info["final_obs"], idx)
                v_final = net(final, state[idx],
                              torch.zeros(len(idx), dtype=torch.bool, device=self.device))
                reward[idx] += (p.gamma * v_final.value.float().cpu().numpy()
                                * self.reward_scale())
            if p.normalize_rewards:
                disc_return *= p.gamma
                disc_return += reward
                self._update_return_std(disc_return)
                disc_return[done] = 0.0
                reward = reward / self.return_std.std
            buf.rewards[t] = torch.from_numpy(reward.astype(np.float32)).to(self.device)
            buf.dones[t] = torch.from_numpy(done).to(self.device)
            start = buf.dones[t].clone()
            if done.any():
                for rec in info["episodes"]:
                    finished.append((rec, ep_terms[rec["env"]].copy()))
                ep_return[done] = 0.0
                ep_terms[done] = 0.0
                self.episodes_ended += int(done.sum())
        last_value = net(self.tensors(obs), state, start).value.float()
        adv, ret = compute_gae(buf.rewards, buf.values, buf.dones, last_value, p.gamma,
                               p.gae_lambda)
        buf.advantages.copy_(adv)
        buf.returns.copy_(ret)
        return obs, state, start, finished

    def _update_return_std(self, disc_return: np.ndarray) -> None:
        self.return_std.update(disc_return)
        if self.group.world > 1:
            # within a rollout each worker scales by its own envs' running std; the
            # moments are merged at the update into the normalizer of all envs
            self.return_moments.append(moments(torch.from_numpy(disc_return)))

    def reward_scale(self) -> float:
        # values are learned on the normalized scale; undo it before adding to a raw reward
        return self.return_std.std if self.p.normalize_rewards else 1.0

    # ------------------------------------------------------------------ update

    def update(self) -> dict[str, float]:
        """``epochs`` passes of clipped PPO over minibatches of whole env sequences (a
        pass stops early past ``target_kl``); the mean losses and statistics."""
        p, buf, net = self.p, self.buffer, self.net
        world = self.group.world
        stats: dict[str, list[float]] = {k: [] for k in (*LOSS_NAMES, "grad_norm")}
        params = [q for q in net.parameters() if q.requires_grad]
        for _epoch in range(p.epochs):
            kls = []
            batches = list(buf.minibatches(p.num_minibatches, self.generator))
            adv_stats = self._advantage_stats([idx for idx, _ in batches])
            for (idx, obs), (adv_mean, adv_std) in zip(batches, adv_stats, strict=True):
                with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
                    out = net.forward_sequence(obs, buf.initial_state[idx],
                                               buf.episode_starts[:, idx])
                logits, values = out.logits.float(), out.value.float()
                dist = Categorical(logits=logits)
                actions = buf.actions[:, idx]
                log_ratio = dist.log_prob(actions) - buf.log_probs[:, idx]
                ratio = log_ratio.exp()
                adv = buf.advantages[:, idx]
                if p.normalize_advantages:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8) if world == 1 else \
                        (adv - adv_mean) / (adv_std + 1e-8)
                pg_loss = clipped_policy_loss(adv, ratio, p.clip_coef)
                v_loss = value_loss(values, buf.values[:, idx], buf.returns[:, idx],
                                    p.clip_coef if p.clip_value else None)
                entropy = dist.entropy().mean()
                loss = pg_loss + p.value_coef * v_loss - p.entropy_coef * entropy
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - log_ratio).mean()
                    clip_frac = ((ratio - 1).abs() > p.clip_coef).float().mean()
                    mb_stats = torch.stack([pg_loss, v_loss, entropy, approx_kl, clip_frac,
                                            (~torch.isfinite(loss)).float()]).detach()
                if world == 1 and not torch.isfinite(loss):
                    _diverged(pg_loss.item(), v_loss.item())
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                if world > 1:
                    mb_stats = self._average_gradients(params, mb_stats)
                    if mb_stats[5] > 0:
                        _diverged(float(mb_stats[0]), float(mb_stats[1]))
                grad_norm = torch.nn.utils.clip_grad_norm_(params, p.max_grad_norm)
                self.optimizer.step()
                values_out = mb_stats.tolist()
                kls.append(values_out[3])
                for k, v in zip(LOSS_NAMES, values_out, strict=False):
                    stats[k].append(v)
                stats["grad_norm"].append(float(grad_norm))
            if p.target_kl and np.mean(kls) > p.target_kl:
                break
        return {k: float(np.mean(v)) for k, v in stats.items()}

    def _advantage_stats(self, batches: list[torch.Tensor]) -> list[tuple[float, float]]:
        """Mean and std (unbiased, as Tensor.std) of the advantages of each minibatch of
        this epoch over all workers' shares: one collective per epoch. A single process
        standardizes inside the loop instead (the same numbers as always)."""
        rank, world = self.group.rank, self.group.world
        if world == 1 or not self.p.normalize_advantages:
            return [(0.0, 1.0)] * len(batches)
        rows = torch.zeros(len(batches), world, 3, dtype=torch.float64)
        for i, idx in enumerate(batches):
            rows[i, rank] = torch.tensor(moments(self.buffer.advantages[:, idx].cpu()))
        self.group.sum_(rows)
        out = []
        for i in range(len(batches)):
            mean, var, count = combine_moments(rows[i])
            out.append((mean, math.sqrt(var * count / max(count - 1, 1))))
        return out

    def _average_gradients(self, params: list[torch.Tensor], mb_stats: torch.Tensor
                           ) -> torch.Tensor:
        """One all-reduce of every gradient with the minibatch statistics appended;
        returns the averaged statistics. Equal shares: the mean of the workers' mean
        losses is the loss of the whole minibatch."""
        grads = [q.grad if q.grad is not None else torch.zeros_like(q) for q in params]
        flat = torch.cat([g.reshape(-1) for g in grads] + [mb_stats.float()])
        self.group.sum_(flat).div_(self.group.world)
        offset = 0
        for q, g in zip(params, grads, strict=True):
            n = g.numel()
            q.grad = flat[offset:offset + n].view_as(q).clone()
            offset += n
        return flat[offset:]

    # ------------------------------------------------------------------ workers

    def rollout_moments(self) -> tuple[list[list[float]], list[list[float]]]:
        """What a worker sends at the update's gather: its rollout's return moments
        (one row per step) and those of the returns and the value errors."""
        y, v = self.buffer.returns.flatten().cpu(), self.buffer.values.flatten().cpu()
        return self.return_moments, [moments(y), moments(y - v)]

    def merge_rollout_moments(self, returns: list[list[list[float]]],
                              errors: list[list[list[float]]]) -> None:
        """After the gather: the reward normalizer becomes that of all envs (exactly
        the single process's at every update boundary), and the explained variance is
        that of all envs. One process: its own."""
        if self.group.world == 1:
            y, v = self.buffer.returns.flatten().cpu(), self.buffer.values.flatten().cpu()
            var_y = y.var().item()
            self.explained_variance = float("nan") if var_y == 0 else \
                1.0 - (y - v).var().item() / var_y
            return
        if self.p.normalize_rewards:
            std = self.rollout_start_std
            for step in zip(*returns, strict=True):
                std.update_moments(*combine_moments(torch.tensor(step)))
            self.return_std = std
        var_y = combine_moments(torch.tensor([e[0] for e in errors]))[1]
        var_r = combine_moments(torch.tensor([e[1] for e in errors]))[1]
        self.explained_variance = float("nan") if var_y == 0 else 1.0 - var_r / var_y

    # ------------------------------------------------------------------ precision

    def timed_update_step(self, bf16: bool) -> None:
        """Forward + backward of one minibatch of the real network on synthetic
        observations (weights untouched: the gradient is thrown away), for
        :func:`heightnav.rl.hardware.measure_bf16_gain`."""
        t_len = self.rollout_steps
        batch = max(1, self.buffer.num_envs // self.p.num_minibatches)
        gen = torch.Generator().manual_seed(0)
        obs = {}
        for k, v in self.buffer.obs.items():
            shape = (t_len, batch, *v.shape[2:])
            obs[k] = (torch.rand(shape, generator=gen) > 0.3 if v.dtype == torch.bool
                      else torch.rand(shape, generator=gen) * 4.0).to(self.device)
        state = self.net.initial_state(batch, self.device)
        starts = torch.zeros(t_len, batch, dtype=torch.bool, device=self.device)
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=bf16):
            out = self.net.forward_sequence(obs, state, starts)
        (out.logits.float().logsumexp(-1).mean() + out.value.float().square().mean()).backward()
        self.net.zero_grad(set_to_none=True)
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)


def _diverged(pg: float, vl: float) -> None:
    raise TrainingDiverged(f"non-finite loss (policy {pg}, value {vl})")


def sample(logits: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Categorical sample from the trainer's own generator (reproducible, no global RNG)."""
    probs = torch.softmax(logits, dim=-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(-1)


def adam(net: torch.nn.Module, lr: float, eps: float) -> torch.optim.Adam:
    """Adam with torch's fused kernel where this torch has it for the device (one kernel
    for all parameters: 4x faster steps on CPU than the per-tensor loop, same rule)."""
    try:
        return torch.optim.Adam(net.parameters(), lr=lr, eps=eps, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(net.parameters(), lr=lr, eps=eps)


def prefer_fused(optimizer: torch.optim.Optimizer) -> None:
    """Switch a loaded optimizer to the fused kernel where available (a stored param
    group may name another kernel)."""
    probe = next(iter(optimizer.param_groups[0]["params"]))
    try:
        torch.optim.Adam([torch.zeros(1, device=probe.device)], fused=True)
    except (RuntimeError, TypeError, ValueError):
        return
    for group in optimizer.param_groups:
        group["fused"], group["foreach"] = True, None
