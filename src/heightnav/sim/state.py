"""The batched simulator state (structure of arrays) and the scalar parameters.

Everything the step needs lives in two named tuples that numba kernels take whole:

* :class:`Params` - scalars derived once from a :class:`~heightnav.config.ScenarioConfig`.
* :class:`State` - arrays with a leading batch axis B. Agents for ORCA are the
  ``H = max humans`` humans followed by the robot at index ``H``; ``human_*`` views in
  :class:`~heightnav.sim.env.BatchedNavEnv` slice the first H.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..config import POINT_CLOUD_SOURCES, REPLAY_PATHS, ScenarioConfig

# outcome codes of an episode (``State.outcome``)
RUNNING, SUCCESS, COLLISION_HUMAN, COLLISION_OBSTACLE, COLLISION_WALL, TIMEOUT = range(6)
OUTCOME_NAMES = ("running", "success", "collision_human", "collision_obstacle",
                 "collision_wall", "timeout")

# fallbacks taken by world generation (``State.fallbacks`` columns)
FALLBACK_NAMES = ("obstacle_gap_relaxed", "obstacles_dropped", "robot_rule_dropped",
                  "robot_placement_failed", "humans_dropped", "human_goal_fallback",
                  "drift_move_failed", "unmapped_dropped")

# per-episode accumulators of the social / smoothness metrics (``State.social`` columns)
SOCIAL_NAMES = ("intrusion_steps", "personal_space_steps", "jerk_sum", "jerk_count",
                "rotation_sum", "start_heading_error", "prev_theta", "prev_ux", "prev_uy",
                "prev_ax", "prev_ay", "start_goal_dist", "reverse_steps",
                "contact_robot_speed", "contact_human_speed")
(SO_INTRUSION, SO_PERSONAL, SO_JERK, SO_JERK_N, SO_ROT, SO_HEAD0, SO_THETA, SO_UX, SO_UY,
 SO_AX, SO_AY, SO_D0, SO_REVERSE, SO_CONTACT_ROBOT, SO_CONTACT_HUMAN) = range(len(SOCIAL_NAMES))
INTRUSION_DIST = 0.25  # m between bodies: an intrusion
PERSONAL_SPACE_DIST = 0.5  # m between bodies: inside personal space

# reward terms (``State.reward_terms`` columns)
REWARD_TERMS = ("goal", "collision", "discomfort", "progress", "spin", "time", "reverse")


class Params(NamedTuple):
    time_step: float
    max_steps: int
    half: float  # half arena side
    # humans
    human_min: int
    human_max: int
    static_min: int
    static_max: int
    human_radius: float
    speed_min: float
    speed_max: float
    reactive_fraction: float
    sf_fraction: float
    sf_relaxation_time: float
    sf_agent_strength: float
    sf_agent_range: float
    sf_anisotropy: float
    sf_obstacle_strength: float
    sf_obstacle_range: float
    circle_radius: float
    circle_noise: float
    goal_tolerance: float
    stuck_window: int
    stuck_interval: int
    stuck_speed: float
    safety_margin: float
    robot_radius_scale: float
    freeze_unseen: float
    neighbor_dist: float
    max_neighbors: int
    time_horizon: float
    time_horizon_obst: float
    human_tries: int
    static_added: bool
    mirror_goal: bool
    static_on_circle: bool
    start_clearance: float
    static_start_clearance: float
    circle_goals: bool
    # obstacles
    obstacle_min: int
    obstacle_max: int
    size_mean: float
    size_std: float
    size_min: float
    size_max: float
    min_gap: float
    rotate: bool
    obstacle_tries: int
    corner_place: bool
    corner_lo: float
    corner_hi: float
    # robot
    robot_radius: float
    max_speed: float
    max_rotation: float
    forward_only: bool
    delta_speed: float
    delta_rotation: float
    goal_dist_min: float
    goal_dist_max: float
    min_crossed: int
    robot_tries: int
    start_box: float
    bicycle: bool
    diff_drive: bool
    wheel_radius: float
    wheel_speed_max: float
    wheel_noise: float
    start_delay: int
    track_width: float
    wheelbase: float
    max_steering: float
    command_delay: int
    # reward
    reference_reward: bool
    goal_reward: float
    collision_penalty: float
    goal_radius: float
    discomfort_dist: float
    potential_scale: float
    spin_scale: float
    spin_in_place: float
    time_penalty: float
    reverse_scale: float
    # sensing
    num_rays: int
    ray_range: float
    detect_half_fov: float  # radians
    detect_min: float
    detect_max: float
    occlusion: bool
    center_ray: bool
    pos_noise: float
    vel_noise: float
    circle_spacing: float
    # recorded people (humans.replay)
    replay: bool
    replay_path: int  # replay.PATH_* index
    replay_offset: float
    replay_clearance: float
    replay_free_steps: int
    replay_keep: float
    # the point cloud's source (sensors.point_cloud_source) and the LiDAR's imperfections
    pc_source: int  # POINT_CLOUD_SOURCES index
    lidar_noise: float
    lidar_dropout: float
    fused_tolerance: float
    # map drift (drift.*): the world differs from the robot's map
    drift: bool
    drift_moved: float
    drift_distance: float
    drift_rotation: float  # radians
    drift_removed: float
    drift_unmapped: int
    drift_size_min: float
    drift_size_max: float
    drift_on_path: bool
    drift_map_rects: bool
    drift_tries: int


def make_params(cfg: ScenarioConfig, robot: Any) -> Params:
    """The kernels' settings of a validated scenario; ``robot``: its
    :class:`~heightnav.sim.world.RobotLimits` (the one form the limits take)."""
    h, o, r, s, w, rw = cfg.humans, cfg.obstacles, cfg.robot, cfg.sensors, cfg.world, cfg.reward
    d = cfg.drift
    return Params(
        time_step=w.time_step, max_steps=w.max_steps, half=w.arena_size / 2,
        human_min=h.count_min, human_max=h.count_max, static_min=h.static_min,
        static_max=h.static_max, human_radius=h.radius, speed_min=h.pref_speed_min,
        speed_max=h.pref_speed_max, reactive_fraction=h.reactive_fraction,
        sf_fraction=h.social_force_fraction,
        sf_relaxation_time=h.social_force.relaxation_time,
        sf_agent_strength=h.social_force.agent_strength,
        sf_agent_range=h.social_force.agent_range, sf_anisotropy=h.social_force.anisotropy,
        sf_obstacle_strength=h.social_force.obstacle_strength,
        sf_obstacle_range=h.social_force.obstacle_range,
        circle_radius=h.circle_radius, circle_noise=h.circle_noise,
        goal_tolerance=h.goal_tolerance, stuck_window=h.stuck_window,
        stuck_interval=h.stuck_check_interval, stuck_speed=h.stuck_speed,
        safety_margin=h.safety_margin, robot_radius_scale=h.robot_radius_scale,
        freeze_unseen=h.freeze_unseen_within, neighbor_dist=h.neighbor_dist,
        max_neighbors=h.max_neighbors, time_horizon=h.time_horizon,
        time_horizon_obst=h.time_horizon_obst, human_tries=h.max_placement_tries,
        static_added=h.static_added, mirror_goal=h.mirror_goal,
        static_on_circle=h.static_on_circle, start_clearance=h.start_clearance,
        static_start_clearance=h.static_start_clearance, circle_goals=h.new_goal == "circle",
        obstacle_min=o.count_min, obstacle_max=o.count_max, size_mean=o.size_mean,
        size_std=o.size_std, size_min=o.size_min, size_max=o.size_max, min_gap=o.min_gap,
        rotate=o.rotate, obstacle_tries=o.max_placement_tries,
        corner_place=o.placement == "corner", corner_lo=float(o.corner_range[0]),
        corner_hi=float(o.corner_range[1]),
        robot_radius=robot.radius, max_speed=robot.max_speed, max_rotation=robot.max_rotation,
        forward_only=not robot.reverse,
        delta_speed=robot.delta_speed, delta_rotation=robot.delta_rotation,
        goal_dist_min=r.goal_dist_min, goal_dist_max=r.goal_dist_max,
        min_crossed=r.min_crossed_obstacles, robot_tries=r.max_placement_tries,
        start_box=cfg.start_goal_box,
        bicycle=r.kinematics == "bicycle", diff_drive=r.kinematics == "diff_drive",
        wheel_radius=r.wheel_radius, wheel_speed_max=r.wheel_speed_max,
        wheel_noise=r.wheel_noise_std,
        start_delay=r.start_delay_steps, track_width=r.track_width, wheelbase=r.wheelbase,
        max_steering=r.max_steering, command_delay=r.command_delay_steps,
        reference_reward=rw.variant == "reference", goal_reward=rw.goal_reward,
        collision_penalty=rw.collision_penalty, goal_radius=robot.goal_radius,
        discomfort_dist=rw.discomfort_dist, potential_scale=rw.potential_scale,
        spin_scale=rw.spin_scale, spin_in_place=rw.spin_in_place_penalty,
        time_penalty=rw.time_penalty, reverse_scale=rw.reverse_scale,
        num_rays=s.num_rays, ray_range=s.ray_range,
        detect_half_fov=math.radians(s.detection_fov) / 2, detect_min=s.detection_range_min,
        detect_max=s.detection_range_max, occlusion=s.occlusion,
        center_ray=s.detection_center_ray,
        pos_noise=s.position_noise_std, vel_noise=s.velocity_noise_std,
        circle_spacing=s.obstacle_circle_spacing,
        replay=h.replay.enabled,
        replay_path=REPLAY_PATHS.index(h.replay.robot_path),
        replay_offset=h.replay.path_offset, replay_clearance=h.replay.start_clearance,
        replay_free_steps=int(round(h.replay.start_free_time / w.time_step)),
        replay_keep=h.replay.keep_fraction,
        pc_source=POINT_CLOUD_SOURCES.index(s.point_cloud_source),
        lidar_noise=s.lidar_range_noise_std, lidar_dropout=s.lidar_dropout,
        fused_tolerance=s.fused_tolerance,
        drift=d.enabled, drift_moved=d.moved_fraction, drift_distance=d.move_distance,
        drift_rotation=math.radians(d.rotation), drift_removed=d.removed_fraction,
        drift_unmapped=d.unmapped_count, drift_size_min=float(d.unmapped_size[0]),
        drift_size_max=float(d.unmapped_size[1]),
        drift_on_path=d.unmapped_placement == "path", drift_map_rects=d.map_obstacles,
        drift_tries=d.max_tries,
    )


class State(NamedTuple):
    # ORCA agents: humans 0..H-1, robot at H
    pos: np.ndarray  # (B, A, 2)
    vel: np.ndarray  # (B, A, 2) world-frame velocity
    pref: np.ndarray  # (B, A, 2) preferred velocity
    radius: np.ndarray  # (B, A) ORCA radius = body radius + safety margin
    max_speed: np.ndarray  # (B, A)
    active: np.ndarray  # (B, A) bool: the agent exists in this episode
    compute: np.ndarray  # (B, A) bool: ORCA computes its velocity (dynamic humans)
    ignore: np.ndarray  # (B, A, A) bool: agent i does not react to agent j
    goal: np.ndarray  # (B, A, 2) goals (robot goal at index H)
    reactive: np.ndarray  # (B, A) bool
    social_force: np.ndarray  # (B, A) bool: walks by the social force model, not ORCA
    speed_hist: np.ndarray  # (B, H, W) recent speeds of humans
    # robot
    theta: np.ndarray  # (B,)
    v: np.ndarray  # (B,) commanded translational velocity
    w: np.ndarray  # (B,) commanded rotational velocity
    cmd_hist: np.ndarray  # (B, D+1, 2) commands waiting for the command delay D
    pose_hist: np.ndarray  # (B, K+1, 3) recent robot poses for the observation delay K
    exec_vw: np.ndarray  # (B, 2) executed (v, w) of the last step (after the robot model)
    # static geometry of the true world (collisions, people, LiDAR)
    rects: np.ndarray  # (B, O, 5) cx, cy, half_w, half_h, angle
    n_rects: np.ndarray  # (B,)
    verts: np.ndarray  # (B, V, 2)
    nxt: np.ndarray  # (B, V)
    prv: np.ndarray  # (B, V)
    vdir: np.ndarray  # (B, V, 2)
    convex: np.ndarray  # (B, V)
    n_verts: np.ndarray  # (B,)
    # the robot's map of it (the map point cloud, the obstacle observations, the
    # planners): the same geometry, except under drift (placement.build_static)
    map_rects: np.ndarray  # (B, Om, 5)
    n_map_rects: np.ndarray  # (B,)
    map_verts: np.ndarray  # (B, Vm, 2)
    map_nxt: np.ndarray  # (B, Vm)
    map_prv: np.ndarray  # (B, Vm)
    map_vdir: np.ndarray  # (B, Vm, 2)
    map_convex: np.ndarray  # (B, Vm)
    n_map_verts: np.ndarray  # (B,)
    # episode bookkeeping
    rng: np.ndarray  # (B,) uint64 stream
    extra_rng: np.ndarray  # (B,) uint64: what drift and the LiDAR's imperfections draw,
    # apart, so a seed keeps its obstacles, robot start/goal and people with them on
    seed: np.ndarray  # (B,) int64 episode seed
    step: np.ndarray  # (B,) steps taken
    outcome: np.ndarray  # (B,) int, RUNNING until the step that ends the episode
    prev_goal_dist: np.ndarray  # (B,)
    path_length: np.ndarray  # (B,)
    min_human_dist: np.ndarray  # (B,) smallest robot-human surface distance so far
    near_human_steps: np.ndarray  # (B,) steps with a human within discomfort_dist
    reward_terms: np.ndarray  # (B, len(REWARD_TERMS)) of the last step
    episode_return: np.ndarray  # (B,)
    fallbacks: np.ndarray  # (B, len(FALLBACK_NAMES)) counts of this episode
    social: np.ndarray  # (B, len(SOCIAL_NAMES)) metric accumulators of this episode
    circle_world: np.ndarray  # (B, C, 2) obstacle circles (world frame; C = 0 when off)
    n_circle_world: np.ndarray  # (B,)
    replay_row: np.ndarray  # (B,) int: table row of step 0 (humans.replay)
    replay_keep: np.ndarray  # (B, H) bool: the table slots in this episode (keep_fraction)


def allocate_state(world: Any, n_envs: int) -> State:
    """Zeroed arrays of ``n_envs`` envs of a :class:`~heightnav.sim.world.World`."""
    cfg = world.cfg
    n_h = world.human_capacity
    n_a = n_h + 1
    n_o = world.max_world_obstacles
    n_v = 4 * n_o + 4
    n_om = world.max_obstacles
    n_vm = 4 * n_om + 4
    b = n_envs
    return State(
        pos=np.zeros((b, n_a, 2)), vel=np.zeros((b, n_a, 2)), pref=np.zeros((b, n_a, 2)),
        radius=np.zeros((b, n_a)), max_speed=np.zeros((b, n_a)),
        active=np.zeros((b, n_a), np.bool_), compute=np.zeros((b, n_a), np.bool_),
        ignore=np.zeros((b, n_a, n_a), np.bool_), goal=np.zeros((b, n_a, 2)),
        reactive=np.zeros((b, n_a), np.bool_),
        social_force=np.zeros((b, n_a), np.bool_),
        speed_hist=np.zeros((b, n_h, cfg.humans.stuck_window)),
        theta=np.zeros(b), v=np.zeros(b), w=np.zeros(b),
        cmd_hist=np.zeros((b, cfg.robot.command_delay_steps + 1, 2)),
        pose_hist=np.zeros((b, cfg.robot.observation_delay_steps + 1, 3)),
        exec_vw=np.zeros((b, 2)),
        rects=np.zeros((b, n_o, 5)), n_rects=np.zeros(b, np.int64),
        verts=np.zeros((b, n_v, 2)), nxt=np.zeros((b, n_v), np.int64),
        prv=np.zeros((b, n_v), np.int64), vdir=np.zeros((b, n_v, 2)),
        convex=np.zeros((b, n_v), np.bool_), n_verts=np.zeros(b, np.int64),
        map_rects=np.zeros((b, n_om, 5)), n_map_rects=np.zeros(b, np.int64),
        map_verts=np.zeros((b, n_vm, 2)), map_nxt=np.zeros((b, n_vm), np.int64),
        map_prv=np.zeros((b, n_vm), np.int64), map_vdir=np.zeros((b, n_vm, 2)),
        map_convex=np.zeros((b, n_vm), np.bool_), n_map_verts=np.zeros(b, np.int64),
        rng=np.zeros(b, np.uint64), extra_rng=np.zeros(b, np.uint64),
        seed=np.zeros(b, np.int64), step=np.zeros(b, np.int64),
        outcome=np.zeros(b, np.int64), prev_goal_dist=np.zeros(b), path_length=np.zeros(b),
        min_human_dist=np.full(b, np.inf), near_human_steps=np.zeros(b, np.int64),
        reward_terms=np.zeros((b, len(REWARD_TERMS))), episode_return=np.zeros(b),
        fallbacks=np.zeros((b, len(FALLBACK_NAMES)), np.int64),
        social=np.zeros((b, len(SOCIAL_NAMES))),
        circle_world=np.zeros((b, world.max_obstacle_circles if cfg.sensors.obstacle_circles
                               else 0, 2)),
        n_circle_world=np.zeros(b, np.int64),
        replay_row=np.zeros(b, np.int64),
        replay_keep=np.zeros((b, n_h), np.bool_),
    )
