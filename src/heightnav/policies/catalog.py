"""What the registry knows of each learned network without building it (no torch): the
names, the HEIGHT ablations' switches and the sensors each network needs. The torch
networks (:mod:`heightnav.policies.height`, :mod:`heightnav.policies.baselines`) and the
NumPy runtime (:mod:`heightnav.policies.numpy_nets`) both read it."""

from __future__ import annotations

import math
from typing import Any

HEIGHT_SWITCHES: dict[str, dict[str, bool]] = {
    "height": {},
    "height_no_attn": {"hh_attention": False, "rh_attention": False},
    "height_rh": {"hh_attention": False, "rh_attention": True},
    "height_hh": {"hh_attention": True, "rh_attention": False},
}
"""The HEIGHT family: each name's attention switches (paper Sec. V-C)."""

PADDING_VALUE = 15.0
"""What the authors' observation puts in an empty human slot (every component):
HEIGHT's ``sum_padding`` ablation."""

ATTENTION_TEMPERATURES = ("sqrt", "edges")
"""Attention scales (DS-RNN's edges, HEIGHT's RH attention): 1 / sqrt(d) (ours), or
num_edges / sqrt(d) (the authors')."""


def attention_score_scale(temperature: str, num_edges: int, size: int) -> float:
    """What the authors' attention scores are multiplied by (DS-RNN's edges and HEIGHT's RH
    attention; one home for torch and NumPy): 1 / sqrt(d), or num_edges / sqrt(d)."""
    return (num_edges if temperature == "edges" else 1.0) / math.sqrt(size)


NETWORK_SENSORS: dict[str, dict[str, Any]] = {
    "dsrnn": {"sensors.obstacle_vertices": True},
    "dsrnn_circles": {"sensors.obstacle_circles": True},
    "astar_cnn": {"sensors.lidar_with_humans": True},
    "drl_vo": {"sensors.lidar_with_humans": True, "sensors.occupancy_grid": True},
}
"""Scenario overrides a network needs beyond the default sensors."""

NETWORKS: tuple[str, ...] = (*HEIGHT_SWITCHES, "homogat", "dsrnn", "dsrnn_circles",
                             "astar_cnn", "drl_vo")
