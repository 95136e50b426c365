"""An exponential moving average of the network's weights (Polyak averaging).

PPO's last weights carry the noise of its last few updates; the average of the recent
ones is a steadier policy at no cost to training (which goes on from the optimizer's own
weights). With ``weight_average`` > 0 the trainer evaluates the average, and checkpoints
store it as the policy (``model``, what ``eval``, ``ship`` and model files read) beside
the optimizer's weights (``train_model``, what ``--resume`` continues).
"""

from __future__ import annotations

import torch
from torch import nn


def average_decay(decay: float, updates_done: int) -> float:
    """The decay after ``updates_done`` updates: ``decay``, lower at first so that the
    initial weights fade within the first few updates instead of ~1 / (1 - decay)."""
    return min(decay, (1.0 + updates_done) / (10.0 + updates_done))


class WeightAverage:
    """``net``'s moving average: :meth:`update` after each optimizer update."""

    def __init__(self, net: nn.Module, copy: nn.Module, decay: float) -> None:
        """``copy``: a network of ``net``'s architecture, which becomes the average
        (it starts as ``net``'s weights)."""
        if not 0.0 < decay < 1.0:
            raise ValueError(f"weight_average={decay}: must be in (0, 1)")
        self.decay = float(decay)
        self.net = copy
        self.net.load_state_dict(net.state_dict())
        self.net.requires_grad_(False)
        self.net.eval()

    @torch.no_grad()
    def update(self, net: nn.Module, updates_done: int) -> None:
        weight = 1.0 - average_decay(self.decay, updates_done)
        for avg, p in zip(self.net.parameters(), net.parameters(), strict=True):
            avg.lerp_(p.detach(), weight)
        for avg, b in zip(self.net.buffers(), net.buffers(), strict=True):
            avg.copy_(b)
