"""The learned baselines of the paper's Table II, on the same recurrent core as HEIGHT.

* ``HomoGAT``: one shared self-attention over [robot, point cloud, human] tokens; the
  robot token's attended value (the weighted sum of all embeddings) feeds the GRU.
* ``DSRNN``: the structural RNN the authors ran as DS-RNN (``dsrnn_obs_vertex``): one
  GRU state per spatial edge (each detected human, each obstacle given by its 4
  corners), a temporal-edge GRU over the robot's motion, attention of the temporal edge
  over the spatial ones, and a node GRU; no point cloud.
* ``DSRNNCircles``: DS-RNN as the paper's text describes it: RH attention + GRU over the
  humans and small circles along the obstacle edges, no point cloud.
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
from ..sim.world import World, build_world
from .base import (
    MaskedMultiHeadAttention,
    PolicyOutput,
    RecurrentActorCritic,
    conv1d_stack,
    init_linear,
    masked_softmax,
    mlp,
    robot_frame,
    robot_human_attention,
)
from .catalog import ATTENTION_TEMPERATURES, NETWORK_SENSORS, attention_score_scale
from .gru import MaskedGRU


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
    """HomoGAT (the authors' ``homo_transformer_obs``): the robot, the point-cloud CNN's
    embedding and each detected human are tokens of one graph, with one multi-head
    attention over all of them (the point-cloud CNN is the authors').

    Where it differs from their network (``homo_transformer_obs.py``): tokens are embedded
    straight to 128 (theirs to 64, then 64 -> 128 inside the attention), and the GRU reads
    the robot's row of the attention, merged to ``hidden_size``; theirs sums every row
    (the empty human slots' rows included) after a 128 -> 64 layer.
    """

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
        self._keep_attention({"tokens": w[:, 0].detach()})
        return self.merge(out[:, 0])


class DSRNNCircles(RecurrentActorCritic):
    """DS-RNN as the paper's text describes it: RH attention + GRU over the humans and
    small circles along the obstacle edges (zero-velocity "humans"); ``dsrnn`` is the one
    the authors trained for Table II."""

    obs_keys = ("robot", "humans", "human_mask", "obstacle_circles", "obstacle_circle_mask")
    sensor_overrides = NETWORK_SENSORS["dsrnn_circles"]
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
        self._keep_attention({"rh": w[:, :m],
                              "obstacles": F.pad(w[:, m:], (0, padded - kept))})
        return torch.cat([self.rh_out(v), self.robot_out(robot_emb)], dim=-1)


class DSRNN(RecurrentActorCritic):
    """DS-RNN as the authors trained it for the paper's Table II (their
    ``dsrnn_obs_vertex``; Liu et al., ICRA 2021), a structural RNN:

    * spatial edges: each detected human (robot-frame position and velocity, mapped to 8
      numbers by a linear layer) and each obstacle (its 4 corners in the robot frame, 8
      numbers); one GRU (shared weights) with a state of its own per edge slot;
    * the temporal edge: a GRU over the robot's own motion (v, w);
    * attention of the temporal edge's output over the spatial edges' outputs;
    * the robot node: a GRU over the robot state (with its absolute position, as the
      authors' robot node has: the walls are in no other input), the temporal edge and
      the attended spatial edges; the actor and critic read its state.

    Mended, not copied: padded slots are masked (the authors fill them with 15 and
    attend to them), scores are scaled by 1/sqrt(d) (theirs by num_edges/sqrt(d), which
    changes with the padding), and a slot's edge state is zeroed while it is padding.
    Each mend has a switch back to the authors' form (issue 42's faithful row, and one
    mend at a time to attribute the gap): ``pad_fill=15.0`` fills the padded slots' inputs
    (robot frame) with it and attends to them; ``temperature="edges"`` scales the scores by
    num_edges / sqrt(d); ``carry_padding=True`` lets a padded slot's edge state go on.

    The recurrent state is node | temporal edge | one state per spatial slot, so
    ``hidden_size`` (the state width storage and export use) is
    ``node_rnn_size + edge_rnn_size * (1 + max_humans + max_obstacles)``.
    """

    obs_keys = ("robot", "humans", "human_mask", "obstacle_vertices", "obstacle_vertex_mask")
    sensor_overrides = NETWORK_SENSORS["dsrnn"]

    def __init__(self, scenario: str | ScenarioConfig = "train", node_rnn_size: int = 128,
                 edge_rnn_size: int = 128, edge_embed_size: int = 64,
                 node_embed_size: int = 64, attention_size: int = 128,
                 head_sizes: tuple[int, ...] = (256, 256), pad_fill: float | None = None,
                 temperature: str = "sqrt", carry_padding: bool = False) -> None:
        super().__init__(scenario, node_rnn_size, head_sizes)
        if temperature not in ATTENTION_TEMPERATURES:
            raise ValueError(f"temperature={temperature!r}: one of "
                             f"{', '.join(ATTENTION_TEMPERATURES)}")
        self.pad_fill = None if pad_fill is None else float(pad_fill)
        self.temperature, self.carry_padding = temperature, bool(carry_padding)
        self.node_rnn_size, self.edge_rnn_size = int(node_rnn_size), int(edge_rnn_size)
        self.human_to_edge = init_linear(nn.Linear(4, 8))  # to the obstacles' 8 numbers
        self.spatial_embed = mlp([8, edge_embed_size])
        self.spatial_gru = MaskedGRU(edge_embed_size, edge_rnn_size)
        self.temporal_embed = mlp([2, edge_embed_size])
        self.temporal_gru = MaskedGRU(edge_embed_size, edge_rnn_size)
        self.attention_temporal = init_linear(nn.Linear(edge_rnn_size, attention_size), 1.0)
        self.attention_spatial = init_linear(nn.Linear(edge_rnn_size, attention_size), 1.0)
        self.node_embed = mlp([9, node_embed_size])
        self.edges_embed = mlp([2 * edge_rnn_size, node_embed_size])
        self.node_gru = MaskedGRU(2 * node_embed_size, node_rnn_size)
        self._build_heads(node_rnn_size)
        self.fit_scenario(self.world)  # the slot counts and the state width

    def fit_scenario(self, scenario: ScenarioConfig | World) -> None:
        """Size the per-slot states for the scenario driven (the weights do not depend on
        the slot count: one shared edge GRU), as the authors' network sizes them from the
        test env; call before ``initial_state``."""
        world = build_world(scenario)
        self.num_humans = world.max_humans
        self.num_obstacles = world.max_obstacles
        self.num_spatial = self.num_humans + self.num_obstacles
        self.hidden_size = self.node_rnn_size + self.edge_rnn_size * (1 + self.num_spatial)

    def _inputs(self, obs: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """(N, ...) observations -> robot node (N, 9), temporal edge (N, 2), spatial
        edges (N, S, 8) and their mask (N, S)."""
        robot_raw = obs["robot"].float()
        slots = (obs["humans"].shape[1], obs["obstacle_vertices"].shape[1])
        if slots != (self.num_humans, self.num_obstacles):
            raise ValueError(f"the observation has {slots[0]} person and {slots[1]} obstacle "
                             f"slots, the network's states {self.num_humans} and "
                             f"{self.num_obstacles}: call fit_scenario with the scenario "
                             "driven (policies.episodes.bind_to_env does)")
        feats, humans = robot_frame(robot_raw, obs["humans"].float())
        n = robot_raw.shape[0]
        corners = obs["obstacle_vertices"].float().view(n, self.num_obstacles * 4, 2)
        corners = _points_in_robot_frame(robot_raw, corners, absolute=False)
        dt = self.param_dtype
        robot_node = torch.cat([feats, robot_raw[:, :2]], dim=-1).to(dt)
        temporal = feats[:, 3:5].to(dt)  # v, w
        corners = corners.reshape(n, self.num_obstacles, 8)
        mask = torch.cat([obs["human_mask"].bool(), obs["obstacle_vertex_mask"].bool()], dim=1)
        if self.pad_fill is not None:  # the authors' observation: padding is a value
            humans = torch.where(obs["human_mask"].bool()[..., None], humans,
                                 torch.full_like(humans, self.pad_fill))
            corners = torch.where(obs["obstacle_vertex_mask"].bool()[..., None], corners,
                                  torch.full_like(corners, self.pad_fill))
        spatial = torch.cat([self.human_to_edge(humans.to(dt)), corners.to(dt)], dim=1)
        return robot_node, temporal, spatial, mask

    def _split(self, state: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        node, edge = self.node_rnn_size, self.edge_rnn_size
        return (state[:, :node], state[:, node:node + edge],
                state[:, node + edge:].reshape(-1, self.num_spatial, edge))

    def _attend(self, temporal: Tensor, spatial: Tensor, mask: Tensor) -> Tensor:
        """Attention of the temporal edge (N, E) over the spatial edges (N, S, E); the
        value is the edge state itself, as in the authors' network."""
        query = self.attention_temporal(temporal)
        key = self.attention_spatial(spatial)
        scores = (key * query[:, None, :]).sum(-1) * attention_score_scale(
            self.temperature, spatial.shape[1], query.shape[-1])
        weights = masked_softmax(scores, mask if self.pad_fill is None
                                 else torch.ones_like(mask))
        self._keep_attention({"rh": weights[:, :self.num_humans].detach(),
                              "obstacles": weights[:, self.num_humans:].detach()})
        return (weights[..., None] * spatial).sum(1)

    def _node_input(self, robot_node: Tensor, temporal: Tensor, attended: Tensor) -> Tensor:
        return self.node_gru.project(torch.cat(
            [self.node_embed(robot_node),
             self.edges_embed(torch.cat([temporal.to(attended.dtype), attended], dim=-1))],
            dim=-1))

    def forward(self, obs: dict[str, Tensor], state: Tensor, episode_start: Tensor) -> PolicyOutput:
        robot_node, temporal_in, spatial_in, mask = self._inputs(obs)
        batch = robot_node.shape[0]
        keep = (~episode_start.bool()).to(robot_node.dtype)[:, None]
        node_h, temporal_h, spatial_h = self._split(state.to(robot_node.dtype) * keep)
        temporal_h = self.temporal_gru.step(
            self.temporal_gru.project(self.temporal_embed(temporal_in)), temporal_h)
        x_spatial = self.spatial_gru.project(self.spatial_embed(spatial_in))
        spatial_h = self.spatial_gru.step(x_spatial.reshape(batch * self.num_spatial, -1),
                                          spatial_h.reshape(batch * self.num_spatial, -1))
        spatial_h = spatial_h.view(batch, self.num_spatial, -1)
        attended = self._attend(temporal_h, spatial_h, mask)
        node_h = self.node_gru.step(self._node_input(robot_node, temporal_h, attended),
                                    node_h.to(attended.dtype))
        logits, value = self._heads(node_h)
        if not self.carry_padding:
            spatial_h = spatial_h * mask[..., None].to(spatial_h.dtype)  # padding: no state
        new_state = torch.cat([node_h, temporal_h.to(node_h.dtype),
                               spatial_h.flatten(1).to(node_h.dtype)], dim=-1)
        return PolicyOutput(logits, value, new_state)

    def forward_sequence(self, obs: dict[str, Tensor], state: Tensor,
                         episode_starts: Tensor) -> PolicyOutput:
        """:meth:`forward` over T steps; each recurrence runs as one
        :func:`~heightnav.policies.gru.masked_gru_sequence` (the edge GRUs do not depend
        on the node's state, so they run first, over all T steps)."""
        t_len, batch = episode_starts.shape
        slots = self.num_spatial
        flat = {k: v.reshape(t_len * batch, *v.shape[2:]) for k, v in obs.items()}
        robot_node, temporal_in, spatial_in, mask = self._inputs(flat)
        keep = (~episode_starts.bool()).float()[..., None]  # (T, B, 1)
        node0, temporal0, spatial0 = self._split(state)
        temporal = self.temporal_gru.sequence(
            self.temporal_gru.project(self.temporal_embed(temporal_in)).view(t_len, batch, -1),
            temporal0, keep)
        # a slot's state goes on only where it held an edge at the step before (the
        # state given for step 0 has its padding zeroed already)
        valid = mask.view(t_len, batch, slots).float()
        if self.carry_padding:  # the authors': every slot's state goes on
            valid = torch.ones_like(valid)
        held = torch.cat([torch.ones_like(valid[:1]), valid[:-1]])
        keep_spatial = (keep * held).reshape(t_len, batch * slots, 1)
        x_spatial = self.spatial_gru.project(self.spatial_embed(spatial_in))
        spatial = self.spatial_gru.sequence(x_spatial.view(t_len, batch * slots, -1),
                                            spatial0.reshape(batch * slots, -1), keep_spatial)
        spatial = spatial.view(t_len * batch, slots, -1)
        attended = self._attend(temporal.view(t_len * batch, -1), spatial.to(x_spatial.dtype),
                                mask)
        x_node = self._node_input(robot_node, temporal.view(t_len * batch, -1), attended)
        node = self.node_gru.sequence(x_node.view(t_len, batch, -1), node0, keep)
        out = node.to(x_node.dtype)
        logits, value = self._heads(out)
        last_spatial = spatial.view(t_len, batch, slots, -1)[-1] * valid[-1][..., None]
        final = torch.cat([node[-1], temporal[-1], last_spatial.flatten(1).float()], dim=-1)
        return PolicyOutput(logits, value, final)


class AStarCNN(RecurrentActorCritic):
    """A*+CNN (Perez-D'Arpino et al., the authors' ``lidar_gru``): a 1D CNN over the
    lidar (people included) and an MLP over the robot state with the next A* waypoints,
    into the GRU core.

    The CNN is the authors' (16/32/32/32 channels, kernels 10/5/5/5, stride 2). Where the
    sizes differ from their ``LIDAR_CNN_GRU_RL`` (``raw_sensor_models.py``): the CNN's
    output is embedded to 64 numbers (theirs 128), the state by two layers of 64 (theirs
    one), and the 128 concatenated numbers go to the GRU's input projection directly
    (theirs through a 192 -> 128 layer first).
    """

    obs_keys = ("robot", "lidar", "waypoints")
    sensor_overrides = NETWORK_SENSORS["astar_cnn"]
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
    """DRL-VO (Xie and Dames): a 2D CNN over the people's occupancy grid, the point-cloud
    CNN over the lidar and an MLP over the robot state with its pure-pursuit sub-goal,
    into the GRU core. The authors' HEIGHT code has no DRL-VO network, so its sizes are
    ours: three 3x3 stride-2 convolutions (16/32/32) and 64 numbers per input. On a
    scenario with ``sensors.grid_velocity`` the grid CNN reads the occupancy and the two
    velocity channels (Xie and Dames' pedestrian kinematic map; the forward-only robot and
    the heading reward of their DRL-VO are the scenario's: configs/table2_faithful_drl_vo.yaml)."""

    obs_keys = ("robot", "lidar", "human_grid", "subgoal")
    sensor_overrides = NETWORK_SENSORS["drl_vo"]

    def __init__(self, scenario: str | ScenarioConfig = "train", lidar_scale: float = 5.0,
                 hidden_size: int = 128, head_sizes: tuple[int, ...] = (256, 256)) -> None:
        super().__init__(scenario, hidden_size, head_sizes)
        self.lidar_scale = float(lidar_scale)
        g = self.cfg.sensors.grid_size
        layers: list[nn.Module] = []
        c_in, size = (3 if self.cfg.sensors.grid_velocity else 1), g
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
        grid = obs["human_grid"].to(dt)
        grid = self.grid_out(self.grid_cnn(grid[:, None] if grid.dim() == 3 else grid))
        lidar = self.lidar_out(self.cnn(obs["lidar"].to(dt)[:, None, :] / self.lidar_scale))
        return torch.cat([grid, lidar, state], dim=-1)
