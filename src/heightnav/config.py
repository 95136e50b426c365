"""Typed configuration of a heightnav scenario.

Every setting of the simulator is a documented dataclass field. A scenario is
loaded from YAML (``scenarios/*.yaml`` or any path), optionally overridden with
``section.field=value`` strings, and validated at load time: a bad value fails
with a :class:`ConfigError` that names the field and the value.

Defaults are the HEIGHT paper's training distribution (Sec. III, V-A) with the
numbers the reference implementation fixes (``shared/reference/NOTES.md``).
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
class HumanConfig:
    count_min: int = 5
    """Minimum number of humans (dynamic + static) in an episode."""
    count_max: int = 9
    """Maximum number of humans in an episode."""
    static_min: int = 0
    """Minimum number of static humans among them."""
    static_max: int = 2
    """Maximum number of static humans among them."""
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
    circle_noise: float = 0.5
    """Uniform noise (+-m) added to start and goal positions on the circle."""
    goal_tolerance: float = 0.3
    """A dynamic human closer than this to its goal gets a new random goal."""
    stuck_window: int = 20
    """Number of recent steps over which a human's mean speed is measured."""
    stuck_check_interval: int = 10
    """Every this many steps, humans slower than stuck_speed get a new goal."""
    stuck_speed: float = 0.1
    """Mean speed (m/s) below which a human counts as stuck."""
    safety_margin: float = 0.1
    """Extra radius ORCA plans with (m); collisions use ``radius`` alone."""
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
    min_crossed_obstacles: int = 0
    """Wanted number of obstacles the start-goal segment crosses (reference: 4);
    when it cannot be met the rule is dropped and the fallback is counted."""
    max_placement_tries: int = 200
    """Tries to place start and goal before falling back (counted)."""
    kinematics: str = "unicycle"
    """'unicycle' (differential drive, paper) or 'bicycle' (sim2real variant)."""
    wheel_noise_std: float = 0.0
    """Std of per-wheel speed noise (m/s); the reference uses 0.15."""
    start_delay_steps: int = 0
    """Steps at the episode start during which the robot outputs zero velocity (reference 2)."""
    track_width: float = 0.23
    """Distance between the wheels for the wheel-noise model (m)."""
    wheelbase: float = 0.42
    """Bicycle model: wheelbase (m)."""
    max_steering: float = 0.6
    """Bicycle model: steering angle limit (rad)."""
    command_delay_steps: int = 0
    """Bicycle model: steps between a command and its effect."""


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
    max_humans: int = 0
    """Padded size of the human set; 0 means humans.count_max."""
    position_noise_std: float = 0.0
    """Gaussian noise on observed human positions (m)."""
    velocity_noise_std: float = 0.0
    """Gaussian noise on observed human velocities (m/s)."""
    lidar_with_humans: bool = False
    """Also compute a lidar scan that includes humans (A*+CNN, DRL-VO)."""
    obstacle_circles: bool = False
    """Also compute obstacles as small circles (DS-RNN)."""
    obstacle_circle_spacing: float = 0.4
    """Spacing of those circles along rectangle edges (m)."""
    max_obstacle_circles: int = 0
    """Padded number of obstacle circles; 0 derives it from obstacle size bounds."""
    obstacle_edges: bool = False
    """Also return obstacle edges as segments relative to the robot (ORCA planner)."""
    occupancy_grid: bool = False
    """Also compute a robot-centred human occupancy grid (DRL-VO)."""
    grid_size: int = 32
    """Cells per side of the occupancy grid."""
    grid_resolution: float = 0.25
    """Cell side of the occupancy grid (m)."""


@dataclass
class RewardConfig:
    variant: str = "paper"
    """'paper' (eq. 1-3) or 'reference' (the authors' code: progress 2x clipped to
    +-0.1, discomfort for humans only, and a reversing penalty; its magnitude is not
    recorded, so heightnav uses -2 * time_penalty * |v| / max_speed while v < 0)."""
    goal_reward: float = 20.0
    """Reward on reaching the goal."""
    collision_penalty: float = -20.0
    """Reward on a collision."""
    goal_radius: float = 0.0
    """Success when the goal is closer than this (m); 0 means the robot radius (paper)."""
    discomfort_dist: float = 0.25
    """Distance under which closeness to humans/obstacles is penalized (m)."""
    potential_scale: float = 4.0
    """Factor on the progress term d_goal(t-1) - d_goal(t)."""
    spin_scale: float = 0.05
    """Factor on the spinning penalty -w^2."""
    time_penalty: float = 0.025
    """Constant penalty per step."""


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

    # ---- derived sizes (not settings) -------------------------------------------------
    @property
    def max_humans(self) -> int:
        """Padded size of the observed human set."""
        return self.sensors.max_humans or self.humans.count_max

    @property
    def goal_radius(self) -> float:
        return self.reward.goal_radius or self.robot.radius

    @property
    def max_obstacle_circles(self) -> int:
        if self.sensors.max_obstacle_circles:
            return self.sensors.max_obstacle_circles
        spacing = self.sensors.obstacle_circle_spacing
        per_side = math.ceil(self.obstacles.size_max / spacing) + 1
        fixed = sum(2 * (math.ceil(2 * r[2] / spacing) + math.ceil(2 * r[3] / spacing))
                    for r in self.map_layout().rects)
        return self.obstacles.count_max * 4 * per_side + fixed

    @property
    def max_obstacles(self) -> int:
        """Rectangles an episode can hold: the map's plus the random ones."""
        return len(self.map_layout().rects) + self.obstacles.count_max

    def map_layout(self):
        """The map's obstacles and regions in the simulator frame
        (:func:`heightnav.sim.maps.scenario_layout`)."""
        from .sim.maps import scenario_layout

        return scenario_layout(self)

    def validate(self) -> ScenarioConfig:
        _validate(self)
        return self

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))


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
        if math.isnan(value):
            raise ConfigError(f"{name}: NaN is not allowed")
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
    return key.strip().split("."), yaml.safe_load(raw)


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
    else:
        path = Path(name_or_path)
        if not path.suffix:
            path = SCENARIO_DIR / f"{name_or_path}.yaml"
            if not path.exists():
                raise ConfigError(
                    f"scenario {name_or_path!r}: not found (shipped: {', '.join(scenario_names())})"
                )
        elif not path.exists():
            raise ConfigError(f"scenario file {str(path)!r}: does not exist")
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as err:
            raise ConfigError(f"scenario file {str(path)!r}: invalid YAML: {err}") from None
        data.setdefault("name", path.stem)
        base_dir = path.parent
    _apply_overrides(data, overrides)
    cfg = _from_dict(ScenarioConfig, data, "")
    if cfg.map.file:
        from .sim.maps import MAP_DIR, resolve_map_file

        resolved = resolve_map_file(cfg.map.file, base_dir)
        # shipped maps stay a bare name, so saved configs work on any machine
        cfg.map.file = resolved.stem if resolved.parent == MAP_DIR else str(resolved)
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

    for name, value in [
        ("humans.radius", h.radius),
        ("robot.radius", r.radius),
        ("humans.pref_speed_min", h.pref_speed_min),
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
        ("humans.safety_margin", h.safety_margin),
        ("humans.circle_noise", h.circle_noise),
        ("humans.max_neighbors", h.max_neighbors),
        ("obstacles.count_min", o.count_min),
        ("obstacles.size_std", o.size_std),
        ("obstacles.min_gap", o.min_gap),
        ("robot.min_crossed_obstacles", r.min_crossed_obstacles),
        ("robot.wheel_noise_std", r.wheel_noise_std),
        ("robot.start_delay_steps", r.start_delay_steps),
        ("robot.command_delay_steps", r.command_delay_steps),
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
    _check(h.static_min <= h.count_min, "humans.static_min", h.static_min,
           f"more static humans than humans (humans.count_min={h.count_min})")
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
    _check(r.kinematics in ("unicycle", "bicycle"), "robot.kinematics", r.kinematics,
           "must be 'unicycle' or 'bicycle'")
    _check(rw.variant in ("paper", "reference"), "reward.variant", rw.variant,
           "must be 'paper' or 'reference'")
    _check(r.wheelbase > 0, "robot.wheelbase", r.wheelbase, "must be > 0")
    _check(r.track_width > 0, "robot.track_width", r.track_width, "must be > 0")
    _check(0 < s.detection_fov <= 360, "sensors.detection_fov", s.detection_fov,
           "must be in (0, 360]")
    _check(s.num_rays >= 1, "sensors.num_rays", s.num_rays, "must be >= 1")
    _check(s.grid_size >= 1, "sensors.grid_size", s.grid_size, "must be >= 1")
    if s.max_humans:
        _check(s.max_humans >= h.count_max, "sensors.max_humans", s.max_humans,
               f"smaller than humans.count_max={h.count_max}: humans would be dropped")

    if cfg.map.file:
        _validate_map(cfg)
    # geometry: does everything fit?
    half = w.arena_size / 2
    circle_fits = h.circle_radius + h.circle_noise + h.radius < half
    _check(bool(cfg.map.human_regions) or circle_fits, "humans.circle_radius", h.circle_radius,
           f"circle (plus noise and radius) does not fit in the arena "
           f"(world.arena_size={w.arena_size})")
    inner = w.arena_size - 2 * r.radius
    _check(r.goal_dist_min < inner * math.sqrt(2), "world.arena_size", w.arena_size,
           f"arena too small for robot.goal_dist_min={r.goal_dist_min}")
    # A typical small obstacle (one std below the mean size) plus half the wanted gap
    # must fit count_max times into the arena; beyond that generation would mostly
    # relax gaps and drop obstacles, i.e. not produce the scenario asked for.
    footprint = (max(o.size_min, o.size_mean - o.size_std) + o.min_gap / 2) ** 2
    _check(o.count_max * footprint <= w.arena_size**2, "obstacles.count_max", o.count_max,
           f"more obstacles than can be placed in a {w.arena_size} m arena")
    body = (2 * h.radius) ** 2
    _check(h.count_max * body < 0.25 * w.arena_size**2, "humans.count_max", h.count_max,
           f"more humans than can be placed in a {w.arena_size} m arena")


def _validate_map(cfg: ScenarioConfig) -> None:
    """Load the map (cached), derive the arena from it, check the regions."""
    from .sim.maps import MapError, resolve_map_file

    m = cfg.map
    path = resolve_map_file(m.file)
    if not path.exists():
        from .sim.maps import shipped_maps

        raise ConfigError(f"map.file={m.file!r}: no such map file (shipped maps: "
                          f"{', '.join(shipped_maps())})")
    _check(m.min_blob_cells >= 0, "map.min_blob_cells", m.min_blob_cells, "must be >= 0")
    for key in ("robot_start_regions", "robot_goal_regions", "human_regions"):
        for i, box in enumerate(getattr(m, key)):
            name = f"map.{key}[{i}]"
            _check(len(box) == 4 and all(isinstance(v, (int, float)) for v in box), name, box,
                   "expected [x_min, y_min, x_max, y_max]")
            _check(box[0] < box[2] and box[1] < box[3], name, box, "min >= max")
    _check(bool(m.robot_goal_regions) <= bool(m.robot_start_regions), "map.robot_goal_regions",
           m.robot_goal_regions, "goal regions need map.robot_start_regions too")
    try:
        layout = cfg.map_layout()
    except MapError as err:
        raise ConfigError(f"map.file={m.file!r}: {err}") from None
    cfg.world.arena_size = float(layout.arena_size)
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


# ---------------------------------------------------------------------------------------
# training

# Episode seeds are disjoint by construction: a training run with seed s draws its
# episodes from [s * TRAIN_SEED_STRIDE, (s + 1) * TRAIN_SEED_STRIDE) (s < 1000), the
# evaluation during training from VALIDATION_SEED_BASE + k, and tests (heightnav eval)
# from TEST_SEED_BASE + offset + k.
TRAIN_SEED_STRIDE = 1_000_000_000
VALIDATION_SEED_BASE = 1_000_000_000_000
TEST_SEED_BASE = 2_000_000_000_000


@dataclass
class PPOConfig:
    learning_rate: float = 3e-4
    """Adam step size at the start of training."""
    anneal_lr: bool = True
    """Decay the learning rate linearly to 0 over total_steps."""
    adam_eps: float = 1e-5
    """Adam epsilon."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    epochs: int = 4
    """Passes over each rollout."""
    num_minibatches: int = 4
    """Minibatches per epoch; each holds whole env sequences (num_envs / num_minibatches)."""
    clip_coef: float = 0.2
    """PPO ratio clip."""
    clip_value: bool = True
    """Clip the value update around the rollout's values (same clip_coef)."""
    value_coef: float = 0.5
    """Weight of the value loss."""
    entropy_coef: float = 0.01
    """Weight of the entropy bonus."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip."""
    normalize_advantages: bool = True
    """Standardize advantages per minibatch."""
    normalize_rewards: bool = False
    """Divide rewards by a running std of the discounted return."""
    target_kl: float = 0.0
    """Stop an update's epochs early once the approximate KL exceeds this (0: off)."""
    bootstrap_truncated: bool = True
    """On a time-out, bootstrap with the value of the final observation (not a terminal)."""


@dataclass
class TrainConfig:
    scenario: str = "train"
    """Scenario name or YAML path to train on."""
    scenario_overrides: list[str] = field(default_factory=list)
    """``section.field=value`` overrides of the scenario."""
    policy: str = "height"
    """Registered network name (heightnav.policies.NETWORKS)."""
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the network (sizes, ablation switches)."""
    seed: int = 0
    """Run seed: torch init and the training episode seeds (0 <= seed < 1000)."""
    total_steps: int = 20_000_000
    """Environment steps to train for."""
    num_envs: int = 64
    """Environments stepped together in one batched simulator."""
    rollout_steps: int = 32
    """Steps per env per update (the PPO sequence length)."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    bf16: bool = False
    """Run the network under bfloat16 autocast (weights and optimizer stay fp32). Only a
    gain on CPUs with AMX / AVX512-BF16 or on GPUs: on an AVX2-only CPU torch's bf16
    matmul is ~45x slower than fp32 (measured: 1.7 vs 79 GFLOP/s)."""
    torch_threads: int = 0
    """torch intra-op threads; 0 keeps torch's default."""
    checkpoint_every: int = 50
    """Write a checkpoint every this many updates (and on Ctrl-C / SIGTERM / the end)."""
    keep_checkpoints: int = 5
    """Numbered checkpoints kept (the paper selects the best of the last five)."""
    eval_every: int = 200
    """Greedy evaluation on validation seeds every this many updates (0: off)."""
    eval_episodes: int = 100
    """Episodes per evaluation."""
    log_every: int = 1
    """Write a CSV / TensorBoard row every this many updates."""
    stats_window: int = 200
    """Recent episodes behind the logged success / collision / timeout rates."""

    def validate(self) -> TrainConfig:
        _check(self.total_steps >= 1, "total_steps", self.total_steps, "must be >= 1")
        _check(self.num_envs >= 1, "num_envs", self.num_envs, "must be >= 1")
        _check(self.rollout_steps >= 1, "rollout_steps", self.rollout_steps, "must be >= 1")
        _check(0 <= self.seed < 1000, "seed", self.seed, "must be in [0, 1000)")
        p = self.ppo
        _check(p.num_minibatches >= 1 and self.num_envs % p.num_minibatches == 0,
               "ppo.num_minibatches", p.num_minibatches,
               f"must be >= 1 and divide num_envs={self.num_envs}")
        _check(p.epochs >= 1, "ppo.epochs", p.epochs, "must be >= 1")
        _check(p.learning_rate > 0, "ppo.learning_rate", p.learning_rate, "must be > 0")
        _check(0 <= p.gamma <= 1, "ppo.gamma", p.gamma, "must be in [0, 1]")
        _check(0 <= p.gae_lambda <= 1, "ppo.gae_lambda", p.gae_lambda, "must be in [0, 1]")
        _check(p.clip_coef > 0, "ppo.clip_coef", p.clip_coef, "must be > 0")
        _check(p.max_grad_norm > 0, "ppo.max_grad_norm", p.max_grad_norm, "must be > 0")
        for name in ("value_coef", "entropy_coef", "target_kl"):
            _check(getattr(p, name) >= 0, f"ppo.{name}", getattr(p, name), "must be >= 0")
        for name in ("checkpoint_every", "keep_checkpoints", "log_every", "stats_window"):
            _check(getattr(self, name) >= 1, name, getattr(self, name), "must be >= 1")
        for name in ("eval_every", "eval_episodes", "torch_threads"):
            _check(getattr(self, name) >= 0, name, getattr(self, name), "must be >= 0")
        from .policies import NETWORKS

        _check(self.policy in NETWORKS, "policy", self.policy,
               f"not a trainable network ({', '.join(NETWORKS)})")
        load_scenario(self.scenario, self.scenario_overrides)
        return self

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))


def load_train_config(
    path: str | Path | dict[str, Any] | None = None,
    overrides: dict[str, Any] | list[str] | None = None,
) -> TrainConfig:
    """A training config from a YAML file (or a dict), with ``a.b=value`` overrides."""
    if path is None:
        data: dict[str, Any] = {}
    elif isinstance(path, dict):
        data = dict(path)
    else:
        p = Path(path)
        if not p.exists():
            raise ConfigError(f"training config {str(p)!r}: does not exist")
        try:
            data = yaml.safe_load(p.read_text()) or {}
        except yaml.YAMLError as err:
            raise ConfigError(f"training config {str(p)!r}: invalid YAML: {err}") from None
    _apply_overrides(data, overrides)
    return _from_dict(TrainConfig, data, "").validate()
