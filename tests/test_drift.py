"""Map drift (``drift.*``) and the point-cloud sources (``sensors.point_cloud_source``).

The true world and the robot's map become two things: collisions, people and the LiDAR
use the world; the map point cloud, the obstacle observations and the planners the map.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from worlds import IDEAL_ROBOT

from heightnav.config import ConfigError, load_scenario
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.geometry import cast_ray, ray_table, rect_signed_distance
from heightnav.sim.state import COLLISION_OBSTACLE, FALLBACK_NAMES, SUCCESS

DATA = Path(__file__).parent / "data"
MOVED = {"drift.moved_fraction": 0.3, "drift.move_distance": 0.5}
EVERYTHING = {"drift.moved_fraction": 0.4, "drift.removed_fraction": 0.2,
              "drift.rotation": 20.0, "drift.unmapped_count": 2}


def _env(overrides, n=32, scenario="train", **kw):
    return BatchedNavEnv(scenario, num_envs=n, overrides=overrides, **kw)


# ---- drift 0 is today's simulator --------------------------------------------------


SENSORS = {"sensors.obstacle_vertices": True, "sensors.obstacle_edges": True,
           "sensors.obstacle_circles": True, "sensors.lidar_with_humans": True}


def record_episodes(steps: int = 25) -> dict[str, np.ndarray]:
    """Every observation key and reward of a few seeded episodes (3 scenarios x 4 envs
    x ``steps`` fixed random actions); ``tests/data/episodes_before_drift.json`` holds
    their fingerprints as the simulator made them before the map and the world were two
    things (commit 5186d34)."""
    out = {}
    for scenario in ("train", "more_constrained", "hallway"):
        env = BatchedNavEnv(scenario, num_envs=4, overrides=SENSORS)
        obs, _ = env.reset(seed=77)
        rng = np.random.default_rng(3)
        frames = {k: [v.copy()] for k, v in obs.items()}
        rewards = []
        for _ in range(steps):
            obs, r, _term, _trunc, _info = env.step(rng.integers(0, 9, 4))
            for k, v in obs.items():
                frames[k].append(v.copy())
            rewards.append(r.copy())
        for k, v in frames.items():
            out[f"{scenario}/{k}"] = np.stack(v)
        out[f"{scenario}/reward"] = np.stack(rewards)
    return out


def _fingerprint(a: np.ndarray) -> dict:
    return {"shape": list(a.shape), "dtype": str(a.dtype),
            "sha256": hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()}


def test_without_drift_episodes_are_bit_identical_to_before_drift_existed():
    before = json.loads((DATA / "episodes_before_drift.json").read_text())["arrays"]
    now = {k: _fingerprint(v) for k, v in record_episodes().items()}
    assert sorted(before) == sorted(now)
    changed = [k for k in before if before[k] != now[k]]
    assert not changed, f"these arrays differ from the simulator before drift: {changed}"


def test_without_drift_the_map_is_the_world():
    env = _env({}, n=8)
    env.reset(seed=3)
    s = env.state
    np.testing.assert_array_equal(s.n_map_rects, s.n_rects)
    for b in range(8):
        n, nv = s.n_rects[b], s.n_verts[b]
        np.testing.assert_array_equal(s.map_rects[b, :n], s.rects[b, :n])
        np.testing.assert_array_equal(s.map_verts[b, :nv], s.verts[b, :nv])


# ---- the drifted world ---------------------------------------------------------------


def _boundary_points(rect, per_edge=60):
    cx, cy, hw, hh, ang = rect
    t = np.linspace(-1, 1, per_edge)
    local = np.concatenate([np.stack([t * hw, np.full_like(t, s * hh)], 1) for s in (-1, 1)]
                           + [np.stack([np.full_like(t, s * hw), t * hh], 1) for s in (-1, 1)])
    c, s = math.cos(ang), math.sin(ang)
    return np.stack([cx + c * local[:, 0] - s * local[:, 1],
                     cy + s * local[:, 0] + c * local[:, 1]], 1)


def _rect_gap(a, b):
    """Smallest distance between two rectangles' boundaries, by sampling (<= 0: touching
    or overlapping); independent of the placement's separating-axis rule."""
    pts = _boundary_points(a)
    inside = _boundary_points(b)
    d_ab = min(rect_signed_distance(x, y, *b) for x, y in pts)
    d_ba = min(rect_signed_distance(x, y, *a) for x, y in inside)
    return min(d_ab, d_ba)


def test_moved_obstacles_move_by_the_distance_in_the_world_only():
    env = _env(MOVED, n=64)
    env.reset(seed=11)
    s = env.state
    moved = total = 0
    for b in range(64):
        n = s.n_rects[b]
        assert s.n_map_rects[b] == n  # moving removes nothing
        shift = np.hypot(*(s.rects[b, :n, :2] - s.map_rects[b, :n, :2]).T)
        is_moved = shift > 1e-12
        np.testing.assert_allclose(shift[is_moved], 0.5, atol=1e-9)
        np.testing.assert_array_equal(s.rects[b, :n, 2:], s.map_rects[b, :n, 2:])
        moved += int(is_moved.sum())
        total += n
    # each obstacle is moved with probability 0.3 (less the counted fallbacks)
    failed = s.fallbacks[:, FALLBACK_NAMES.index("drift_move_failed")].sum()
    assert abs((moved + failed) / total - 0.3) < 0.05, (moved, failed, total)
    assert moved > 0.8 * (moved + failed)


TIGHT = {"obstacles.min_gap": 0.1, "obstacles.count_min": 12, "obstacles.count_max": 12,
         "drift.moved_fraction": 0.8, "drift.move_distance": 0.5}
"""Obstacles placed 0.1 m apart, most of them moved: a move into a neighbour (placed
before or after it) is likely unless the placement refuses it."""


@pytest.mark.parametrize("overrides", [{**EVERYTHING, "drift.unmapped_placement": "random"},
                                       TIGHT], ids=["everything", "tight"])
def test_drifted_obstacles_keep_clear_of_each_other_the_start_the_goal_and_the_people(
        overrides):
    env = _env(overrides, n=48)
    env.reset(seed=5)
    s = env.state
    h = s.pos.shape[1] - 1
    rr = env.world.robot.radius
    checked = 0
    for b in range(48):
        world = s.rects[b, :s.n_rects[b]]
        original = {tuple(r) for r in s.map_rects[b, :s.n_map_rects[b]]}
        changed = [k for k, r in enumerate(world) if tuple(r) not in original]
        for k in changed:  # a moved or unmapped obstacle overlaps no other one
            for j in range(len(world)):
                if j != k:
                    assert _rect_gap(world[k], world[j]) > 0.05 - 2e-3, (b, k, j)
                    checked += 1
        for point in (s.pos[b, h], s.goal[b, h]):  # free in the world and in the map
            for rects in (world, s.map_rects[b, :s.n_map_rects[b]]):
                for r in rects:
                    assert rect_signed_distance(point[0], point[1], *r) > rr + 0.25
        for i in np.flatnonzero(s.active[b, :h]):  # people stand in the true free space
            for r in world:
                assert rect_signed_distance(s.pos[b, i, 0], s.pos[b, i, 1], *r) > 0.0
    assert checked > 100


def test_removed_obstacles_stay_in_the_map_and_unmapped_ones_are_only_in_the_world():
    env = _env({"drift.removed_fraction": 0.5, "drift.unmapped_count": 1}, n=32)
    env.reset(seed=2)
    s = env.state
    removed = 0
    for b in range(32):
        world = [tuple(r) for r in s.rects[b, :s.n_rects[b]]]
        mapped = [tuple(r) for r in s.map_rects[b, :s.n_map_rects[b]]]
        unmapped = [r for r in world if r not in mapped]
        dropped = s.fallbacks[b, FALLBACK_NAMES.index("unmapped_dropped")]
        assert len(unmapped) == 1 - dropped
        removed += len(mapped) - (len(world) - len(unmapped))
        for r in unmapped:
            assert 0.2 - 1e-12 <= r[2] <= 0.4 and 0.2 - 1e-12 <= r[3] <= 0.4  # size 0.4-0.8
    assert removed > 0.35 * s.n_map_rects.sum()


def test_an_unmapped_obstacle_on_the_path_lies_across_the_start_goal_line():
    env = _env({"drift.unmapped_count": 1, "drift.unmapped_placement": "path"}, n=32)
    env.reset(seed=8)
    s = env.state
    h = s.pos.shape[1] - 1
    on_path = 0
    for b in range(32):
        if s.fallbacks[b, FALLBACK_NAMES.index("unmapped_dropped")]:
            continue
        cx, cy = s.rects[b, s.n_rects[b] - 1, :2]
        a, g = s.pos[b, h], s.goal[b, h]
        f = np.dot([cx, cy] - a, g - a) / np.dot(g - a, g - a)
        u, w = g - a, np.array([cx, cy]) - a
        off = abs(u[0] * w[1] - u[1] * w[0]) / np.linalg.norm(u)
        assert 0.3 - 1e-9 <= f <= 0.7 + 1e-9 and off < 1e-9
        on_path += 1
    assert on_path >= 24


def test_drifted_episodes_are_a_function_of_the_seed_alone():
    a = _env({**EVERYTHING, "sensors.point_cloud_source": "fused",
              "sensors.lidar_range_noise_std": 0.05, "sensors.lidar_dropout": 0.1}, n=4)
    b = _env({**EVERYTHING, "sensors.point_cloud_source": "fused",
              "sensors.lidar_range_noise_std": 0.05, "sensors.lidar_dropout": 0.1}, n=1)
    obs_a, _ = a.reset(seeds=[40, 41, 42, 43])
    obs_b, _ = b.reset(seeds=[42])
    for _ in range(10):
        for k in obs_b:
            np.testing.assert_array_equal(obs_a[k][2], obs_b[k][0], err_msg=k)
        obs_a, *_ = a.step(np.full(4, 4))
        obs_b, *_ = b.step(np.full(1, 4))


# ---- the point-cloud sources ---------------------------------------------------------


def _brute_force(s, env, b, verts, nxt, n_verts, with_people):
    """Every ray of env b cast one by one (``cast_ray``): (distances, person hit)."""
    h = s.pos.shape[1] - 1
    table = ray_table(env.cfg.sensors.num_rays)
    x, y, th = s.pos[b, h, 0], s.pos[b, h, 1], s.theta[b]
    c, sn = math.cos(th), math.sin(th)
    dist, hit = [], []
    active = s.active[b] if with_people else np.zeros_like(s.active[b])
    for dx, dy in table:
        d, who = cast_ray(x, y, c * dx - sn * dy, sn * dx + c * dy, verts, nxt, n_verts,
                          s.pos[b], env.cfg.humans.radius, active, h, env.cfg.sensors.ray_range)
        dist.append(d)
        hit.append(who)
    return np.array(dist), np.array(hit)


@pytest.mark.parametrize("source", ["map", "lidar", "fused"])
def test_each_source_equals_a_brute_force_raycast_on_random_drifted_scenes(source):
    env = _env({**EVERYTHING, "sensors.point_cloud_source": source}, n=12)
    obs, _ = env.reset(seed=21)
    rng = np.random.default_rng(0)
    for _ in range(15):
        obs, *_ = env.step(rng.integers(0, 9, 12))
    s, rng_max = env.state, env.cfg.sensors.ray_range
    differs = 0
    for b in range(12):
        m, _ = _brute_force(s, env, b, s.map_verts[b], s.map_nxt[b], s.n_map_verts[b], False)
        w, who = _brute_force(s, env, b, s.verts[b], s.nxt[b], s.n_verts[b], True)
        # the scan filter's rule: a return on a detected person is removed
        scan = np.where((who >= 0) & env.detected[b][np.maximum(who, 0)], rng_max, w)
        if source == "map":
            want = m
        elif source == "lidar":
            want = scan
        else:
            tol = env.cfg.sensors.fused_tolerance
            want = np.where((scan < rng_max) & (scan < m - tol), scan, m)
        np.testing.assert_allclose(obs["point_cloud"][b], want, rtol=0, atol=2e-5)
        differs += int(np.abs(m - scan).max() > 0.1)
    assert differs >= 6  # the scenes do tell the sources apart


def test_lidar_noise_and_dropouts_have_the_set_statistics():
    base = {"drift.moved_fraction": 0.3, "sensors.point_cloud_source": "lidar"}
    clean = _env(base, n=64)
    noisy = _env({**base, "sensors.lidar_range_noise_std": 0.05,
                  "sensors.lidar_dropout": 0.2}, n=64)
    c, _ = clean.reset(seed=9)
    n, _ = noisy.reset(seed=9)  # the same worlds: the sensor draws come after placement
    np.testing.assert_array_equal(clean.state.rects, noisy.state.rects)
    rng_max = clean.cfg.sensors.ray_range
    returns = c["point_cloud"] < rng_max
    dropped = (n["point_cloud"] >= rng_max) & returns
    assert abs(dropped.sum() / returns.sum() - 0.2) < 0.02
    kept = returns & ~dropped
    err = (n["point_cloud"] - c["point_cloud"])[kept]
    assert abs(err.mean()) < 0.005 and abs(err.std() - 0.05) < 0.005


# ---- the world decides collisions, the map what the robot sees ----------------------


def _corridor(overrides):
    """One robot driving +x from (-3, 0) to (3, 0); obstacles edited by hand."""
    env = _env({"humans.count_min": 0, "humans.count_max": 0, "humans.static_max": 0,
                "obstacles.count_min": 0, "obstacles.count_max": 1,
                **IDEAL_ROBOT, "drift.unmapped_count": 1, **overrides},
               n=1, autoreset=False)
    env.reset(seed=0)
    return env


def _drive(env, rects, map_rects):
    from heightnav.sim.placement import build_static

    s = env.state
    for arr, count, value in ((s.rects, s.n_rects, rects),
                              (s.map_rects, s.n_map_rects, map_rects)):
        if value:
            arr[0, :len(value)] = value
        count[0] = len(value)
    build_static(s, env.params, 0)
    h = s.pos.shape[1] - 1
    s.pos[0, h], s.goal[0, h], s.theta[0] = (-3.0, 0.0), (3.0, 0.0), 0.0
    s.prev_goal_dist[0] = 6.0
    env._observe(np.ones(1, bool))
    obs = env._copy_obs()
    first = obs["point_cloud"][0, 0]
    for _ in range(400):
        # speed up to 0.5 m/s straight ahead (action 7: +dv, 0 dw)
        _, _, term, trunc, _ = env.step(np.array([7]))
        if term[0] or trunc[0]:
            break
    return first, int(s.outcome[0])


def test_a_removed_obstacle_is_seen_on_the_map_and_driven_through():
    table = [0.0, 0.0, 0.4, 1.5, 0.0]
    first, outcome = _drive(_corridor({}), rects=[], map_rects=[table])
    assert first == pytest.approx(3.0 - 0.4, abs=1e-5)  # the map point cloud shows it
    assert outcome == SUCCESS


def test_an_unmapped_obstacle_is_unseen_on_the_map_hit_in_the_world_and_seen_by_lidar():
    chair = [0.0, 0.0, 0.3, 1.5, 0.0]
    first, outcome = _drive(_corridor({}), rects=[chair], map_rects=[])
    assert first == pytest.approx(env_half_arena() - (-3.0), abs=1e-4)  # the wall
    assert outcome == COLLISION_OBSTACLE
    first, _ = _drive(_corridor({"sensors.point_cloud_source": "lidar"}), rects=[chair],
                      map_rects=[])
    assert first == pytest.approx(3.0 - 0.3, abs=1e-5)


def env_half_arena() -> float:
    return load_scenario("train").world.arena_size / 2


def test_the_obstacle_inputs_and_the_planners_use_the_robots_map():
    from heightnav.policies.astar import AStarPurePursuit
    from heightnav.sim.placement import rect_corner

    env = _env({**EVERYTHING, "sensors.obstacle_vertices": True}, n=6)
    obs, _ = env.reset(seed=13)
    s = env.state
    planner = AStarPurePursuit(env)
    for b in range(6):
        n = s.n_map_rects[b]
        corners = [[c for m in range(4) for c in rect_corner(s.map_rects[b, k], m)]
                   for k in range(n)]
        rel = np.tile(s.pos[b, -1], 4)
        np.testing.assert_allclose(obs["obstacle_vertices"][b, :n], np.array(corners) - rel,
                                   atol=1e-5)
        assert obs["obstacle_vertex_mask"][b].sum() == n
        # the A* path keeps clear of the map's obstacles (not of the world's)
        for x, y in planner.path(b)[1:-1]:
            for r in s.map_rects[b, :n]:
                assert rect_signed_distance(x, y, *r) > 0.0


# ---- settings ------------------------------------------------------------------------


@pytest.mark.parametrize("override, field", [
    ("drift.moved_fraction=1.5", "drift.moved_fraction"),
    ("drift.removed_fraction=-0.1", "drift.removed_fraction"),
    ("drift.move_distance=50", "drift.move_distance"),
    ("drift.rotation=200", "drift.rotation"),
    ("drift.unmapped_count=-1", "drift.unmapped_count"),
    ("drift.unmapped_size=[0.8,0.4]", "drift.unmapped_size"),
    ("drift.unmapped_placement=door", "drift.unmapped_placement"),
    ("drift.max_tries=0", "drift.max_tries"),
    ("sensors.point_cloud_source=sonar", "sensors.point_cloud_source"),
    ("sensors.lidar_dropout=2", "sensors.lidar_dropout"),
    ("sensors.lidar_range_noise_std=-1", "sensors.lidar_range_noise_std"),
    ("sensors.fused_tolerance=-1", "sensors.fused_tolerance"),
])
def test_bad_drift_and_source_settings_are_refused_naming_the_field(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_scenario("train", [override])


def test_moved_and_removed_probabilities_must_add_up_to_at_most_one():
    with pytest.raises(ConfigError, match="add up to more than 1"):
        load_scenario("train", ["drift.moved_fraction=0.7", "drift.removed_fraction=0.4"])


def test_a_network_keeps_the_point_cloud_it_was_trained_with_unless_overridden():
    from heightnav.config import ScenarioConfig
    from heightnav.policies.spec import point_cloud_sensing

    trained = load_scenario("train", ["sensors.point_cloud_source=fused",
                                      "sensors.lidar_dropout=0.01"])
    own = point_cloud_sensing(trained)
    assert sorted(own) == ["sensors.lidar_dropout=0.01", "sensors.point_cloud_source=fused"]
    assert point_cloud_sensing(ScenarioConfig()) == []  # today's models: nothing changes
    # the caller's overrides come after and win
    cfg = load_scenario("train", [*own, "sensors.point_cloud_source=map"])
    assert cfg.sensors.point_cloud_source == "map" and cfg.sensors.lidar_dropout == 0.01


def test_the_robot_fuses_its_map_rays_and_scan_by_the_simulators_rule():
    from heightnav.core.checkpoint import shipped_checkpoint
    from heightnav.deploy.controller import Controller
    from heightnav.deploy.scan_filter import Scan
    from heightnav.sim.sensors import fuse_point_clouds

    ckpt = shipped_checkpoint("height")
    if ckpt is None:
        pytest.skip("no shipped HEIGHT checkpoint")
    table = [[2.0, 0.0, 0.3, 0.3, 0.0]]  # in the map 1.7 m ahead; gone from the world
    seen = {}
    for source in ("map", "scan", "fused"):
        ctrl = Controller(str(ckpt), np.array(table), arena_half=6.0, point_cloud=source)
        captured = {}
        act = ctrl.act
        def spy(obs, state, start, act=act, captured=captured):
            captured.update(obs)
            return act(obs, state, start)

        ctrl.act = spy
        # the scan: a chair 1 m ahead (unmapped), 4 m everywhere else
        ranges = np.full(180, 4.0, np.float32)
        ranges[0] = 1.0
        ctrl.step((0.0, 0.0, 0.0), (5.0, 0.0), np.zeros((0, 2)), 0.0,
                  Scan(ranges, 0.0, 2 * math.pi / 180, 0.0, 25.0))
        seen[source] = captured["point_cloud"][0].copy()
    assert seen["map"][0] == pytest.approx(1.7, abs=1e-4)
    assert seen["scan"][0] == pytest.approx(1.0) and seen["scan"][90] == pytest.approx(4.0)
    want = np.empty(180, np.float32)
    fuse_point_clouds(seen["map"], seen["scan"], 25.0, 0.1, want)
    np.testing.assert_array_equal(seen["fused"], want)
    assert seen["fused"][0] == pytest.approx(1.0)  # the chair (closer than the map)
    assert seen["map"][2] < 2.0 and seen["fused"][2] == seen["map"][2]  # the scan is farther


def test_drift_and_lidar_imperfections_leave_the_seeds_people_as_they_were():
    """They draw from the episode's second stream: the same seed keeps its crowd, so a
    drift level and no drift compare on the same episodes."""
    plain = _env({}, n=32)
    noisy = _env({"sensors.point_cloud_source": "fused", "sensors.lidar_range_noise_std": 0.05,
                  "sensors.lidar_dropout": 0.1}, n=32)
    moved = _env(MOVED, n=32)
    for env in (plain, noisy, moved):
        env.reset(seed=100)
    h = plain.max_humans
    rng = np.random.default_rng(1)
    for _ in range(30):
        actions = rng.integers(0, 9, 32)
        for env in (plain, noisy):
            env.step(actions)
        np.testing.assert_array_equal(noisy.state.pos[:, :h], plain.state.pos[:, :h])
    plain.reset(seed=100)
    np.testing.assert_array_equal(moved.state.pos, plain.state.pos)  # people and robot
    np.testing.assert_array_equal(moved.state.goal, plain.state.goal)
    np.testing.assert_array_equal(moved.state.map_rects, plain.state.map_rects)
    assert (moved.state.rects != plain.state.rects).any()
