"""The learned baselines of the paper's Table II, on the same recurrent core as HEIGHT.

* ``HomoGAT``: one shared self-attention over [robot, point cloud, human] tokens; the
  robot token's attended value (the weighted sum of all embeddings) feeds the GRU.
* ``DSRNN``: RH attention + GRU; static obstacles are small circles (zero-velocity
  "humans" in the attended set), no point cloud.
* ``AStarCNN``: 1D-CNN over a lidar scan that includes humans, plus the robot state, the
  goal and 6 A* waypoints; no human detections.
* ``DRLVO``: 2D-CNN over a robot-centred human occupancy grid, 1D-CNN over the lidar,
  plus the robot state and a pure-pursuit sub-goal.

Input sizes (rays, padded humans, circles, grid) come from the scenario config. The
waypoints and the sub-goal (observation keys ``waypoints`` (6, 2) and ``subgoal`` (2,),
world coordinates) are produced by the A* / pure-pursuit planners.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..config import ScenarioConfig
from .base import (
    MaskedMultiHeadAttention,
    RecurrentActorCritic,
    conv1d_stack,
    init_linear,
    mlp,
    robot_frame,
    robot_human_attention,
)


def _points_in_robot_frame(robot: Tensor, points: Tensor, absolute: bool) -> Tensor:
    """(N, K, 2) points -> robot frame. ``absolute``: world coordinates; otherwise
    offsets from the robot already (world-frame axes)."""
    px, py, theta = robot[:, 0:1], robot[:, 1:2], robot[:, 4:5]
    dx, dy = points[..., 0], points[..., 1]
    if absolute:
        dx, dy = dx - px, dy - py
    c, s = torch.cos(theta), torch.sin(theta)
    return torch.stack([c * dx + s * dy, -s * dx + c * dy], dim=-1)


class HomoGAT(RecurrentActorCritic):
    obs_keys = ("robot", "point_cloud", "humans", "human_mask")

    def __init__(self, scenario: str | ScenarioConfig = "train", token_size: int = 128,
                 heads: int = 8, egocentric: bool = True, point_cloud_scale: float = 5.0,
                 hidden_size: int = 128, head_sizes: tuple[int, ...] = (256, 256)) -> None:
        super().__init__(scenario, hidden_size, head_sizes)
        self.egocentric = egocentric
        self.point_cloud_scale = float(point_cloud_scale)
        self.robot_token = mlp([7, 64, token_size])
        self.human_token = mlp([4, token_size])
        self.cnn, flat = conv1d_stack(self.cfg.sensors.num_rays)
        self.cloud_token = mlp([flat, token_size])
        self.attention = MaskedMultiHeadAttention(token_size, token_size, token_size, heads)
        self.merge = mlp([token_size, hidden_size])
        self._build_core(hidden_size)

    def encode(self, obs: dict[str, Tensor]) -> Tensor:
        robot, humans = obs["robot"].float(), obs["humans"].float()
        if self.egocentric:
            robot, humans = robot_frame(robot, humans)
        dt = self.param_dtype
        robot, humans = robot.to(dt), humans.to(dt)
        n = robot.shape[0]
        r = self.robot_token(robot)[:, None, :]
        c = self.cloud_token(self.cnn(obs["point_cloud"].to(dt)[:, None, :]
                                      / self.point_cloud_scale))[:, None, :]
        h = self.human_token(humans)
        tokens = torch.cat([r, c, h], dim=1)
        always = torch.ones(n, 2, dtype=torch.bool, device=robot.device)
        mask = torch.cat([always, obs["human_mask"].bool()], dim=1)
        # the robot row of the shared self-attention: one attention for all node types
        out, w = self.attention(r, tokens, mask)
        self.last_attention = {"tokens": w[:, 0].detach()}
        return self.merge(out[:, 0])


class DSRNN(RecurrentActorCritic):
    obs_keys = ("robot", "humans", "human_mask", "obstacle_circles", "obstacle_circle_mask")
    sensor_overrides = {"sensors.obstacle_circles": True}
    trim_padding = True
    """Skip circle slots that are padding in every row (same output; False for tests and
    benchmarks/dsrnn_padding.py)."""

    def __init__(self, scenario: str | ScenarioConfig = "train", egocentric: bool = True,
                 robot_embed_size: int = 64, node_embed_size: int = 128, node_out_size: int = 64,
                 rh_size: int = 128, hidden_size: int = 128,
                 head_sizes: tuple[int, ...] = (256, 256)) -> None:
        super().__init__(scenario, hidden_size, head_sizes)
        self.egocentric = egocentric
        self.robot_embed = mlp([7, robot_embed_size])
        self.node_embed = mlp([4, node_embed_size, node_out_size])
        self.rh_key = init_linear(nn.Linear(robot_embed_size, rh_size), 1.0)
        self.rh_query = init_linear(nn.Linear(node_out_size, rh_size), 1.0)
        self.rh_value = init_linear(nn.Linear(node_out_size, rh_size), 1.0)
        self.rh_size = rh_size
        self.rh_out = mlp([rh_size, 64])
        self.robot_out = mlp([robot_embed_size, 64])
        self._build_core(128)

    def encode(self, obs: dict[str, Tensor]) -> Tensor:
        robot_raw, humans = obs["robot"].float(), obs["humans"].float()
        circles = obs["obstacle_circles"].float()
        if self.egocentric:
            robot, humans = robot_frame(robot_raw, humans)
            circles = _points_in_robot_frame(robot_raw, circles, absolute=False)
        else:
            robot = robot_raw
        dt = self.param_dtype
        robot, humans, circles = robot.to(dt), humans.to(dt), circles.to(dt)
        circle_mask = obs["obstacle_circle_mask"].bool()
        padded = circle_mask.shape[1]
        # The circle set is padded for the largest obstacles a scenario allows (672 slots
        # in `train`) while an episode fills ~110 of them: drop the trailing slots that
        # are padding in every row of the batch. Exact (a masked slot gets weight 0) and
        # ~4x less work for the node MLP, which is most of this network's cost.
        if self.trim_padding:
            used = circle_mask.any(0).nonzero()
            kept = int(used[-1]) + 1 if len(used) else 0
        else:
            kept = padded
        circles, circle_mask = circles[:, :kept], circle_mask[:, :kept]
        still = torch.zeros_like(circles)
        nodes = torch.cat([humans, torch.cat([circles, still], dim=-1)], dim=1)
        mask = torch.cat([obs["human_mask"].bool(), circle_mask], dim=1)
        robot_emb = self.robot_embed(robot)
        h = self.node_embed(nodes)
        v, w = robot_human_attention(self.rh_key(robot_emb), h, self.rh_query, self.rh_value,
                                     mask)
        m = obs["human_mask"].shape[1]
        w = w.detach()
        self.last_attention = {"rh": w[:, :m],
                               "obstacles": F.pad(w[:, m:], (0, padded - kept))}
        return torch.cat([self.rh_out(v), self.robot_out(robot_emb)], dim=-1)


class AStarCNN(RecurrentActorCritic):
    obs_keys = ("robot", "lidar", "waypoints")
    sensor_overrides = {"sensors.lidar_with_humans": True}
    num_waypoints = 6

    def __init__(self, scenario: str | ScenarioConfig = "train", lidar_scale: float = 5.0,
                 hidden_size: int = 128, head_sizes: tuple[int, ...] = (256, 256)) -> None:
        super().__init__(scenario, hidden_size, head_sizes)
        self.lidar_scale = float(lidar_scale)
        self.cnn, flat = conv1d_stack(self.cfg.sensors.num_rays)
        self.lidar_out = mlp([flat, 64])
        self.state_embed = mlp([7 + 2 * self.num_waypoints, 64, 64])
        self._build_core(128)

    def encode(self, obs: dict[str, Tensor]) -> Tensor:
        robot_raw = obs["robot"].float()
        robot, _ = robot_frame(robot_raw, None)
        wp = _points_in_robot_frame(robot_raw, obs["waypoints"].float(), absolute=True)
        dt = self.param_dtype
        state = torch.cat([robot, wp.flatten(1) / self.lidar_scale], dim=-1).to(dt)
        lidar = self.lidar_out(self.cnn(obs["lidar"].to(dt)[:, None, :] / self.lidar_scale))
        return torch.cat([lidar, self.state_embed(state)], dim=-1)


class DRLVO(RecurrentActorCritic):
    obs_keys = ("robot", "lidar", "human_grid", "subgoal")
    sensor_overrides = {"sensors.lidar_with_humans": True, "sensors.occupancy_grid": True}

    def __init__(self, scenario: str | ScenarioConfig = "train", lidar_scale: float = 5.0,
                 hidden_size: int = 128, head_sizes: tuple[int, ...] = (256, 256)) -> None:
        super().__init__(scenario, hidden_size, head_sizes)
        self.lidar_scale = float(lidar_scale)
        g = self.cfg.sensors.grid_size
        layers: list[nn.Module] = []
        c_in, size = 1, g
        for c_out in (16, 32, 32):
            if size < 3:
                raise ValueError(f"sensors.grid_size={g} too small for the DRL-VO grid CNN")
            layers += [init_linear(nn.Conv2d(c_in, c_out, 3, 2)), nn.ReLU()]
            c_in, size = c_out, (size - 3) // 2 + 1
        self.grid_cnn = nn.Sequential(*layers, nn.Flatten())
        self.grid_out = mlp([c_in * size * size, 64])
        self.cnn, flat = conv1d_stack(self.cfg.sensors.num_rays)
        self.lidar_out = mlp([flat, 64])
        self.state_embed = mlp([7 + 2, 64])
        self._build_core(192)

    def encode(self, obs: dict[str, Tensor]) -> Tensor:
        robot_raw = obs["robot"].float()
        robot, _ = robot_frame(robot_raw, None)
        sub = _points_in_robot_frame(robot_raw, obs["subgoal"].float()[:, None, :], absolute=True)
        dt = self.param_dtype
        state = self.state_embed(torch.cat([robot, sub[:, 0]], dim=-1).to(dt))
        grid = self.grid_out(self.grid_cnn(obs["human_grid"].to(dt)[:, None]))
        lidar = self.lidar_out(self.cnn(obs["lidar"].to(dt)[:, None, :] / self.lidar_scale))
        return torch.cat([grid, lidar, state], dim=-1)
