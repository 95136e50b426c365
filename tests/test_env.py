"""BatchedNavEnv invariants: determinism, masks, collisions, reward timing, bookkeeping."""

import math

import numpy as np
import pytest

from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.geometry import obstacle_distance, wall_distance
from heightnav.sim.state import FALLBACK_NAMES


def _run(env, actions):
    traj = []
    for a in actions:
        obs, rew, term, trunc, info = env.step(a)
        traj.append((env.state.pos.copy(), obs["point_cloud"].copy(), obs["humans"].copy(),
                     rew.copy()))
    return traj


def test_same_seed_same_episode_bit_for_bit_whatever_batch_and_order():
    steps = 60
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 9, size=(steps, 4))
    big = BatchedNavEnv("train", num_envs=4, autoreset=False)
    big.reset(seeds=[11, 12, 13, 14])
    ref = [big.step(acts[t]) for t in range(steps) if not big.state.outcome.any()]
    n = len(ref)
    # the same episodes one by one, and in reverse env order
    for env_index, seed in enumerate([11, 12, 13, 14]):
        one = BatchedNavEnv("train", num_envs=1, autoreset=False)
        obs, _ = one.reset(seeds=[seed])
        for t in range(n):
            obs, rew, *_ = one.step(acts[t, env_index:env_index + 1])
            assert np.array_equal(obs["point_cloud"][0], ref[t][0]["point_cloud"][env_index])
            assert np.array_equal(obs["humans"][0], ref[t][0]["humans"][env_index])
            assert rew[0] == ref[t][1][env_index]
    rev = BatchedNavEnv("train", num_envs=4, autoreset=False)
    rev.reset(seeds=[14, 13, 12, 11])
    for t in range(n):
        obs, rew, *_ = rev.step(acts[t, ::-1])
        assert np.array_equal(obs["robot"], ref[t][0]["robot"][::-1])
        assert np.array_equal(rew, ref[t][1][::-1])


def test_different_seeds_differ():
    a = BatchedNavEnv("train", num_envs=2)
    obs, _ = a.reset(seeds=[1, 2])
    assert not np.array_equal(obs["point_cloud"][0], obs["point_cloud"][1])


def test_human_set_is_sorted_masked_and_padding_is_zero():
    env = BatchedNavEnv("more_crowded", num_envs=32)
    obs, _ = env.reset(seed=5)
    for _ in range(20):
        obs, *_ = env.step(np.full(32, 4))
        d = np.linalg.norm(obs["humans"][..., :2], axis=-1)
        mask = obs["human_mask"]
        for b in range(32):
            k = mask[b].sum()
            assert mask[b, :k].all() and not mask[b, k:].any()  # visible first
            assert np.all(np.diff(d[b, :k]) >= -1e-6)  # nearest first
            assert np.all(obs["humans"][b, k:] == 0)
            assert k == env.detected[b].sum() <= env.state.active[b, :-1].sum()


def _robot_free(s, b, H, hr):
    """The robot is clear of obstacles, walls and humans (ray origins are well defined)."""
    from heightnav.sim.geometry import obstacle_distance, wall_distance

    r = s.pos[b, H]
    near = np.linalg.norm(s.pos[b, :H][s.active[b, :H]] - r, axis=1)
    return (obstacle_distance(r[0], r[1], s.rects[b], s.n_rects[b]) > 1e-3
            and wall_distance(r[0], r[1], float(np.max(np.abs(s.verts[b])))) > -1
            and (near > hr + 1e-3).all())


DETECTION_CASES = {
    # the paper's sensor: 180 rays, 360 degrees, occlusion by the first scan-ray hit
    "default": {},
    # a narrow field of view with a range window (its bearing must wrap at +-pi)
    "fov_range": {"sensors.detection_fov": 120.0, "sensors.detection_range_min": 2.0,
                  "sensors.detection_range_max": 5.0},
    # a coarse scan with the centre-ray rule: humans between rays must still be seen
    "coarse_center_ray": {"sensors.num_rays": 12, "sensors.detection_center_ray": True},
    "no_occlusion": {"sensors.occlusion": False, "sensors.detection_fov": 200.0},
}


@pytest.mark.parametrize("case", DETECTION_CASES)
def test_observation_matches_an_independent_numpy_computation(case):
    """Point cloud and detection set against tests/numpy_reference.py (written from the
    rules, not from the kernels), both ways: what is detected is allowed, and what is
    allowed is detected; the human rows are the detected ones, nearest first."""
    import numpy_reference as ref

    env = BatchedNavEnv("more_crowded", num_envs=24, overrides=DETECTION_CASES[case])
    obs, _ = env.reset(seed=7)
    sc, s = env.cfg.sensors, env.state
    H, hr, half = env.max_humans, env.cfg.humans.radius, env.cfg.world.arena_size / 2
    rng = np.random.default_rng(0)
    counts = {"detected": 0, "hidden": 0, "wrapped": 0, "between_rays": 0, "too_close": 0}
    # the range window's near side needs humans near the robot: they come there as the
    # crowd crosses the circle, later in the episode
    for _ in range(40 if case == "fov_range" else 12):
        for b in range(env.num_envs):
            if not _robot_free(s, b, H, hr):
                continue
            rects = s.rects[b, :s.n_rects[b]]
            pose = (*s.pos[b, H], s.theta[b])
            np.testing.assert_allclose(
                obs["point_cloud"][b], ref.point_cloud(rects, half, pose, sc.num_rays,
                                                       sc.ray_range), atol=2e-5)
            idx = np.flatnonzero(s.active[b, :H])
            want = {int(idx[i]) for i in ref.detected_set(
                rects, half, pose, s.pos[b, idx], hr, sc.num_rays, sc.ray_range,
                sc.detection_fov, sc.detection_range_min, sc.detection_range_max,
                sc.occlusion, sc.detection_center_ray)}
            got = set(np.flatnonzero(env.detected[b]).tolist())
            assert got == want, f"env {b}: detected {sorted(got)}, rules say {sorted(want)}"
            # the observed rows: the detected humans nearest first, position relative to
            # the robot, world-frame velocity (no noise configured here)
            order = sorted(want, key=lambda i: np.linalg.norm(s.pos[b, i] - pose[:2]))
            m = obs["human_mask"][b]
            np.testing.assert_allclose(obs["humans"][b, :m.sum(), :2],
                                       s.pos[b, order] - pose[:2], atol=1e-5)
            np.testing.assert_allclose(obs["humans"][b, :m.sum(), 2:], s.vel[b, order],
                                       atol=1e-5)
            counts["detected"] += len(want)
            counts["hidden"] += len(idx) - len(want)
            for i in idx:  # inside the field of view but nearer than the range window
                rel = s.pos[b, i] - pose[:2]
                bearing = math.remainder(math.atan2(rel[1], rel[0]) - pose[2], 2 * math.pi)
                if np.linalg.norm(rel) < sc.detection_range_min and \
                        abs(math.degrees(bearing)) < sc.detection_fov / 2:
                    assert int(i) not in got, (b, int(i))
                    counts["too_close"] += 1
            for i in want:
                raw = math.atan2(*(s.pos[b, i] - pose[:2])[::-1]) - pose[2]
                counts["wrapped"] += abs(raw) > math.pi
                off = (raw % (2 * math.pi)) / (2 * math.pi / sc.num_rays)
                counts["between_rays"] += abs(off - round(off)) > 0.3
        obs, *_ = env.step(rng.integers(0, 9, env.num_envs))
    # both sides were exercised: humans detected and humans left out, bearings that need
    # the wrap, and (coarse scan) humans between rays
    assert counts["detected"] > 100 and counts["wrapped"] > 5, counts
    if case != "no_occlusion":
        assert counts["hidden"] > 20, counts
    if case == "coarse_center_ray":
        assert counts["between_rays"] > 20, counts
    if case == "fov_range":  # the near side of the range window was met, and held
        assert counts["too_close"] > 5, counts


def test_a_visible_human_between_two_rays_of_a_coarse_scan_is_detected():
    """With the centre-ray rule, a human no scan ray touches, in view and unoccluded,
    is detected (the ray towards its centre hits it first); without it, it is not."""
    base = {"humans.count_min": 1, "humans.count_max": 1, "humans.static_max": 0,
            "humans.static_added": False, "obstacles.count_min": 0,
            "obstacles.count_max": 0, "sensors.num_rays": 8}
    for center_ray in (True, False):
        env = BatchedNavEnv("train", 1, overrides={**base,
                                                   "sensors.detection_center_ray": center_ray})
        env.reset(seed=0)
        s = env.state
        s.pos[0, 1], s.theta[0] = (0.0, 0.0), 0.0
        # 3 m away at 22.5 degrees: halfway between rays 0 and 1, its 0.3 m radius
        # spans +-5.7 degrees, so neither ray touches it
        s.pos[0, 0] = (3 * math.cos(math.pi / 8), 3 * math.sin(math.pi / 8))
        env._observe(np.ones(1, bool))
        assert bool(env.detected[0, 0]) == center_ray


def test_generated_obstacles_keep_min_gap_by_polygon_distance():
    """Every pair of generated obstacles is at least ``min_gap`` apart (halved once per
    counted gap relaxation), by an independent polygon distance."""
    import numpy_reference as ref

    from heightnav.sim.state import FALLBACK_NAMES

    relaxed_col = FALLBACK_NAMES.index("obstacle_gap_relaxed")
    for scenario in ("train", "more_constrained"):
        env = BatchedNavEnv(scenario, num_envs=96)
        env.reset(seed=3)
        s, gap = env.state, env.cfg.obstacles.min_gap
        pairs = 0
        closest = np.inf
        for b in range(env.num_envs):
            relaxed = int(s.fallbacks[b, relaxed_col])
            rects = s.rects[b, :s.n_rects[b]]
            polys = [ref.rect_corners(r) for r in rects]
            outer = np.hypot(rects[:, 2], rects[:, 3])  # circumscribed radii
            for i in range(len(polys)):
                for j in range(i):
                    pairs += 1
                    if np.hypot(*(rects[i, :2] - rects[j, :2])) - outer[i] - outer[j] >= gap:
                        continue  # their circumscribed circles already keep the gap
                    d = ref.polygon_distance(polys[i], polys[j])
                    assert d >= gap * 0.5 ** relaxed - 1e-9, (scenario, b, i, j, d)
                    if relaxed == 0:
                        closest = min(closest, d)
        assert pairs > 1000
        # the rule binds: some pairs sit close to the gap (a test that could fail)
        assert closest < 1.5 * gap


def test_no_human_penetrates_obstacles_over_long_runs():
    env = BatchedNavEnv("more_constrained", num_envs=32)
    env.reset(seed=100)
    s = env.state
    H = env.max_humans
    hr = env.cfg.humans.radius
    worst = -np.inf  # largest (body radius - clearance); > 0 would be penetration
    for _ in range(1500):
        env.step(np.full(32, 4))  # robot keeps still-ish, humans roam
        for b in range(32):
            for i in range(H):
                if s.active[b, i]:
                    d = obstacle_distance(s.pos[b, i, 0], s.pos[b, i, 1], s.rects[b],
                                          s.n_rects[b])
                    w = wall_distance(s.pos[b, i, 0], s.pos[b, i, 1], env.params.half)
                    worst = max(worst, hr - min(d, w))
    print(f"worst human penetration into obstacles/walls: {worst * 100:.3f} cm "
          "(negative: the closest approach stayed that far outside)")
    assert worst <= 0.01


def test_reward_and_termination_use_the_state_after_the_action():
    # drive straight: the collision step must be the first one whose *new* pose touches
    env = BatchedNavEnv("less_crowded", num_envs=64, autoreset=False,
                        overrides={"humans.count_max": 0, "humans.static_max": 0})
    env.reset(seed=7)
    s = env.state
    H = env.max_humans
    rr = env.cfg.robot.radius
    seen = 0
    # without autoreset a finished env may not be stepped again, so the loop runs until
    # the first episodes end and checks every env at every step up to and including it
    while not s.outcome.any():
        prev_goal = env.state.prev_goal_dist.copy()
        obs, rew, term, trunc, info = env.step(np.full(64, 7))  # accelerate forward
        for b in range(64):
            p = s.pos[b, H]
            clear = min(obstacle_distance(p[0], p[1], s.rects[b], s.n_rects[b]),
                        wall_distance(p[0], p[1], env.params.half)) - rr
            if term[b] and s.outcome[b] in (3, 4):
                assert clear <= 0
                assert info["reward_terms"]["collision"][b] == -20.0
                seen += 1
            elif not term[b]:
                assert clear > 0
                d_goal = np.linalg.norm(s.goal[b, H] - p)
                if clear >= 0.25 and not trunc[b]:
                    assert math.isclose(info["reward_terms"]["progress"][b],
                                        4 * (prev_goal[b] - d_goal), abs_tol=1e-9)
    assert seen > 0


def test_episode_records_and_path_length_without_reset_jump():
    env = BatchedNavEnv("train", num_envs=16)
    env.reset(seed=0)
    s = env.state
    H = env.max_humans
    last = s.pos[:, H].copy()
    acc = np.zeros(16)
    records = []
    rng = np.random.default_rng(1)
    for _ in range(300):
        obs, rew, term, trunc, info = env.step(rng.integers(0, 9, 16))
        now_before_reset = info.get("final_obs", obs)["robot"][:, :2].astype(np.float64)
        acc += np.linalg.norm(now_before_reset - last, axis=1)
        for rec in info["episodes"]:
            b = rec["env"]
            assert abs(rec["path_length"] - acc[b]) < 1e-3
            assert rec["steps"] >= 1 and rec["nav_time"] == pytest.approx(rec["steps"] * 0.1)
            assert set(rec["fallbacks"]) == set(FALLBACK_NAMES)
            records.append(rec)
            acc[b] = 0.0
        last = obs["robot"][:, :2].astype(np.float64)
        done = info["done"]
        # after autoreset the new episode starts at step 0 with fresh statistics
        assert np.all(s.step[done] == 0) and np.all(s.path_length[done] == 0)
    assert len(records) > 10
    outcomes = {r["outcome"] for r in records}
    assert outcomes <= {"success", "collision_human", "collision_obstacle", "collision_wall",
                        "timeout"}


def test_timeout_at_max_steps():
    env = BatchedNavEnv("train", num_envs=4, overrides={"world.max_steps": 5,
                                                        "humans.count_min": 0,
                                                        "humans.count_max": 0,
                                                        "humans.static_max": 0})
    env.reset(seed=0)
    for _t in range(5):
        obs, rew, term, trunc, info = env.step(np.full(4, 4))  # stand still
    assert trunc.all() and not term.any()
    assert [r["outcome"] for r in info["episodes"]] == ["timeout"] * 4


def test_fallbacks_are_counted_not_looped():
    env = BatchedNavEnv("train", num_envs=8, overrides={
        "world.arena_size": 8.0, "humans.circle_radius": 3.0, "obstacles.count_min": 14,
        "obstacles.count_max": 14, "obstacles.size_mean": 1.6, "obstacles.size_std": 0.2,
        "robot.min_crossed_obstacles": 6})
    env.reset(seed=0)
    fb = env.fallbacks()
    assert fb["obstacle_gap_relaxed"].sum() > 0
    assert fb["robot_rule_dropped"].sum() > 0


def test_crossing_rule_is_met_when_possible():
    env = BatchedNavEnv("train", num_envs=32, overrides={"robot.min_crossed_obstacles": 2})
    env.reset(seed=0)
    from heightnav.sim.geometry import segment_hits_rect

    s = env.state
    H = env.max_humans
    for b in range(32):
        if env.fallbacks()["robot_rule_dropped"][b]:
            continue
        a, g = s.pos[b, H], s.goal[b, H]
        n = sum(segment_hits_rect(*a, *g, *s.rects[b, k]) for k in range(s.n_rects[b]))
        assert n >= 2
        assert 5.0 <= np.linalg.norm(g - a) <= 6.0


def test_robot_kinematics_and_action_limits():
    env = BatchedNavEnv("train", num_envs=1, overrides={"humans.count_min": 0,
                                                        "humans.count_max": 0,
                                                        "humans.static_max": 0},
                        autoreset=False)
    env.reset(seed=1)
    for _ in range(20):
        obs, *_ = env.step(np.array([8]))  # +dv, +dw
    assert obs["robot"][0, 5] == pytest.approx(0.5)  # clipped at max speed
    assert obs["robot"][0, 6] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        env.step(np.array([9]))
    with pytest.raises(ValueError):
        env.step(np.array([0, 1]))


def test_optional_observation_modes_match_independent_computations():
    """Each optional input against tests/numpy_reference.py or a direct rasterization:
    the lidar with humans, the robot-frame human grid, the obstacle edges (every
    rectangle edge and wall, relative to the robot) and the obstacle circles (on the
    rectangle edges, at most ``obstacle_circle_spacing`` apart)."""
    import numpy_reference as ref

    env = BatchedNavEnv("more_crowded", num_envs=8, overrides={
        "sensors.lidar_with_humans": True, "sensors.obstacle_circles": True,
        "sensors.obstacle_edges": True, "sensors.occupancy_grid": True,
        "sensors.obstacle_vertices": True})
    obs, _ = env.reset(seed=0)
    s, sc = env.state, env.cfg.sensors
    H, hr, half = env.max_humans, env.cfg.humans.radius, env.cfg.world.arena_size / 2
    rng = np.random.default_rng(1)
    occupied = 0
    for _ in range(3):
        for b in range(env.num_envs):
            if not _robot_free(s, b, H, hr):
                continue
            x, y, th = *s.pos[b, H], s.theta[b]
            rects = s.rects[b, :s.n_rects[b]]
            # lidar: the point cloud shortened by every human's disc
            dirs = ref.scan_directions(th, sc.num_rays)
            humans = s.pos[b, :H][s.active[b, :H]]
            t_h = ref.ray_circle_distances((x, y), dirs, humans, hr)
            want = np.minimum(ref.point_cloud(rects, half, (x, y, th), sc.num_rays,
                                              sc.ray_range), t_h.min(1, initial=np.inf))
            np.testing.assert_allclose(obs["lidar"][b], want, atol=2e-5)
            # human grid: cell (r, c) of the robot frame (x forward, y left) is occupied
            # if its centre is inside an observed human's disc or holds its centre
            g, res = sc.grid_size, sc.grid_resolution
            centres = (np.arange(g) + 0.5 - g / 2) * res
            grid = np.zeros((g, g))
            m = obs["human_mask"][b]
            rel = obs["humans"][b, m, :2].astype(float)
            fx = np.cos(th) * rel[:, 0] + np.sin(th) * rel[:, 1]
            fy = -np.sin(th) * rel[:, 0] + np.cos(th) * rel[:, 1]
            for hx, hy in zip(fx, fy, strict=True):
                inside = (centres[:, None] - hx) ** 2 + (centres[None, :] - hy) ** 2 <= hr ** 2
                holds = (np.abs(centres[:, None] - hx) <= res / 2) & \
                    (np.abs(centres[None, :] - hy) <= res / 2)
                grid[inside | holds] = 1.0
            np.testing.assert_array_equal(obs["human_grid"][b], grid)
            occupied += int(grid.sum())
            # obstacle edges: the rectangles' and the walls' segments, robot-relative
            em = obs["obstacle_edge_mask"][b]
            got = obs["obstacle_edges"][b, em].reshape(-1, 2, 2).astype(float)
            want_edges = ref.static_segments(rects, half) - [x, y]
            assert len(got) == len(want_edges)
            for seg in want_edges:  # each segment present once, either direction
                d = np.minimum(np.abs(got - seg).max((1, 2)),
                               np.abs(got - seg[::-1]).max((1, 2)))
                assert (d < 1e-4).sum() == 1, seg
            # obstacle circles: on the rectangle edges, covering them
            cm = obs["obstacle_circle_mask"][b]
            circ = obs["obstacle_circles"][b, cm, :2] + [x, y]
            rect_segs = ref.static_segments(rects, half)[:-4]
            for c in circ:
                assert min(ref.segment_distance(c, c, p0, p1) for p0, p1 in rect_segs) < 1e-4
            for p0, p1 in rect_segs:
                for u in np.linspace(0, 1, 9):
                    point = p0 + u * (p1 - p0)
                    gap = np.linalg.norm(circ - point, axis=1).min()
                    assert gap <= sc.obstacle_circle_spacing / 2 + 1e-4
            # obstacle vertices: each rectangle's corners (not the walls), robot-relative,
            # counter-clockwise, in the rectangles' order; padding zero and masked
            vm = obs["obstacle_vertex_mask"][b]
            assert vm.sum() == len(rects) and vm[:len(rects)].all()
            assert not obs["obstacle_vertices"][b, ~vm].any()
            corners = obs["obstacle_vertices"][b, vm].reshape(-1, 4, 2).astype(float) + [x, y]
            ends = ref.static_segments(rects, half)[:-4].reshape(-1, 2)
            for k, (cx, cy, hw, hh, _) in enumerate(rects):
                np.testing.assert_allclose(corners[k].mean(0), [cx, cy], atol=1e-4)
                px, py = corners[k, :, 0], corners[k, :, 1]
                area = 0.5 * (px @ np.roll(py, -1) - py @ np.roll(px, -1))
                assert area == pytest.approx(4 * hw * hh, rel=1e-4)  # > 0: counter-clockwise
                for c in corners[k]:
                    assert np.abs(ends - c).max(1).min() < 1e-4
        obs, *_ = env.step(rng.integers(0, 9, env.num_envs))
    assert occupied > 0
    base = BatchedNavEnv("train", num_envs=4)
    assert "lidar" not in base.reset(seed=0)[0]


def test_reactive_fraction_and_robot_visibility_masks():
    env = BatchedNavEnv("more_crowded", num_envs=256)
    env.reset(seed=0)
    s = env.state
    H = env.max_humans
    dyn = s.compute[:, :H]
    frac = s.reactive[:, :H][dyn].mean()
    assert 0.15 < frac < 0.25  # 20% of dynamic humans react to the robot
    # reactive humans see the robot (agent H), the others ignore it; nobody ignores humans
    assert np.array_equal(s.ignore[:, :H, H][dyn], ~s.reactive[:, :H][dyn])
    assert not s.ignore[:, :H, :H].any()
    static = s.active[:, :H] & ~s.compute[:, :H]
    assert static.any()
    pos0 = s.pos[:, :H].copy()
    for _ in range(5):
        env.step(np.full(256, 4))
    still = static & (s.step[:, None] == 5)
    assert np.array_equal(s.pos[:, :H][still], pos0[still])  # static humans never move


def test_humans_get_new_goals_on_arrival_and_when_stuck():
    over = {"humans.count_min": 1, "humans.count_max": 1, "humans.static_max": 0,
            "obstacles.count_min": 0, "obstacles.count_max": 0}
    env = BatchedNavEnv("train", num_envs=1, overrides=over, autoreset=False)
    env.reset(seed=4)
    s = env.state
    # arrival: put the goal right next to the human
    s.goal[0, 0] = s.pos[0, 0] + np.array([0.05, 0.0])
    old = s.goal[0, 0].copy()
    env.step(np.array([4]))
    assert not np.allclose(s.goal[0, 0], old)
    # stuck: the human cannot move (max speed 0) -> new goal at the next check
    env.reset(seed=5)
    s.max_speed[0, 0] = 0.0
    old = s.goal[0, 0].copy()
    changed_at = None
    for t in range(1, 40):
        env.step(np.array([4]))
        if not np.allclose(s.goal[0, 0], old):
            changed_at = t
            break
    assert changed_at == env.cfg.humans.stuck_window  # first check with a full window


@pytest.mark.parametrize("factor, stuck", [(0.5, True), (0.95, True), (1.05, False),
                                           (2.0, False)])
def test_stuck_rule_compares_the_window_mean_with_stuck_speed(factor, stuck):
    """A human walking steadily at ``factor`` x stuck_speed gets a new goal exactly when
    the first full window is checked if its mean speed is below stuck_speed, never
    otherwise (its goal is far enough not to be reached meanwhile)."""
    over = {"humans.count_min": 1, "humans.count_max": 1, "humans.static_max": 0,
            "humans.static_added": False, "humans.reactive_fraction": 0.0,
            "obstacles.count_min": 0, "obstacles.count_max": 0}
    env = BatchedNavEnv("train", num_envs=1, overrides=over, autoreset=False)
    env.reset(seed=5)
    s, h = env.state, env.cfg.humans
    speed = factor * h.stuck_speed
    s.pos[0, 0], s.goal[0, 0] = (-4.0, -4.0), (4.0, 4.0)  # 11 m away: never reached
    s.pos[0, 1] = (4.0, -4.0)  # the robot well out of the way
    s.max_speed[0, 0] = speed
    old = s.goal[0, 0].copy()
    changed_at = None
    for t in range(1, 3 * h.stuck_window + 1):
        env.step(np.array([4]))
        assert np.linalg.norm(s.vel[0, 0]) == pytest.approx(speed, rel=1e-6)
        if changed_at is None and not np.allclose(s.goal[0, 0], old):
            changed_at = t
    assert changed_at == (h.stuck_window if stuck else None)


@pytest.mark.parametrize("gap", [0.05, 0.2, 0.3])
def test_discomfort_term_is_the_shortfall_of_the_closest_distance(gap):
    """Within discomfort_dist (0.25 m) of a human or an obstacle the step's discomfort
    term is d_min - 0.25 (negative, the closer the worse); farther it is 0."""
    from worlds import custom_world

    # a static human `gap` m (surface to surface) ahead of a standing robot, and an
    # obstacle 0.6 m to its left: the human is the closest
    rr, hr = 0.2, 0.3
    env = custom_world("goal_seeker", [[0.0, 1.2, 0.2, 0.2, 0.0]], (0.0, 0.0), (-4.0, 0.0),
                       0.0, human=((rr + hr + gap, 0.0), (rr + hr + gap, 0.0)),
                       static_human=True)
    _, _, term, _, info = env.step(np.array([4]))  # keep v = w = 0: nobody moves
    assert not term[0]
    got = info["reward_terms"]["discomfort"][0]
    if gap < env.cfg.reward.discomfort_dist:
        assert got == pytest.approx(gap - env.cfg.reward.discomfort_dist, abs=1e-9)
        assert got < 0
    else:
        assert got == 0.0


def test_seeds_outside_the_int64_range_are_refused_not_wrapped():
    """env b gets seed + b: a seed whose last env would pass 2**63 - 1 would wrap into
    negative seeds (other envs' episodes); it is refused, as is a negative seed."""
    env = BatchedNavEnv("train", 4, autoreset=False)
    top = 2**63 - 4
    _, info = env.reset(seed=top)  # the last env's seed is 2**63 - 1: still a seed
    assert list(info["seeds"]) == [top, top + 1, top + 2, top + 3]
    for kwargs in ({"seed": top + 1}, {"seed": 2**63 - 2}, {"seed": -1},
                   {"seeds": [0, 1, 2, -3]}, {"seeds": [0, 1, 2, 2**64]}):
        with pytest.raises(ValueError, match=r"\[0, 2\*\*63\)"):
            env.reset(**kwargs)
    with pytest.raises(ValueError, match="must be 4 integers"):
        env.reset(seeds=[0.5, 1, 2, 3])


def test_a_first_kernel_call_that_compiles_is_announced(capsys, monkeypatch):
    """A first reset or step still running after COMPILE_NOTICE_AFTER_S is numba
    compiling a kernel set: it is said on stderr; a quick call says nothing."""
    import time

    from heightnav import _numba_cache

    monkeypatch.setattr(_numba_cache, "COMPILE_NOTICE_AFTER_S", 0.05)
    with _numba_cache.compile_notice("scenario 'slow'"):
        time.sleep(0.5)
    assert "compiling the simulator's kernels for scenario 'slow'" in capsys.readouterr().err
    with _numba_cache.compile_notice("scenario 'quick'"):
        pass
    time.sleep(0.2)
    assert capsys.readouterr().err == ""
    # the env arms the notice around the first reset and the first step only
    import contextlib

    from heightnav.sim import env as env_module

    armed = []
    monkeypatch.setattr(env_module, "compile_notice",
                        lambda what: armed.append(what) or contextlib.nullcontext())
    env = BatchedNavEnv("train", 2)
    for _ in range(2):
        env.reset(seed=0)
        env.step(np.zeros(2, np.int64))
    assert armed == ["scenario 'train' (reset)", "scenario 'train' (step)"]


def test_obstacle_circles_of_a_previous_world_never_linger():
    """Resetting into a world with fewer obstacle circles than the last one leaves no
    stale circle masked in: the mask holds exactly this world's circles and the slots
    after them are zero. The decreasing case must occur."""
    env = BatchedNavEnv("more_constrained", num_envs=1, overrides={
        "sensors.obstacle_circles": True}, autoreset=False)
    before, fewer = None, 0
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        n = int(env.state.n_circle_world[0])
        mask = obs["obstacle_circle_mask"][0]
        assert mask.sum() == n and mask[:n].all()
        assert not obs["obstacle_circles"][0, n:].any()
        if before is not None and n < before:
            fewer += 1
        before = n
    assert fewer >= 5, fewer


@pytest.mark.parametrize("scenario", ["more_crowded", "train"])
def test_humans_are_spawned_apart_by_two_radii_and_the_clearance(scenario):
    """Every pair of humans of every generated world starts at least 2 x radius +
    the placement margin apart; the closest pairs come near that bound, so the rule is
    what keeps them apart (not a sparse crowd)."""
    from heightnav.sim.placement import _CLEAR

    env = BatchedNavEnv(scenario, num_envs=64, autoreset=False)
    bound = 2 * env.cfg.humans.radius + _CLEAR
    closest, pairs = np.inf, 0
    for seed in range(0, 64 * 6, 64):
        env.reset(seed=seed)
        s = env.state
        for b in range(env.num_envs):
            p = s.pos[b, :env.max_humans][s.active[b, :env.max_humans]]
            d = np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(len(p), 1)]
            if d.size:
                assert d.min() >= bound - 1e-9, (seed + b, d.min(), bound)
                closest = min(closest, d.min())
                pairs += d.size
    assert pairs > 1000 and closest < bound + 0.05, (pairs, closest)


def test_without_a_start_goal_box_the_goal_is_any_direction_at_the_set_distance():
    """robot.start_goal_box: 0: the goal lies at a distance in [goal_dist_min,
    goal_dist_max] from the start, in a random direction: bearings in all four
    quadrants, distances spread across the range."""
    env = BatchedNavEnv("train", num_envs=64, overrides={"robot.start_goal_box": 0.0},
                        autoreset=False)
    r = env.cfg.robot
    dist, quadrants = [], set()
    for seed in range(0, 64 * 4, 64):
        env.reset(seed=seed)
        placed = env.state.fallbacks[:, FALLBACK_NAMES.index("robot_placement_failed")] == 0
        start, goal = env.state.pos[:, -1], env.state.goal[:, -1]
        d = (goal - start)[placed]
        dist += list(np.linalg.norm(d, axis=1))
        quadrants |= {(bool(x > 0), bool(y > 0)) for x, y in d}
    dist = np.array(dist)
    assert len(dist) > 200
    assert dist.min() >= r.goal_dist_min - 1e-9 and dist.max() <= r.goal_dist_max + 1e-9
    assert len(quadrants) == 4, quadrants
    if r.goal_dist_max > r.goal_dist_min:
        span = r.goal_dist_max - r.goal_dist_min
        assert dist.max() - dist.min() > 0.5 * span, (dist.min(), dist.max())
