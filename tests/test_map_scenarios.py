"""Map-based scenarios: the shipped maps, region sampling, validation, the deploy path."""

import numpy as np
import pytest
import yaml

from heightnav.config import ConfigError, load_scenario
from heightnav.deploy.observer import DeployObserver
from heightnav.maps.io import MAP_DIR, load_map, occupancy_to_rects, save_map
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.geometry import obstacle_distance
from heightnav.sim.world import build_world


def _inside(points, boxes, tol=1e-9):
    """Each point lies in at least one box (x0, y0, x1, y1)."""
    p = np.asarray(points)[:, None, :]
    b = np.asarray(boxes)[None]
    return ((p[..., 0] >= b[..., 0] - tol) & (p[..., 0] <= b[..., 2] + tol)
            & (p[..., 1] >= b[..., 1] - tol) & (p[..., 1] <= b[..., 3] + tol)).any(axis=1)


@pytest.mark.parametrize("name", ["hallway", "lounge", "atrium"])
def test_map_scenario_places_everything_in_its_regions(name):
    cfg = load_scenario(name)
    layout = build_world(cfg).layout
    grid = load_map(MAP_DIR / f"{name}.yaml")
    assert cfg.world.arena_size == pytest.approx(max(grid.size))
    env = BatchedNavEnv(name, 64)
    env.reset(seed=5)
    s, h = env.state, env.max_humans
    k = len(layout.rects)
    assert (s.n_rects == k).all()  # the map only: no random obstacles in these scenarios
    np.testing.assert_array_equal(s.rects[:, :k], np.broadcast_to(layout.rects, (64, k, 5)))
    robot, goal = s.pos[:, h], s.goal[:, h]
    assert _inside(robot, layout.robot_start).all() and _inside(goal, layout.robot_goal).all()
    dist = np.linalg.norm(goal - robot, axis=1)
    assert ((dist >= cfg.robot.goal_dist_min) & (dist <= cfg.robot.goal_dist_max)).all()
    humans = s.pos[:, :h][s.active[:, :h]]
    assert len(humans) >= 64 * cfg.humans.count_min - s.fallbacks.sum()
    assert _inside(humans, layout.human_regions).all()
    for b in range(64):
        for x, y in [robot[b], goal[b], *s.pos[b, :h][s.active[b, :h]]]:
            assert obstacle_distance(x, y, s.rects[b], s.n_rects[b]) > cfg.humans.radius


@pytest.mark.parametrize("name", ["hallway", "lounge", "atrium"])
def test_map_scenarios_are_deterministic_and_humans_stay_out_of_walls(name):
    # same seeds in another batch size and order: the same trajectories, bit for bit
    a = BatchedNavEnv(name, 8, autoreset=False)
    b = BatchedNavEnv(name, 3, autoreset=False)
    a.reset(seed=100)
    b.reset(seeds=[103, 101, 107])
    rng = np.random.default_rng(0)
    compared = 0
    while not (a.state.outcome.any() or b.state.outcome.any()):
        actions = rng.integers(0, 9, 8)
        a.step(actions)
        b.step(actions[[3, 1, 7]])
        np.testing.assert_array_equal(a.state.pos[[3, 1, 7]], b.state.pos)
        compared += 1
    assert compared >= 20
    # long run with autoreset: no human ends inside a wall or furniture by more than 1 cm
    env = BatchedNavEnv(name, 16)
    env.reset(seed=7)
    s, h = env.state, env.max_humans
    worst = np.inf
    for _ in range(400):
        env.step(rng.integers(0, 9, 16))
        for e in range(16):
            for i in np.flatnonzero(s.active[e, :h]):
                worst = min(worst, obstacle_distance(s.pos[e, i, 0], s.pos[e, i, 1], s.rects[e],
                                                     s.n_rects[e]))
    assert worst > env.cfg.humans.radius - 0.01


def test_observer_on_the_map_file_matches_the_simulator():
    """What the ROS node sees (the map file in the map frame, no padding) equals the
    simulator's observation of the same scene (padded, shifted map)."""
    env = BatchedNavEnv("hallway", 1, overrides={"sensors.occlusion": False})
    obs, _ = env.reset(seed=4)
    grid = load_map(MAP_DIR / "hallway.yaml")
    offset = env.layout.offset
    observer = DeployObserver(env.cfg, occupancy_to_rects(grid), velocities="given")
    s, h = env.state, env.max_humans
    rng = np.random.default_rng(1)
    for step in range(40):
        active = s.active[0, :h]
        got = observer.observation((*(s.pos[0, h] + offset), s.theta[0]), s.v[0], s.w[0],
                                   s.goal[0, h] + offset, s.pos[0, :h][active] + offset,
                                   0.1 * step, people_velocities=s.vel[0, :h][active])
        np.testing.assert_allclose(got["point_cloud"], obs["point_cloud"], atol=1e-5)
        np.testing.assert_array_equal(got["human_mask"], obs["human_mask"])
        np.testing.assert_allclose(got["humans"], obs["humans"], atol=1e-5)
        np.testing.assert_allclose(got["robot"][:, 2:] - obs["robot"][:, 2:],
                                   [[offset[0], offset[1], 0, 0, 0]], atol=1e-5)
        obs, *_ = env.step(rng.integers(0, 9, 1))
        if s.outcome[0]:
            break


def _user_map(tmp_path):
    occ = np.zeros((60, 100), bool)  # 5 m x 3 m at 0.05 m
    occ[:4], occ[-4:], occ[:, :4], occ[:, -4:] = True, True, True, True
    occ[20:40, 48:52] = True
    save_map(occ, 0.05, (10.0, -2.0), tmp_path / "maps" / "room.yaml")
    return {"name": "room", "map": {"file": "maps/room.yaml",
                                    "robot_start_regions": [[10.5, -1.5, 11.5, 0.5]],
                                    "robot_goal_regions": [[13.5, -1.5, 14.5, 0.5]],
                                    "human_regions": [[11.6, -1.4, 13.4, 0.4]]},
            "humans": {"count_min": 1, "count_max": 2, "static_max": 0},
            "obstacles": {"count_min": 0, "count_max": 0},
            "robot": {"goal_dist_min": 2.0, "goal_dist_max": 4.5}}


def test_a_user_map_next_to_its_scenario_file(tmp_path):
    data = _user_map(tmp_path)
    path = tmp_path / "room.yaml"
    path.write_text(yaml.safe_dump(data))
    cfg = load_scenario(path)
    assert cfg.world.arena_size == pytest.approx(5.0)
    assert build_world(cfg).layout.offset == pytest.approx([12.5, -0.5])
    # a saved copy (e.g. a run's scenario.yaml) stores the resolved path and reloads
    cfg.save(tmp_path / "elsewhere.yaml")
    again = load_scenario(tmp_path / "elsewhere.yaml")
    assert again.to_dict() == cfg.to_dict()
    env = BatchedNavEnv(cfg, 4)
    env.reset(seed=0)
    assert (env.state.fallbacks == 0).all()


@pytest.mark.parametrize("change, field", [
    ({"file": "maps/nowhere.yaml"}, "map.file"),
    ({"file": "nowhere"}, "map.file"),
    ({"robot_start_regions": [[11.0, 0.0, 10.5, 0.5]]}, r"map.robot_start_regions\[0\]"),
    ({"robot_start_regions": [[1.0, 2.0, 3.0]]}, r"map.robot_start_regions\[0\]"),
    ({"human_regions": [[30.0, 0.0, 31.0, 1.0]]}, r"map.human_regions\[0\].*outside"),
    ({"robot_start_regions": []}, "map.robot_goal_regions"),
])
def test_bad_map_scenarios_fail_at_load_naming_the_field(tmp_path, change, field):
    data = _user_map(tmp_path)
    data["map"].update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=field):
        load_scenario(path)


def test_unreachable_goal_distance_is_a_config_error(tmp_path):
    data = _user_map(tmp_path)
    data["robot"] = {"goal_dist_min": 8.0, "goal_dist_max": 9.0}
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="robot.goal_dist_min"):
        load_scenario(path)


def test_a_map_scenarios_arena_is_derived_once_and_never_silently_replaced():
    from heightnav.config import ScenarioConfig

    cfg = load_scenario("lounge")
    assert cfg.world.arena_size == build_world(cfg).layout.arena_size
    with pytest.raises(ConfigError, match="world.arena_size.*cannot be overridden"):
        load_scenario("lounge", ["world.arena_size=30"])
    data = cfg.to_dict()
    data["world"]["arena_size"] = 30.0  # a stored config that disagrees with its map
    with pytest.raises(ConfigError, match="world.arena_size=30.0.*map"):
        ScenarioConfig.from_dict(data)
    # validation checks, it does not write: a validated config round-trips unchanged
    assert ScenarioConfig.from_dict(cfg.to_dict()).to_dict() == cfg.to_dict()


def test_an_env_checks_a_config_changed_after_its_validation():
    cfg = load_scenario("train")
    BatchedNavEnv(cfg, 1)  # unchanged since load: copied, not checked again
    cfg.humans.count_max = 10**6
    with pytest.raises(ConfigError, match="humans.count_max"):
        BatchedNavEnv(cfg, 1)


def test_atrium_loads_and_every_region_is_reachable_from_every_other():
    """The atrium map: its size, and A* on it (with the Jackal's radius) joins free points
    of every robot start, goal and human region to every other."""
    from heightnav.policies.astar import GridPlanner

    cfg = load_scenario("atrium")
    assert cfg.robot_model == "jackal" and cfg.world.arena_size == 16.0
    layout = build_world(cfg).layout
    rects = layout.rects
    rng = np.random.default_rng(0)
    regions = [*layout.robot_start, *layout.robot_goal, *layout.human_regions]

    def free_point(box):
        for _ in range(1000):
            p = rng.uniform(box[:2], box[2:])
            if obstacle_distance(p[0], p[1], rects, len(rects)) > cfg.robot.radius + 0.1:
                return p
        raise AssertionError(f"region {box} has no free point")

    planner = GridPlanner(cfg.world.arena_size / 2, cfg.robot.radius)
    points = [free_point(b) for b in regions]
    for i, a in enumerate(points):
        for b in points[i + 1:]:
            assert planner.plan(rects, len(rects), tuple(a), tuple(b)).found, (a, b)
    # people start spread over the entrances and corners, 14-25 of them, none dropped
    env = BatchedNavEnv("atrium", 32)
    env.reset(seed=1)
    counts = env.state.active[:, :env.max_humans].sum(1)
    assert counts.min() >= 14 and counts.max() <= 25 and not env.state.fallbacks.any()
