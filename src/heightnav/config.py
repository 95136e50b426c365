"""Typed configuration of a heightnav scenario.

Every setting of the simulator is a documented dataclass field. A scenario is
loaded from YAML (``scenarios/*.yaml`` or any path), optionally overridden with
``section.field=value`` strings, and validated at load time: a bad value fails
with a :class:`ConfigError` that names the field and the value.

Defaults are the world that produced the HEIGHT paper's Table II: its training
distribution (Sec. III, V-A) as the authors' simulator (CrowdNav_HEIGHT) draws it, with
its TurtleBot 2 wheel model. Every choice where heightnav once differed is a field with
the reference's value as default; ``docs/fidelity.md`` lists each with the setting that
restores the other choice.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

SCENARIO_DIR = Path(__file__).parent / "scenarios"


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the field and value."""


@dataclass
class WorldConfig:
    arena_size: float = 12.0
    """Side of the square arena in metres; walls at +-arena_size/2."""
    time_step: float = 0.1
    """Simulation and control period in seconds."""
    max_steps: int = 491
    """Episode limit in steps (491 = 49.1 s in the paper); then the episode times out."""


@dataclass
class SocialForceConfig:
    """Social-force humans (``heightnav.sim.social_force``): Helbing and Molnar's values
    (Phys. Rev. E 51, 4282, 1995: V0 = 2.1 m^2/s^2, sigma = 0.3 m, U0 = 10 m^2/s^2,
    R = 0.2 m, tau = 0.5 s, c = 0.5) in the circular, exponential-force form of Helbing,
    Farkas and Vicsek (2000), per unit mass: strength = V0 / sigma, range = sigma."""

    relaxation_time: float = 0.5
    """tau (s): how fast a human returns to its preferred velocity."""
    agent_strength: float = 7.0
    """A (m/s^2): repulsion from another agent whose body touches this one's."""
    agent_range: float = 0.3
    """B (m): the distance over which that repulsion falls by e."""
    anisotropy: float = 0.5
    """lambda in [0, 1]: the weight of an agent straight behind (1: as much as ahead)."""
    obstacle_strength: float = 50.0
    """Repulsion (m/s^2) from an obstacle or wall touching the body (U0 / R)."""
    obstacle_range: float = 0.2
    """Its decay distance (m)."""


REPLAY_PATHS = ("across", "along", "any")
"""``humans.replay.robot_path`` values, in the order of ``sim.replay.PATH_*``."""
POINT_CLOUD_SOURCES = ("map", "lidar", "fused")
"""``sensors.point_cloud_source`` values (the kernels take the index)."""


@dataclass
class ReplayConfig:
    """Recorded crowds (``humans.replay``): people who walk exactly as a recording has
    them (:mod:`heightnav.crowds`), instead of simulated humans. The arena is a virtual
    square of ``world.arena_size`` around the middle of each recording (the median of
    its positions); a person is in the episode while inside it, so people appear and
    vanish at its walls as the recording has them walk in and out. Replayed people do
    not react to anybody (they were filmed without a robot). An episode draws a scene,
    a start time (the episode fits in the recording) and the robot's start and goal
    (``robot.goal_dist_min..max`` apart) from its seed."""

    scenes: list[str] = field(default_factory=list)
    """Shipped recordings by name (``heightnav.crowds.shipped_scenes``: eth, hotel, univ,
    univ3, zara1, zara2); each episode draws one of ``scenes`` and ``files`` uniformly.
    Both empty: no replay (simulated humans)."""
    files: dict[str, float] = field(default_factory=dict)
    """Your own recordings: path (``frame ped_id x y`` rows, metres; relative to the
    scenario file) -> frames per second of its frame numbers."""
    window: list[float] = field(default_factory=lambda: [0.0, 1.0])
    """The part of every recording episodes are cut from, as fractions of its length:
    e.g. [0, 0.7] for training and [0.7, 1] for testing keeps the test minutes unseen."""
    playback_rate: float = 1.0
    """Recorded seconds per simulated second: 1 plays people at their real speed, 0.5 at
    half (every velocity halves, paths stay the same)."""
    robot_path: str = "across"
    """Direction of the robot's start-goal line: 'across' the scene's main walking
    direction (the principal axis of its recorded velocities), 'along' it, or 'any'."""
    path_offset: float = 2.0
    """The start-goal line passes the arena's centre at up to this distance (m), drawn
    uniformly, sideways of its direction."""
    start_clearance: float = 0.3
    """Nobody comes closer than this to the robot's start (m, between bodies) during its
    first ``start_free_time`` seconds; a window and path where somebody does are redrawn
    (up to ``robot.max_placement_tries`` times, then counted as robot_placement_failed)."""
    start_free_time: float = 1.0
    """See ``start_clearance`` (s)."""
    keep_fraction: float = 1.0
    """Share of the recorded people in an episode: each slot of the table (a sequence of
    people, one after another) is kept with this probability, drawn from the episode's
    seed; below 1 a thinner crowd on the recorded paths (e.g. a training world from a
    dense recording). 1 draws nothing."""

    @property
    def enabled(self) -> bool:
        return bool(self.scenes or self.files)


@dataclass
class HumanConfig:
    count_min: int = 5
    """Minimum number of humans in an episode: dynamic + static, or dynamic only when
    ``static_added``."""
    count_max: int = 9
    """Maximum number of humans in an episode (see ``count_min``)."""
    static_min: int = 0
    """Minimum number of static humans (among ``count_*``, or on top with ``static_added``)."""
    static_max: int = 2
    """Maximum number of static humans."""
    static_added: bool = True
    """True: the static humans come on top of count_min..count_max dynamic ones, as the
    reference draws them (7+-2 dynamic plus 1+-1 static, ``config.py:110-115``); False:
    they are counted among count_min..count_max."""
    radius: float = 0.3
    """The one body radius of a human: used by ORCA, collisions, sensing and rendering."""
    pref_speed_min: float = 0.4
    """Lower bound of a dynamic human's preferred speed (m/s)."""
    pref_speed_max: float = 0.6
    """Upper bound of a dynamic human's preferred speed (m/s)."""
    reactive_fraction: float = 0.2
    """Probability that a dynamic human sees the robot as an ORCA agent."""
    circle_radius: float = 4.0
    """Radius of the circle-crossing circle on which dynamic humans start (m)."""
    circle_noise: float = 2.0
    """Uniform noise (+-m, per axis) added to start positions on the circle (reference 2 m,
    ``crowd_sim_var_human.py:230-237``)."""
    mirror_goal: bool = True
    """True: a dynamic human's first goal is exactly -start (reference); False: the
    opposite circle point with its own noise."""
    static_on_circle: bool = True
    """True: static humans stand on the crossing circle (with circle_noise), as in the
    reference; False: anywhere free."""
    start_clearance: float = 3.0
    """Minimum distance from a dynamic human's start to the robot's start (m); reference 3.
    Bodies always keep at least 0.3 m between surfaces. Not used with map.human_regions."""
    static_start_clearance: float = 1.5
    """Minimum distance from a static human to the robot's start (m); reference 1.5."""
    new_goal: str = "circle"
    """Goal a dynamic human gets on arrival or when stuck: 'uniform' (anywhere free) or
    'circle' (a random circle point plus U(0, circle_noise) per axis, the reference's rule,
    ``crowd_sim_tb2.py:1061-1083``)."""
    goal_tolerance: float = 0.3
    """A dynamic human closer than this to its goal gets a new random goal."""
    stuck_window: int = 20
    """Number of recent steps over which a human's mean speed is measured."""
    stuck_check_interval: int = 10
    """Every this many steps, humans slower than stuck_speed get a new goal."""
    stuck_speed: float = 0.1
    """Mean speed (m/s) below which a human counts as stuck."""
    safety_margin: float = 0.1
    """Extra radius ORCA plans with (m); collisions use ``radius`` alone. May be negative
    (a crowd that plans narrower than its bodies, as ``heightnav calibrate`` fits) while
    every planning radius stays > 0."""
    neighbor_dist: float = 10.0
    """ORCA neighbour distance (m)."""
    max_neighbors: int = 10
    """ORCA maximum number of agent neighbours."""
    time_horizon: float = 5.0
    """ORCA time horizon for other agents (s)."""
    time_horizon_obst: float = 5.0
    """ORCA time horizon for obstacles (s)."""
    max_placement_tries: int = 100
    """Tries to place one human without overlap before the fallback is used and counted."""
    robot_radius_scale: float = 1.0
    """Reactive humans avoid the robot as if its radius were this many times its own (ORCA
    only; collisions use the real radius). The authors' Jackal: 2 (branch ``jackal``,
    ``crowd_sim.py`` near line 1143). 1: the TurtleBot."""
    freeze_unseen_within: float = 0.0
    """> 0: a dynamic human outside the robot's detection field of view or range, whose
    body is closer to the robot's than this (m, surface to surface), stands still for the
    step, so a person the camera cannot see does not walk into the robot from behind. The
    authors' Jackal: 0.4 (branch ``jackal``, ``crowd_sim.py`` near lines 1101-1117; their
    visibility is the camera's ray test, here the field of view and range without
    occlusion). 0: off."""
    social_force_fraction: float = 0.0
    """Probability that a dynamic human walks by the social force model instead of ORCA
    (drawn per human at reset; 0: everyone ORCA, as in the paper)."""
    social_force: SocialForceConfig = field(default_factory=SocialForceConfig)
    """Parameters of the social-force humans."""
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    """Recorded people instead of simulated ones (off by default)."""


@dataclass
class ObstacleConfig:
    count_min: int = 8
    """Minimum number of rectangular obstacles."""
    count_max: int = 12
    """Maximum number of rectangular obstacles."""
    size_mean: float = 1.0
    """Mean of the normal distribution of rectangle width and length (m)."""
    size_std: float = 0.6
    """Standard deviation of rectangle width and length (m)."""
    size_min: float = 0.1
    """Width and length are clipped to at least this (m)."""
    size_max: float = 5.0
    """Width and length are clipped to at most this (m)."""
    min_gap: float = 1.0
    """Wanted free gap between obstacles (m); halved after failed tries (counted)."""
    placement: str = "corner"
    """'inside': centres uniform with the rectangle fully inside the arena; 'corner': the
    lower-left corner uniform in corner_range per axis (reference, ``crowd_sim.py:501``),
    so obstacles bunch towards the centre and may reach past the walls."""
    corner_range: list[float] = field(default_factory=lambda: [-5.5, 3.5])
    """[low, high] of the lower-left corner with placement 'corner' (m)."""
    rotate: bool = False
    """Rotate rectangles uniformly; the reference keeps them axis-aligned."""
    max_placement_tries: int = 50
    """Tries per obstacle at one gap before the gap is relaxed."""


@dataclass
class RobotConfig:
    radius: float = 0.2
    """Robot body radius (m)."""
    max_speed: float = 0.5
    """Translational speed limit |v| (m/s)."""
    reverse: bool = True
    """The robot may drive backwards (v down to -max_speed); False: v in [0, max_speed]
    (DRL-VO's forward-only robot)."""
    max_rotation: float = 1.0
    """Rotational speed limit |w| (rad/s)."""
    delta_speed: float = 0.05
    """Change of v per step of one action (m/s); actions give -d, 0, +d."""
    delta_rotation: float = 0.1
    """Change of w per step of one action (rad/s); actions give -d, 0, +d."""
    goal_dist_min: float = 5.0
    """Minimum start-goal distance (m)."""
    goal_dist_max: float = 6.0
    """Maximum start-goal distance (m)."""
    start_goal_box: float = 4.0
    """> 0: start and goal are each uniform in [-start_goal_box, start_goal_box]^2 and
    redrawn until goal_dist_min..max apart (reference 4 m, ``config.py:384-389``; kept
    inside a smaller arena; map start regions take precedence); 0: the start anywhere
    free and the goal in a random direction."""
    min_crossed_obstacles: int = 0
    """Wanted number of obstacles the start-goal segment crosses. The reference asks for
    4 but, after 100 failed tries, sets the requirement to min(0, k - 1) = 0
    (``crowd_sim_var_human.py:91-97,121``): in effect it never applies, hence 0 here. When
    > 0 the best of max_placement_tries pairs is kept and a miss is counted."""
    max_placement_tries: int = 200
    """Tries to place start and goal before falling back (counted)."""
    kinematics: str = "diff_drive"
    """How the commanded (v, w) becomes motion: 'unicycle' (ideal: executed = commanded),
    'diff_drive' (two wheels: each wheel's speed clipped to wheel_speed_max, then wheel
    noise; the TurtleBot 2 of the reference, ``crowd_sim_tb2.py:857-866``) or 'bicycle'
    (car-like sim2real variant)."""
    wheel_radius: float = 0.035
    """diff_drive: wheel radius (m); TurtleBot 2 (Kobuki) 0.035."""
    wheel_speed_max: float = 11.5
    """diff_drive: each wheel's speed limit (rad/s); the reference's 11.5 gives
    |v| + track_width/2 * |w| <= 0.4025 m/s. 0: no limit."""
    wheel_noise_std: float = 0.15
    """Std of per-wheel speed noise (rad/s, added after the clip; reference 0.15, i.e.
    ~0.005 m/s at the wheel rim). Used by 'unicycle' and 'diff_drive'."""
    start_delay_steps: int = 2
    """Steps at the episode start during which the robot outputs zero velocity (reference 2)."""
    track_width: float = 0.23
    """Distance between the wheels (m): the wheel model and the wheel noise."""
    wheelbase: float = 0.42
    """Bicycle model: wheelbase (m)."""
    max_steering: float = 0.6
    """Bicycle model: steering angle limit (rad)."""
    command_delay_steps: int = 1
    """Steps between a command and its effect (every kinematics; the reference's PyBullet
    motors and pose read-out make the motion trail the command by one step)."""
    observation_delay_steps: int = 0
    """The robot's pose in the observation (and the frame of humans and rays) is this many
    steps old. The reference's is 1, but it also checks collisions on that old pose, so
    the whole loop there equals command_delay_steps=1 with no observation delay."""


@dataclass
class SensorConfig:
    num_rays: int = 180
    """Rays of the obstacle point cloud (360 deg / 180 = 2 deg)."""
    ray_range: float = 25.0
    """Maximum ray length (m); a ray that hits nothing reports this range."""
    detection_fov: float = 360.0
    """Human detection field of view (deg), centred on the robot heading."""
    detection_range_min: float = 0.0
    """Humans closer than this are not detected (m)."""
    detection_range_max: float = 25.0
    """Humans farther than this are not detected (m)."""
    occlusion: bool = True
    """A human is detected only if some ray from the robot hits it first."""
    detection_center_ray: bool = False
    """With occlusion: a human no scan ray hits first still counts as detected when the
    ray towards its centre reaches it first (easier than the reference, which uses the
    scan rays alone, ``crowd_sim_tb2.py:79-82,415-434``)."""
    max_humans: int = 0
    """Size of the observed human set; 0 means every human an episode can hold
    (``human_capacity``). A smaller set keeps the nearest ``max_humans`` detected humans,
    as a tracker with a track limit does: the networks' cost then follows the cap, not
    the crowd, and worlds with different crowd sizes share one observation shape (a
    training mix, ``TrainConfig.mix``)."""
    position_noise_std: float = 0.0
    """Gaussian noise on observed human positions (m)."""
    velocity_noise_std: float = 0.0
    """Gaussian noise on observed human velocities (m/s)."""
    lidar_with_humans: bool = False
    """Also compute a lidar scan that includes humans (A*+CNN, DRL-VO)."""
    obstacle_circles: bool = False
    """Also compute obstacles as small circles (``dsrnn_circles``, DS-RNN as the paper's
    text describes it)."""
    obstacle_circle_spacing: float = 0.4
    """Spacing of those circles along rectangle edges (m)."""
    max_obstacle_circles: int = 0
    """Padded number of obstacle circles; 0 derives it from obstacle size bounds."""
    obstacle_vertices: bool = False
    """Also return each obstacle rectangle's 4 corners relative to the robot (DS-RNN as
    the authors ran it, ``dsrnn_obs_vertex``)."""
    obstacle_edges: bool = False
    """Also return obstacle edges as segments relative to the robot (ORCA planner)."""
    occupancy_grid: bool = False
    """Also compute a robot-centred human occupancy grid (DRL-VO)."""
    grid_size: int = 32
    """Cells per side of the occupancy grid."""
    grid_resolution: float = 0.25
    """Cell side of the occupancy grid (m)."""
    grid_velocity: bool = False
    """The occupancy grid also holds each detected person's velocity in the cells it
    covers (robot frame, m/s): ``human_grid`` becomes (3, G, G) = occupancy, forward and
    left velocity (DRL-VO's pedestrian kinematic map). Needs ``occupancy_grid``."""
    point_cloud_source: str = "map"
    """What ``point_cloud`` holds. 'map': rays cast on the robot's map (the paper's
    "artificial" point cloud). 'lidar': rays cast on the true world with the people in
    it, as a 2D LiDAR returns them (``lidar_range_noise_std``, ``lidar_dropout``), the
    returns on detected people removed (read ``ray_range``, as the ROS node's scan filter
    does). 'fused': per ray the map's range, or the scan's where the scan returns
    something more than ``fused_tolerance`` closer (an obstacle the map lacks)."""
    lidar_range_noise_std: float = 0.0
    """Gaussian noise on every LiDAR return of the 'lidar' and 'fused' sources (m)."""
    lidar_dropout: float = 0.0
    """Probability that a ray of the 'lidar' and 'fused' sources returns nothing."""
    fused_tolerance: float = 0.1
    """'fused': how much closer than the map a scan return must be to be believed (m)."""


@dataclass
class RewardConfig:
    variant: str = "paper"
    """'paper' (eq. 1-3) or 'reference' (the authors' code: progress 2x clipped to
    +-0.1, discomfort for humans only)."""
    reverse_scale: float = 0.1
    """Reversing penalty -reverse_scale * |v| on every step with commanded v < 0 (reference
    0.1, ``config.py:364-365``: the authors trained with it; without it a policy learns to
    drive backwards). 0: the paper's terms alone."""
    goal_reward: float = 20.0
    """Reward on reaching the goal."""
    collision_penalty: float = -20.0
    """Reward on a collision."""
    goal_radius: float = 0.3
    """Success when the goal is closer than this (m); the reference's 0.3
    (``crowd_sim.py:83``); 0 means the robot radius (the paper's text)."""
    discomfort_dist: float = 0.25
    """Distance under which closeness to humans/obstacles is penalized (m)."""
    potential_scale: float = 4.0
    """Factor on the progress term d_goal(t-1) - d_goal(t)."""
    spin_scale: float = 0.05
    """Factor on the spinning penalty -w^2."""
    spin_in_place_penalty: float = 0.0
    """> 0: on steps whose commanded v is 0 while w is not, the spin term is this penalty
    instead (-spin_in_place_penalty): a skid-steer robot should not turn on the spot. The
    authors' Jackal: 0.5 (branch ``jackal``, ``crowd_sim_var_human.py`` near line 499,
    which tests v == 0 exactly; here |v| < 1e-9, as accumulated deltas can leave 1e-17).
    0: off (the TurtleBot)."""
    time_penalty: float = 0.025
    """Constant penalty per step."""
    waypoint_reward: float = 0.0
    """Reward for each A* waypoint (the ``waypoints`` input, ``astar_cnn``) the robot
    reaches: within two robot radii, the waypoint nearer the goal than the robot, once per
    waypoint and episode. The authors' A*+CNN: 1 (``crowd_sim_tb2_obs_hierarchy.py``
    ``calc_reward``; the paper text calls it a heading-direction reward). 0: off. Only a
    policy that reads the waypoints gets it."""
    vo_heading_reward: float = 0.0
    """Weight of DRL-VO's heading reward (Xie and Dames; theirs 0.6): each step,
    weight * (pi/6 - |d|), d the direction nearest the pure-pursuit sub-goal that leaves
    every detected person's velocity obstacle (:mod:`heightnav.policies.vo_heading`). 0:
    off. Only a policy that reads the sub-goal (``drl_vo``) gets it."""


@dataclass
class MapConfig:
    file: str = ""
    """'' (the random arena of the paper), a shipped map's name (``hallway``, ``lounge``)
    or a path to a map_server YAML (image + resolution + origin), relative to the scenario
    file. With a map, the arena is the map padded to a square and ``world.arena_size`` is
    derived from it."""
    min_blob_cells: int = 0
    """Clean-up: occupied blobs (8-connected) with fewer cells are dropped as specks."""
    robot_start_regions: list[list[float]] = field(default_factory=list)
    """Boxes ``[x_min, y_min, x_max, y_max]`` (map frame, m) the robot starts in; empty:
    anywhere free."""
    robot_goal_regions: list[list[float]] = field(default_factory=list)
    """Boxes the robot's goal is drawn from; empty: at goal_dist_min..max from the start."""
    human_regions: list[list[float]] = field(default_factory=list)
    """Boxes humans start in and walk between (each new goal: a point in one of them);
    empty: circle crossing and uniform goals as in the random arena."""


@dataclass
class DriftConfig:
    """How the true world differs from the robot's map, drawn per episode (all zero: they
    are the same, as in the paper). Collisions, people and LiDAR use the world; the map
    point cloud, the obstacle observations and the planners use the map."""

    moved_fraction: float = 0.0
    """Each drifting obstacle is moved in the world (not in the map) with this
    probability."""
    move_distance: float = 0.5
    """How far a moved obstacle's centre goes (m), in a uniformly drawn direction."""
    rotation: float = 0.0
    """A moved obstacle also turns by up to +- this (deg, uniform)."""
    removed_fraction: float = 0.0
    """Each drifting obstacle not moved is removed from the world, but kept in the map,
    with this probability (``moved_fraction + removed_fraction <= 1``)."""
    unmapped_count: int = 0
    """Obstacles in the world that the map lacks (a chair, a cart)."""
    unmapped_size: list[float] = field(default_factory=lambda: [0.4, 0.8])
    """[min, max] of an unmapped obstacle's width and length (m), uniform."""
    unmapped_placement: str = "random"
    """'random': anywhere free in the arena; 'path': across the straight line from the
    robot's start to its goal, 30-70% of the way along it."""
    map_obstacles: bool = False
    """Let the map file's rectangles drift too, except those reaching the arena's edge
    (the outer walls; inner walls and furniture alike drift); otherwise only the randomly
    placed obstacles drift."""
    max_tries: int = 20
    """Tries per moved or unmapped obstacle; after them a moved one stays where the map
    has it and an unmapped one is left out (both counted as fallbacks)."""

    @property
    def enabled(self) -> bool:
        """The world and the map can differ."""
        return self.moved_fraction > 0 or self.removed_fraction > 0 or self.unmapped_count > 0


@dataclass
class ScenarioConfig:
    name: str = "train"
    """Name of the scenario."""
    world: WorldConfig = field(default_factory=WorldConfig)
    humans: HumanConfig = field(default_factory=HumanConfig)
    obstacles: ObstacleConfig = field(default_factory=ObstacleConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    map: MapConfig = field(default_factory=MapConfig)
    drift: DriftConfig = field(default_factory=DriftConfig)
    robot_model: str = ""
    """A robot preset (see ``ROBOT_MODELS``): its values fill every field the scenario and
    the overrides leave unset. '' : none (the fields as written; the defaults are the
    TurtleBot 2 of the paper's tables)."""

    # ---- derived sizes (not settings) -------------------------------------------------
    @property
    def start_goal_box(self) -> float:
        """Half side of the robot's start/goal box, kept inside the arena (0: off)."""
        if self.robot.start_goal_box <= 0:
            return 0.0
        return min(self.robot.start_goal_box, self.world.arena_size / 2 - self.robot.radius - 0.05)

    @property
    def goal_radius(self) -> float:
        return self.reward.goal_radius or self.robot.radius

    def validate(self) -> ScenarioConfig:
        _validate(self)
        return self

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ScenarioConfig:
        """A validated scenario from a nested dict (``to_dict`` output: a checkpoint's or
        an exported graph's stored scenario); unknown fields fail, naming the field."""
        return _from_dict(cls, data, "").validate()

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))


# ---- sizes derived from the settings and what the world builds from them
# (heightnav.sim.world.compile_world computes each once; validation uses them too)


def human_capacity(cfg: ScenarioConfig, replay: Any) -> int:
    """Most humans (dynamic + static) an episode can hold; ``replay``: the scenario's
    replay table (``crowds.table.scenario_replay``)."""
    h = cfg.humans
    if h.replay.enabled:  # the most recorded people inside the arena at once
        return int(replay.xy.shape[1])
    return h.count_max + (h.static_max if h.static_added else 0)


def max_obstacles(cfg: ScenarioConfig, layout: Any) -> int:
    """Rectangles the robot's map of an episode can hold: the map file's (``layout``)
    plus the random ones."""
    return len(layout.rects) + cfg.obstacles.count_max


def max_world_obstacles(cfg: ScenarioConfig, layout: Any) -> int:
    """Rectangles the true world of an episode can hold: the map's plus the unmapped
    ones (``drift.unmapped_count``)."""
    return max_obstacles(cfg, layout) + cfg.drift.unmapped_count


def max_obstacle_circles(cfg: ScenarioConfig, layout: Any) -> int:
    """Padded size of the obstacle-circle observation (``sensors.max_obstacle_circles``,
    or enough for every rectangle's perimeter at the circle spacing)."""
    if cfg.sensors.max_obstacle_circles:
        return cfg.sensors.max_obstacle_circles
    spacing = cfg.sensors.obstacle_circle_spacing
    per_side = math.ceil(cfg.obstacles.size_max / spacing) + 1
    fixed = sum(2 * (math.ceil(2 * r[2] / spacing) + math.ceil(2 * r[3] / spacing))
                for r in layout.rects)
    return cfg.obstacles.count_max * 4 * per_side + fixed


# Robot presets (``robot_model``). Every value with its source in the authors' code
# (github.com/Shuijing725/CrowdNav_HEIGHT); fields not listed keep their defaults.
ROBOT_MODELS: dict[str, dict[str, Any]] = {
    # Clearpath Jackal with a ZED 2i camera, as the branch ``jackal`` simulates it
    "jackal": {
        # config.py (main) lines 351-354: robots other than the TurtleBot are 0.3 m
        "robot.radius": 0.3,
        # crowd_sim_tb2.py (jackal) ~1057: v, w applied directly (no wheel clip, no
        # noise), after the command queue; the heading turns by w dt, the position moves
        # along the new heading (here: the exact arc; they differ by < 1 mm per step)
        "robot.kinematics": "unicycle",
        "robot.wheel_noise_std": 0.0,
        # ~975-990: the TurtleBot's 2-step start delay is commented out for the Jackal;
        # the queue (deque maxlen 3, zeros first, append then read the front) returns
        # the command of two steps earlier: the code's comment says "3 steps ago", the
        # queue gives 2 (tests/test_jackal.py hand-computes the sequence)
        "robot.start_delay_steps": 0,
        "robot.command_delay_steps": 2,
        # ~186-199: one action changes w by acc_w_max * dt, "0.5 rad/s^2 ... to reduce
        # slippage and wheel damage to jackal": 0.05 rad/s per 0.1 s step. acc_v_max is
        # not in the public branch (its config is not committed): 0.5 m/s^2 is assumed,
        # the TurtleBot's 0.05 m/s per step
        "robot.delta_rotation": 0.05,
        "robot.delta_speed": 0.05,
        # crowd_sim_var_human.py (jackal) ~499: spinning in place costs 0.5 per step
        "reward.spin_in_place_penalty": 0.5,
        # crowd_sim.py (jackal) ~1101-1117 and ~1143: unseen people near the robot stop;
        # reactive people avoid the robot as if it were twice its size
        "humans.freeze_unseen_within": 0.4,
        "humans.robot_radius_scale": 2.0,
        # people are detected by the camera only: the ZED 2i's 110 degree horizontal field
        # of view (Stereolabs datasheet; the branch's camera config is not committed)
        "sensors.detection_fov": 110.0,
    },
}


def _apply_robot_model(data: dict[str, Any], keep: set[str] | None = None) -> None:
    """Fill the preset's values under what ``data`` sets itself; with ``keep`` (the
    data is a complete config whose robot_model an override changed), the preset
    replaces every value except the overridden ones in ``keep``."""
    model = data.get("robot_model") or ""
    if not model:
        return
    if model not in ROBOT_MODELS:
        raise ConfigError(f"robot_model={model!r}: unknown (known: {', '.join(ROBOT_MODELS)})")
    for key, value in ROBOT_MODELS[model].items():
        section, name = key.split(".")
        node = data.setdefault(section, {})
        if not isinstance(node, dict):
            continue
        if keep is None:
            node.setdefault(name, value)
        elif key not in keep:
            node[name] = value


def _override_keys(overrides: dict[str, Any] | list[str] | None) -> set[str]:
    if not overrides:
        return set()
    if isinstance(overrides, (list, tuple)):
        return {".".join(_parse_override(o)[0]) for o in overrides}
    return set(overrides)


def default_config() -> ScenarioConfig:
    """The training distribution with the paper's settings."""
    return ScenarioConfig()


# ---------------------------------------------------------------------------------------
# loading


def _from_dict(cls: type, data: dict[str, Any], prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{prefix or 'scenario'}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if key not in fields:
            raise ConfigError(f"{name}: unknown key (known: {', '.join(fields)})")
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            kwargs[key] = _from_dict(hint, value, f"{name}.")
        else:
            kwargs[key] = _coerce(hint, value, name)
    return cls(**kwargs)


def _coerce(hint: Any, value: Any, name: str) -> Any:
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"{name}: expected true/false, got {value!r}")
    if hint in (int, float) and isinstance(value, str):
        # YAML 1.1 reads 2e7 or 1e-4 (no dot) as strings: numbers all the same
        try:
            value = float(value)
        except ValueError:
            kind = "an integer" if hint is int else "a number"
            raise ConfigError(f"{name}: expected {kind}, got {value!r}") from None
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{name}: expected an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{name}: {value} is not allowed (numbers must be finite)")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {value!r}")
        return value
    origin = typing.get_origin(hint)
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name}: expected a list, got {value!r}")
        (item,) = typing.get_args(hint) or (Any,)
        return [v if item is Any else _coerce(item, v, f"{name}[{i}]")
                for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{name}: expected a mapping, got {value!r}")
        return dict(value)
    raise ConfigError(f"{name}: unsupported type {hint}")


def _parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected section.field=value")
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as err:
        raise ConfigError(f"override {text!r}: the value is not valid YAML ({err})") from None
    return key.strip().split("."), value


def _apply_overrides(data: dict[str, Any], overrides: dict[str, Any] | list[str] | None) -> None:
    if not overrides:
        return
    items = (
        [_parse_override(o) for o in overrides]
        if isinstance(overrides, (list, tuple))
        else [(k.split("."), v) for k, v in overrides.items()]
    )
    for path, value in items:
        node = data
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"override {'.'.join(path)}: {part} is not a section")
        node[path[-1]] = value


def read_yaml_mapping(path: Path, what: str, expected: str = "a mapping") -> dict[str, Any]:
    """The top-level mapping of a YAML file; a missing file, invalid YAML or another top
    level fails with a ConfigError naming ``what`` and the path."""
    if not path.exists():
        raise ConfigError(f"{what} {str(path)!r}: does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"{what} {str(path)!r}: invalid YAML: {err}") from None
    if data is None or data == {}:
        # an empty file would silently be the defaults, which is rarely what was meant
        raise ConfigError(f"{what} {str(path)!r}: is empty; write the settings that "
                          "differ from the defaults (a shipped name gives those)")
    if not isinstance(data, dict):
        raise ConfigError(f"{what} {str(path)!r}: expected {expected} at the top level, "
                          f"got {type(data).__name__}")
    return data


def scenario_names() -> list[str]:
    """Names of the scenarios shipped with heightnav."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(
    name_or_path: str | Path | ScenarioConfig = "train",
    overrides: dict[str, Any] | list[str] | None = None,
) -> ScenarioConfig:
    """Load a shipped scenario by name or a YAML file by path, apply overrides, validate.

    ``overrides`` is a mapping ``{"humans.count_max": 12}`` or a list of
    ``"humans.count_max=12"`` strings.
    """
    base_dir: Path | None = None
    if isinstance(name_or_path, ScenarioConfig):
        data = name_or_path.to_dict()
    else:  # a name or a path
        path = Path(name_or_path)
        if not path.suffix:
            path = SCENARIO_DIR / f"{name_or_path}.yaml"
            if not path.exists():
                raise ConfigError(
                    f"scenario {name_or_path!r}: not found (shipped: {', '.join(scenario_names())})"
                )
        data = read_yaml_mapping(path, "scenario file", "a mapping of sections")
        data.setdefault("name", path.stem)
        base_dir = path.parent
    model_before = data.get("robot_model", "")
    _apply_overrides(data, overrides)
    complete = isinstance(name_or_path, ScenarioConfig)
    if complete and data.get("robot_model", "") == model_before:
        pass  # a resolved config already holds its preset's values
    else:
        _apply_robot_model(data, _override_keys(overrides) if complete else None)
    cfg = _from_dict(ScenarioConfig, data, "")
    if cfg.map.file:
        from .maps.io import MAP_DIR, resolve_map_file

        resolved = resolve_map_file(cfg.map.file, base_dir)
        # shipped maps stay a bare name, so saved configs work on any machine
        cfg.map.file = resolved.stem if resolved.parent == MAP_DIR else str(resolved)
        if "world.arena_size" in _override_keys(overrides):
            raise ConfigError(f"world.arena_size: a map scenario's arena is its map's "
                              f"(map.file={cfg.map.file!r}); it cannot be overridden")
        # the one place a map scenario's arena is derived (validation only checks it)
        cfg.world.arena_size = _map_arena_size_checked(cfg)
    if cfg.humans.replay.files and base_dir is not None:
        # recordings of a scenario file sit beside it, as its map does
        cfg.humans.replay.files = {str((base_dir / path).resolve()) if not Path(path).is_absolute()
                                   else path: fps for path, fps in cfg.humans.replay.files.items()}
    return cfg.validate()


# ---------------------------------------------------------------------------------------
# validation


def _check(cond: bool, name: str, value: Any, why: str) -> None:
    if not cond:
        raise ConfigError(f"{name}={value!r}: {why}")


def _validate(cfg: ScenarioConfig) -> None:
    w, h, o, r, s, rw = cfg.world, cfg.humans, cfg.obstacles, cfg.robot, cfg.sensors, cfg.reward
    _check(w.arena_size > 0, "world.arena_size", w.arena_size, "must be > 0")
    _check(w.time_step > 0, "world.time_step", w.time_step, "must be > 0")
    _check(w.max_steps >= 1, "world.max_steps", w.max_steps, "must be >= 1")
    # upper bounds: beyond them arrays would not fit in memory or nothing is meaningful
    for name, value, high in [
        ("world.arena_size", w.arena_size, 1000.0), ("world.max_steps", w.max_steps, 10**6),
        ("humans.count_max", h.count_max, 1000), ("humans.static_max", h.static_max, 1000),
        ("obstacles.count_max", o.count_max, 1000), ("sensors.num_rays", s.num_rays, 100_000),
        ("sensors.grid_size", s.grid_size, 4096), ("sensors.max_humans", s.max_humans, 1000),
        ("humans.stuck_window", h.stuck_window, 10**5),
        ("robot.command_delay_steps", r.command_delay_steps, 1000),
        ("robot.observation_delay_steps", r.observation_delay_steps, 1000),
    ]:
        _check(value <= high, name, value, f"must be <= {high}")

    for name, value in [
        ("humans.radius", h.radius),
        ("robot.radius", r.radius),
        ("humans.pref_speed_min", h.pref_speed_min),
        ("humans.circle_radius", h.circle_radius),
        ("humans.goal_tolerance", h.goal_tolerance),
        ("robot.goal_dist_min", r.goal_dist_min),
        ("robot.wheel_radius", r.wheel_radius),
        ("humans.neighbor_dist", h.neighbor_dist),
        ("humans.time_horizon", h.time_horizon),
        ("humans.time_horizon_obst", h.time_horizon_obst),
        ("obstacles.size_min", o.size_min),
        ("robot.max_speed", r.max_speed),
        ("robot.max_rotation", r.max_rotation),
        ("sensors.ray_range", s.ray_range),
        ("sensors.grid_resolution", s.grid_resolution),
        ("sensors.obstacle_circle_spacing", s.obstacle_circle_spacing),
    ]:
        _check(value > 0, name, value, "must be > 0")
    for name, value in [
        ("humans.count_min", h.count_min),
        ("humans.static_min", h.static_min),
        ("humans.circle_noise", h.circle_noise),
        ("humans.max_neighbors", h.max_neighbors),
        ("obstacles.count_min", o.count_min),
        ("obstacles.size_std", o.size_std),
        ("obstacles.min_gap", o.min_gap),
        ("robot.min_crossed_obstacles", r.min_crossed_obstacles),
        ("robot.wheel_noise_std", r.wheel_noise_std),
        ("robot.start_delay_steps", r.start_delay_steps),
        ("robot.command_delay_steps", r.command_delay_steps),
        ("robot.observation_delay_steps", r.observation_delay_steps),
        ("robot.wheel_speed_max", r.wheel_speed_max),
        ("robot.start_goal_box", r.start_goal_box),
        ("humans.start_clearance", h.start_clearance),
        ("humans.static_start_clearance", h.static_start_clearance),
        ("reward.reverse_scale", rw.reverse_scale),
        ("robot.delta_speed", r.delta_speed),
        ("robot.delta_rotation", r.delta_rotation),
        ("sensors.detection_range_min", s.detection_range_min),
        ("sensors.position_noise_std", s.position_noise_std),
        ("sensors.velocity_noise_std", s.velocity_noise_std),
        ("sensors.max_humans", s.max_humans),
        ("reward.goal_radius", rw.goal_radius),
        ("reward.discomfort_dist", rw.discomfort_dist),
    ]:
        _check(value >= 0, name, value, "must be >= 0")
    # ORCA plans with every body's radius plus the margin: it may be < 0 (a crowd fitted to
    # recordings, heightnav calibrate, plans narrower than its bodies) while that is > 0
    _check(math.isfinite(h.safety_margin)
           and min(h.radius, r.radius * h.robot_radius_scale) + h.safety_margin > 0,
           "humans.safety_margin", h.safety_margin,
           "must leave ORCA a planning radius > 0 (humans.radius and the robot's radius "
           "plus it)")
    for lo_name, lo, hi_name, hi in [
        ("humans.count_min", h.count_min, "humans.count_max", h.count_max),
        ("humans.static_min", h.static_min, "humans.static_max", h.static_max),
        ("humans.pref_speed_min", h.pref_speed_min, "humans.pref_speed_max", h.pref_speed_max),
        ("obstacles.count_min", o.count_min, "obstacles.count_max", o.count_max),
        ("obstacles.size_min", o.size_min, "obstacles.size_max", o.size_max),
        ("robot.goal_dist_min", r.goal_dist_min, "robot.goal_dist_max", r.goal_dist_max),
        (
            "sensors.detection_range_min",
            s.detection_range_min,
            "sensors.detection_range_max",
            s.detection_range_max,
        ),
    ]:
        _check(lo <= hi, lo_name, lo, f"min > max ({hi_name}={hi!r})")
    _check(h.static_added or h.static_min <= h.count_min, "humans.static_min", h.static_min,
           f"more static humans than humans (humans.count_min={h.count_min})")
    _check(h.new_goal in ("uniform", "circle"), "humans.new_goal", h.new_goal,
           "must be 'uniform' or 'circle'")
    _check(o.placement in ("inside", "corner"), "obstacles.placement", o.placement,
           "must be 'inside' or 'corner'")
    _check(len(o.corner_range) == 2 and o.corner_range[0] < o.corner_range[1],
           "obstacles.corner_range", o.corner_range, "expected [low, high] with low < high")
    _check(0.0 <= h.social_force_fraction <= 1.0, "humans.social_force_fraction",
           h.social_force_fraction, "must be in [0, 1]")
    sf = h.social_force
    for key in ("relaxation_time", "agent_range", "obstacle_range"):
        _check(getattr(sf, key) > 0, f"humans.social_force.{key}", getattr(sf, key),
               "must be > 0")
    for key in ("agent_strength", "obstacle_strength"):
        _check(getattr(sf, key) >= 0, f"humans.social_force.{key}", getattr(sf, key),
               "must be >= 0")
    _check(0.0 <= sf.anisotropy <= 1.0, "humans.social_force.anisotropy", sf.anisotropy,
           "must be in [0, 1]")
    _check(0.0 <= h.reactive_fraction <= 1.0, "humans.reactive_fraction", h.reactive_fraction,
           "must be in [0, 1]")
    _check(h.stuck_window >= 1, "humans.stuck_window", h.stuck_window, "must be >= 1")
    _check(h.stuck_check_interval >= 1, "humans.stuck_check_interval", h.stuck_check_interval,
           "must be >= 1")
    _check(h.max_placement_tries >= 1, "humans.max_placement_tries", h.max_placement_tries,
           "must be >= 1")
    _check(o.max_placement_tries >= 1, "obstacles.max_placement_tries", o.max_placement_tries,
           "must be >= 1")
    _check(r.max_placement_tries >= 1, "robot.max_placement_tries", r.max_placement_tries,
           "must be >= 1")
    _check(r.kinematics in ("unicycle", "diff_drive", "bicycle"), "robot.kinematics",
           r.kinematics, "must be 'unicycle', 'diff_drive' or 'bicycle'")
    _check(r.wheel_radius > 0, "robot.wheel_radius", r.wheel_radius, "must be > 0")
    _check(rw.variant in ("paper", "reference"), "reward.variant", rw.variant,
           "must be 'paper' or 'reference'")
    _check(r.wheelbase > 0, "robot.wheelbase", r.wheelbase, "must be > 0")
    _check(r.track_width > 0, "robot.track_width", r.track_width, "must be > 0")
    _check(0 < s.detection_fov <= 360, "sensors.detection_fov", s.detection_fov,
           "must be in (0, 360]")
    _check(s.num_rays >= 1, "sensors.num_rays", s.num_rays, "must be >= 1")
    _check(s.grid_size >= 1, "sensors.grid_size", s.grid_size, "must be >= 1")
    _check(s.occupancy_grid or not s.grid_velocity, "sensors.grid_velocity",
           s.grid_velocity, "needs sensors.occupancy_grid: true")
    _validate_sensing_and_drift(cfg)

    if cfg.map.file:
        _validate_map(cfg)
    if h.replay.enabled:
        _validate_replay(cfg)
        return  # the recorded crowd fills the arena, not the simulated humans' rules
    # geometry: does everything fit?
    half = w.arena_size / 2
    # the circle itself must fit; noisy positions outside the arena are redrawn
    circle_fits = h.circle_radius + h.radius < half
    _check(bool(cfg.map.human_regions) or circle_fits, "humans.circle_radius", h.circle_radius,
           f"circle (plus the human radius) does not fit in the arena "
           f"(world.arena_size={w.arena_size})")
    if r.start_goal_box > 0 and not cfg.map.robot_start_regions:
        box = cfg.start_goal_box
        _check(r.goal_dist_min < 2 * math.sqrt(2) * box, "robot.goal_dist_min",
               r.goal_dist_min, f"no two points of the start/goal box are that far apart "
               f"(robot.start_goal_box={r.start_goal_box}, {box:.2f} m in this arena)")
    inner = w.arena_size - 2 * r.radius
    _check(r.goal_dist_min < inner * math.sqrt(2), "world.arena_size", w.arena_size,
           f"arena too small for robot.goal_dist_min={r.goal_dist_min}")
    # A typical small obstacle (one std below the mean size) plus half the wanted gap
    # must fit count_max times into the arena; beyond that generation would mostly
    # relax gaps and drop obstacles, i.e. not produce the scenario asked for.
    footprint = (max(o.size_min, o.size_mean - o.size_std) + o.min_gap / 2) ** 2
    _check(o.count_max * footprint <= w.arena_size**2, "obstacles.count_max", o.count_max,
           f"more obstacles than can be placed in a {w.arena_size} m arena")
    from .crowds.table import scenario_replay

    body = (2 * h.radius) ** 2
    _check(human_capacity(cfg, scenario_replay(cfg)) * body < 0.25 * w.arena_size**2,
           "humans.count_max", h.count_max,
           f"more humans than can be placed in a {w.arena_size} m arena")


def _validate_sensing_and_drift(cfg: ScenarioConfig) -> None:
    s, d = cfg.sensors, cfg.drift
    _check(s.point_cloud_source in POINT_CLOUD_SOURCES, "sensors.point_cloud_source",
           s.point_cloud_source, f"must be one of {', '.join(POINT_CLOUD_SOURCES)}")
    _check(math.isfinite(s.lidar_range_noise_std) and s.lidar_range_noise_std >= 0,
           "sensors.lidar_range_noise_std", s.lidar_range_noise_std, "must be >= 0")
    _check(0.0 <= s.lidar_dropout <= 1.0, "sensors.lidar_dropout", s.lidar_dropout,
           "must be in [0, 1]")
    _check(math.isfinite(s.fused_tolerance) and s.fused_tolerance >= 0,
           "sensors.fused_tolerance", s.fused_tolerance, "must be >= 0")
    for key in ("moved_fraction", "removed_fraction"):
        _check(0.0 <= getattr(d, key) <= 1.0, f"drift.{key}", getattr(d, key),
               "must be in [0, 1]")
    _check(d.moved_fraction + d.removed_fraction <= 1.0, "drift.removed_fraction",
           d.removed_fraction, f"with drift.moved_fraction={d.moved_fraction} the two "
           f"probabilities add up to more than 1")
    half = cfg.world.arena_size / 2
    _check(math.isfinite(d.move_distance) and 0.0 <= d.move_distance < half,
           "drift.move_distance", d.move_distance, f"must be in [0, {half}) m (half the arena)")
    _check(math.isfinite(d.rotation) and 0.0 <= d.rotation <= 180.0, "drift.rotation",
           d.rotation, "must be in [0, 180] deg")
    _check(0 <= d.unmapped_count <= 1000, "drift.unmapped_count", d.unmapped_count,
           "must be in [0, 1000]")
    _check(len(d.unmapped_size) == 2 and 0 < d.unmapped_size[0] <= d.unmapped_size[1]
           < cfg.world.arena_size, "drift.unmapped_size", d.unmapped_size,
           "expected [min, max] with 0 < min <= max < world.arena_size")
    _check(d.unmapped_placement in ("random", "path"), "drift.unmapped_placement",
           d.unmapped_placement, "must be 'random' or 'path'")
    _check(d.max_tries >= 1, "drift.max_tries", d.max_tries, "must be >= 1")


def replay_window(n_rows: int, window: list[float], max_steps: int) -> tuple[int, int]:
    """The first and last start row (within a recording of ``n_rows``) of an episode of
    ``max_steps`` that stays inside ``window``; last < first: none fits. Validation
    checks and the simulator draws (``sim.replay.replay_arrays``) with these bounds."""
    return int(window[0] * n_rows), int(window[1] * n_rows) - max_steps - 1


def _validate_replay(cfg: ScenarioConfig) -> None:
    """A replay scenario: only recorded people, recordings that load and outlast an
    episode, a robot path that fits the arena."""
    from .crowds.io import CrowdError, shipped_scenes
    from .crowds.table import scenario_replay

    h, r, w = cfg.humans, cfg.humans.replay, cfg.world
    for name in ("count_min", "count_max", "static_min", "static_max"):
        _check(getattr(h, name) == 0, f"humans.{name}", getattr(h, name),
               "a replay scenario has only the recorded people (humans.replay): set "
               "humans.count_min, count_max, static_min and static_max to 0")
    _check(cfg.obstacles.count_max == 0 and not cfg.map.file, "obstacles.count_max",
           cfg.obstacles.count_max, "a replay scenario has no obstacles or map: the recorded "
           "people would walk through them")
    shipped = shipped_scenes()
    for i, name in enumerate(r.scenes):
        _check(name in shipped, f"humans.replay.scenes[{i}]", name,
               f"not a shipped recording (shipped: {', '.join(shipped)}; your own go in "
               "humans.replay.files)")
    for path, fps in r.files.items():
        _check(isinstance(fps, (int, float)) and not isinstance(fps, bool) and fps > 0,
               f"humans.replay.files[{path!r}]", fps, "frames per second must be > 0")
    _check(r.playback_rate > 0, "humans.replay.playback_rate", r.playback_rate, "must be > 0")
    _check(0 < r.keep_fraction <= 1, "humans.replay.keep_fraction", r.keep_fraction,
           "must be in (0, 1]")
    _check(len(r.window) == 2 and all(isinstance(v, (int, float)) for v in r.window)
           and 0.0 <= r.window[0] < r.window[1] <= 1.0, "humans.replay.window", r.window,
           "expected [start, end], fractions of each recording with 0 <= start < end <= 1")
    _check(r.robot_path in REPLAY_PATHS, "humans.replay.robot_path", r.robot_path,
           f"must be one of {', '.join(REPLAY_PATHS)}")
    for name in ("path_offset", "start_clearance", "start_free_time"):
        _check(getattr(r, name) >= 0, f"humans.replay.{name}", getattr(r, name),
               "must be >= 0")
    _check(r.start_free_time <= w.max_steps * w.time_step, "humans.replay.start_free_time",
           r.start_free_time, "longer than an episode (world.max_steps)")
    reach = math.hypot(cfg.robot.goal_dist_max / 2, r.path_offset)
    _check(reach < w.arena_size / 2 - cfg.robot.radius, "robot.goal_dist_max",
           cfg.robot.goal_dist_max, f"start and goal would leave the {w.arena_size} m arena "
           f"(with humans.replay.path_offset={r.path_offset})")
    try:
        table = scenario_replay(cfg)
    except CrowdError as err:
        raise ConfigError(f"humans.replay: {err}") from None
    episode = w.max_steps * w.time_step
    for name, (_, n_rows) in zip(table.names, table.rows, strict=True):
        lo, hi = replay_window(n_rows, r.window, w.max_steps)
        _check(hi >= lo, "humans.replay", name,
               f"the recording's window {r.window} lasts "
               f"{(r.window[1] - r.window[0]) * (n_rows - 1) * w.time_step:.1f} simulated s "
               f"at playback_rate={r.playback_rate}, shorter than an episode ({episode:.1f} "
               "s, world.max_steps): lower world.max_steps or widen the window")


def _map_arena_size_checked(cfg: ScenarioConfig) -> float:
    """The side of the scenario's map padded to a square (the map is read once and
    cached), or a ConfigError naming ``map.file``."""
    from .maps.io import MapError, resolve_map_file, shipped_maps
    from .maps.layout import map_arena_size

    m = cfg.map
    if not resolve_map_file(m.file).exists():
        raise ConfigError(f"map.file={m.file!r}: no such map file (shipped maps: "
                          f"{', '.join(shipped_maps())})")
    _check(m.min_blob_cells >= 0, "map.min_blob_cells", m.min_blob_cells, "must be >= 0")
    try:
        return map_arena_size(m.file, m.min_blob_cells)
    except MapError as err:
        raise ConfigError(f"map.file={m.file!r}: {err}") from None


def _validate_map(cfg: ScenarioConfig) -> None:
    """Check the arena and the regions against the map."""
    m = cfg.map
    side = _map_arena_size_checked(cfg)
    _check(cfg.world.arena_size == side, "world.arena_size", cfg.world.arena_size,
           f"a map scenario's arena is its map's ({side} m, derived by load_scenario)")
    for key in ("robot_start_regions", "robot_goal_regions", "human_regions"):
        for i, box in enumerate(getattr(m, key)):
            name = f"map.{key}[{i}]"
            _check(len(box) == 4 and all(isinstance(v, (int, float)) for v in box), name, box,
                   "expected [x_min, y_min, x_max, y_max]")
            _check(box[0] < box[2] and box[1] < box[3], name, box, "min >= max")
    _check(bool(m.robot_goal_regions) <= bool(m.robot_start_regions), "map.robot_goal_regions",
           m.robot_goal_regions, "goal regions need map.robot_start_regions too")
    from .maps.layout import scenario_layout

    layout = scenario_layout(cfg)
    half = layout.arena_size / 2
    for key, boxes in (("robot_start_regions", layout.robot_start),
                       ("robot_goal_regions", layout.robot_goal),
                       ("human_regions", layout.human_regions)):
        for i, box in enumerate(boxes):
            _check(bool((abs(box) < half).all()), f"map.{key}[{i}]", getattr(m, key)[i],
                   "outside the map")
    if len(layout.robot_goal):
        # farthest and nearest corner pairs bound the start-goal distances on offer
        s_pts = layout.robot_start[:, [[0, 1], [2, 1], [0, 3], [2, 3]]].reshape(-1, 2)
        g_pts = layout.robot_goal[:, [[0, 1], [2, 1], [0, 3], [2, 3]]].reshape(-1, 2)
        far = np.linalg.norm(s_pts[:, None] - g_pts[None], axis=2).max()
        r = cfg.robot
        _check(far >= r.goal_dist_min, "robot.goal_dist_min", r.goal_dist_min,
               f"no start/goal region pair is that far apart (at most {far:.2f} m)")


# The training schema lives in heightnav.rl.config and the seed scheme in heightnav.seeds;
# these names stay importable from here for code written before the split (resolved on
# first use, so this module imports neither).
_MOVED = {"PPOConfig": "rl.config", "TrainConfig": "rl.config",
          "load_train_config": "rl.config", "TRAIN_SEED_STRIDE": "seeds",
          "VALIDATION_SEED_BASE": "seeds", "TEST_SEED_BASE": "seeds", "MAX_WORKERS": "seeds",
          "WORKER_SEED_STRIDE": "seeds"}


def __getattr__(name: str) -> Any:
    if name in _MOVED:
        import importlib

        return getattr(importlib.import_module(f"heightnav.{_MOVED[name]}"), name)
    raise AttributeError(f"module 'heightnav.config' has no attribute {name!r}")
