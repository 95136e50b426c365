"""HEIGHT (paper Sec. IV-B) and its attention ablations, one module.

Data flow per step (sizes are the reference implementation's, CrowdNav_HEIGHT):

    robot state (7) --Linear 64, ReLU--> robot embedding --Linear 32, ReLU--> v_R
    humans (M, 4)   --Linear 128, ReLU--> HH self-attention (8 heads, key padding mask)
                    --Linear 64, ReLU--> human features
    RH attention: key = Linear(robot embedding), query/value = Linear(human features),
                  one head, d = 128, masked softmax over humans --Linear 32, ReLU--> v_RH
    point cloud (R) --1D-CNN (16 k10 s2, 3 x 32 k5 s2), Linear 64, ReLU--> v_O
    [v_RH, v_R, v_O] (128) --GRU 128--> actor / critic MLPs (256, 256, tanh)

Ablations (paper Sec. V-C): ``hh_attention=False`` drops the HH self-attention (the
human embedding MLP stays); ``rh_attention=False`` replaces the RH attention by the sum of
the visible humans' embeddings (a sum, unlike a mean, still tells how many people there
are). The authors' ablation sums every slot, padding included
(``selfAttn_srnn_merge_lidar.py:93-95``), and their padded slots hold a dummy person at
(15, 15) with velocity (15, 15) (``crowd_sim_tb2_obs.py:137,166-167``): ``sum_padding=True``
does the same, to test whether that is what makes their "no attn" row so much lower.
Both off is "no attn". Scores are scaled by sqrt(d) only; the authors' form (their extra
q/k/v Linears, RH scores x slots / sqrt(d), no RH value projection, a second Linear after
the CNN) is four switches (``HeightNet`` arguments; docs/fidelity.md row 15).
"""

from __future__ import annotations

import torch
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
from .catalog import ATTENTION_TEMPERATURES, PADDING_VALUE, attention_score_scale


def masked_sum(x: Tensor, mask: Tensor) -> Tensor:
    """Sum of x (N, M, D) over the visible rows; zeros when none is visible."""
    return (x * mask.to(x.dtype)[..., None]).sum(1)


class HeightNet(RecurrentActorCritic):
    obs_keys = ("robot", "point_cloud", "humans", "human_mask")

    def __init__(
        self,
        scenario: str | ScenarioConfig = "train",
        hh_attention: bool = True,
        rh_attention: bool = True,
        egocentric: bool = True,
        robot_embed_size: int = 64,
        robot_out_size: int = 32,
        human_embed_size: int = 128,
        hh_heads: int = 8,
        human_out_size: int = 64,
        rh_size: int = 128,
        rh_out_size: int = 32,
        obstacle_out_size: int = 64,
        point_cloud_scale: float = 5.0,
        attention_out_proj: bool = True,
        sum_padding: bool = False,
        hh_pre_proj: bool = False,
        rh_value_proj: bool = True,
        rh_temperature: str = "sqrt",
        obstacle_linears: int = 1,
        subgoal_lookahead: float = 0.0,
        hidden_size: int = 128,
        head_sizes: tuple[int, ...] = (256, 256),
    ) -> None:
        """
        Args:
            hh_attention: human-human self-attention (off: ablation "RH").
            rh_attention: robot-human attention (off: ablation "HH"; both off: "no attn").
            egocentric: express the goal and the humans in the robot frame (x forward),
                as the reference's observation does (``crowd_sim_tb2_obs.py:149-161``);
                False feeds the world-frame observation unchanged.
            point_cloud_scale: ray distances are divided by this (m) before the CNN.
            attention_out_proj: keep the HH attention's output projection (reference);
                it is redundant (a Linear follows) and False saves its cost.
            sum_padding: without RH attention, sum every human slot as the authors'
                code does, each padded slot holding their dummy person (15, 15, 15, 15
                in the robot frame), instead of the detected people only.
            hh_pre_proj, rh_value_proj, rh_temperature, obstacle_linears: the authors'
                form (``hh_pre_proj=True, rh_value_proj=False, rh_temperature="edges",
                obstacle_linears=2``, ``configs/table2_faithful_height.yaml``): a Linear
                before each of the HH attention's q/k/v projections; the RH attention
                pooling the human features themselves (no value projection); RH scores
                times the number of human slots / sqrt(d) instead of 1 / sqrt(d) (the
                temperature then changes with the setting's number of slots); two
                Linear + ReLU layers after the point-cloud CNN instead of one.
            subgoal_lookahead: > 0 steers by a sub-goal instead of the goal: the point
                this far (m) ahead along the A* path of the static map (humans ignored),
                observation key ``subgoal`` (:class:`~heightnav.policies.astar.
                PlannerInputs`), replaces the goal in the robot state. A global planner
                with HEIGHT as the local one, the usual set-up on a mapped site: it takes
                the policy past the dead ends (a goal behind a wall) that the goal
                direction leads into.
            The size arguments default to the reference network's.
        """
        super().__init__(scenario, hidden_size, head_sizes)
        self.hh_attention = hh_attention
        self.rh_attention = rh_attention
        self.egocentric = egocentric
        if sum_padding and rh_attention:
            raise ValueError("sum_padding: only without RH attention (rh_attention=False), "
                             "where the humans are summed")
        self.sum_padding = bool(sum_padding)
        if rh_temperature not in ATTENTION_TEMPERATURES:
            raise ValueError(f"rh_temperature={rh_temperature!r}: expected one of "
                             f"{', '.join(ATTENTION_TEMPERATURES)}")
        if obstacle_linears not in (1, 2):
            raise ValueError(f"obstacle_linears={obstacle_linears}: 1 or 2")
        self.rh_temperature = rh_temperature
        if subgoal_lookahead < 0:
            raise ValueError(f"subgoal_lookahead={subgoal_lookahead}: must be >= 0")
        self.subgoal_lookahead = float(subgoal_lookahead)
        if self.subgoal_lookahead > 0:
            self.obs_keys = (*type(self).obs_keys, "subgoal")
        self.point_cloud_scale = float(point_cloud_scale)
        self.robot_embed = mlp([7, robot_embed_size])
        self.robot_out = mlp([robot_embed_size, robot_out_size])
        self.human_embed = mlp([4, human_embed_size])
        if hh_attention:
            self.hh = MaskedMultiHeadAttention(human_embed_size, human_embed_size,
                                               human_embed_size, hh_heads,
                                               out_proj=attention_out_proj,
                                               pre_proj=hh_pre_proj)
        self.human_out = mlp([human_embed_size, human_out_size])
        if rh_attention:
            self.rh_key = init_linear(nn.Linear(robot_embed_size, rh_size), 1.0)
            self.rh_query = init_linear(nn.Linear(human_out_size, rh_size), 1.0)
            self.rh_value = (init_linear(nn.Linear(human_out_size, rh_size), 1.0)
                             if rh_value_proj else None)
            self.rh_out = mlp([rh_size if rh_value_proj else human_out_size, rh_out_size])
        else:
            self.rh_out = mlp([human_out_size, rh_out_size])
        self.rh_size = rh_size
        self.cnn, flat = conv1d_stack(self.cfg.sensors.num_rays)
        self.obstacle_out = mlp([flat] + [obstacle_out_size] * obstacle_linears)
        self._build_core(robot_out_size + rh_out_size + obstacle_out_size)

    def encode(self, obs: dict[str, Tensor]) -> Tensor:
        mask = obs["human_mask"].bool()
        robot, humans = obs["robot"].float(), obs["humans"].float()
        if self.subgoal_lookahead > 0:
            robot = torch.cat([robot[:, :2], obs["subgoal"].float(), robot[:, 4:]], dim=1)
        if self.egocentric:
            robot, humans = robot_frame(robot, humans)
        dtype = self.param_dtype
        robot, humans = robot.to(dtype), humans.to(dtype)
        if self.sum_padding:
            humans = humans.masked_fill(~mask[..., None], PADDING_VALUE)
        robot_emb = self.robot_embed(robot)
        v_r = self.robot_out(robot_emb)

        h = self.human_embed(humans)
        attn: dict[str, Tensor] = {}
        if self.hh_attention:
            h, w_hh = self.hh(h, h, mask)
            attn["hh"] = w_hh.detach()
        h = self.human_out(h)
        if self.rh_attention:
            scale = attention_score_scale(self.rh_temperature, h.shape[1], self.rh_size)
            v_h, w_rh = robot_human_attention(self.rh_key(robot_emb), h, self.rh_query,
                                              self.rh_value, mask, scale)
            attn["rh"] = w_rh.detach()
        elif self.sum_padding:
            v_h = h.sum(1)
        else:
            v_h = masked_sum(h, mask)
        v_rh = self.rh_out(v_h)

        pc = obs["point_cloud"].to(dtype) / self.point_cloud_scale
        v_o = self.obstacle_out(self.cnn(pc[:, None, :]))
        self._keep_attention(attn)
        return torch.cat([v_rh, v_r, v_o], dim=-1)
