"""Model-based planners: action mapping, A* vs Dijkstra, goal reaching, clearance."""

import heapq
import math

import numpy as np
import pytest
from worlds import custom_world as _custom_world

from heightnav.policies import make
from heightnav.policies.astar import GridPlanner, astar_grid, pure_pursuit_subgoal, waypoints
from heightnav.policies.planners import holonomic_to_unicycle
from heightnav.sim.actions import nearest_actions as best_actions
from heightnav.sim.env import BatchedNavEnv

PLANNERS = ("dwa", "orca", "social_force", "astar")


# ------------------------------------------------------------------ action mapping

def test_mapping_picks_the_closest_reachable_action():
    rng = np.random.default_rng(0)
    n = 500
    v, w = rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n)
    v_des, w_des = rng.uniform(-0.8, 0.8, n), rng.uniform(-1.5, 1.5, n)
    got = best_actions(v_des, w_des, v, w, 0.05, 0.1, 0.5, 1.0)
    for b in range(n):
        nv = np.clip(v[b] + (np.arange(9) // 3 - 1) * 0.05, -0.5, 0.5)
        nw = np.clip(w[b] + (np.arange(9) % 3 - 1) * 0.1, -1, 1)
        cost = ((nv - v_des[b]) / 0.5) ** 2 + ((nw - w_des[b]) / 1.0) ** 2
        assert cost[got[b]] <= cost.min() + 1e-12
    # an exactly reachable command gives that action
    a = best_actions(np.array([0.25]), np.array([0.4]), np.array([0.2]), np.array([0.5]),
                     0.05, 0.1, 0.5, 1.0)
    assert a[0] == 2 * 3 + 0  # dv = +1, dw = -1


def test_holonomic_command_turns_towards_it():
    v, w = holonomic_to_unicycle(np.array([0.0, 0.4, -0.4]), np.array([0.4, 0.0, 0.0]),
                                 np.zeros(3), 0.5, 1.0, 0.5, False)
    assert w[0] == 1.0 and abs(v[0]) < 1e-12  # 90 deg left: turn, no forward speed
    assert v[1] == pytest.approx(0.4) and w[1] == 0.0
    assert v[2] == 0.0  # behind: no reversing unless allowed


# ------------------------------------------------------------------ A*

def _dijkstra(cost, start, goal):
    rows, cols = cost.shape
    best = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) == goal:
            return d
        if d > best[(r, c)]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nr, nc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols):
                    continue
                if not math.isfinite(cost[nr, nc]):
                    continue
                if dr and dc and not (math.isfinite(cost[r, nc]) and math.isfinite(cost[nr, c])):
                    continue
                nd = d + (math.sqrt(2) if dr and dc else 1.0) * (1 + cost[nr, nc])
                if nd < best.get((nr, nc), math.inf):
                    best[(nr, nc)] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
    return math.inf


@pytest.mark.parametrize("seed", range(12))
def test_astar_cost_equals_brute_force_dijkstra(seed):
    rng = np.random.default_rng(seed)
    rows, cols = rng.integers(5, 25, 2)
    cost = rng.uniform(0, 3, (rows, cols))
    cost[rng.random((rows, cols)) < 0.3] = np.inf
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    goal = (int(rng.integers(rows)), int(rng.integers(cols)))
    cost[start], cost[goal] = 0.0, 0.0
    got, path = astar_grid(cost, *start, *goal)
    want = _dijkstra(cost, start, goal)
    if math.isinf(want):
        assert math.isinf(got) and len(path) == 0
        return
    assert got == pytest.approx(want, rel=1e-9)
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    # the returned path really has that cost
    total = 0.0
    for (r0, c0), (r1, c1) in zip(path[:-1], path[1:], strict=True):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1
        total += (math.sqrt(2) if r1 != r0 and c1 != c0 else 1.0) * (1 + cost[r1, c1])
    assert total == pytest.approx(got, rel=1e-9)


def test_unreachable_goal_is_a_clear_no_path():
    half = 3.0
    # a wall of rectangles across the arena
    rects = np.array([[0.0, 0.0, 0.2, half, 0.0]])
    res = GridPlanner(half, 0.2).plan(rects, 1, (-2.0, 0.0), (2.0, 0.0))
    assert not res.found and res.reason == "no path" and len(res.points) == 0
    res = GridPlanner(half, 0.2).plan(rects, 1, (0.0, 0.0), (2.0, 0.0))
    assert not res.found and "start too close" in res.reason


def test_waypoints_and_pure_pursuit():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    wp = waypoints(path, 6)
    assert wp.shape == (6, 2) and np.allclose(wp[-1], [1.0, 2.0])
    assert np.allclose(wp[0], [0.5, 0.0])
    dense = np.stack([np.linspace(0, 5, 51), np.zeros(51)], 1)
    sub = pure_pursuit_subgoal(dense, np.array([1.0, 0.3]), 1.0)
    assert sub[0] == pytest.approx(2.1, abs=0.11)


# ------------------------------------------------------------------ closed loop

def _run(name, env, steps=400):
    planner = make(name, env)
    obs = env._copy_obs()
    min_human = math.inf
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(planner(obs))
        s = env.state
        h = s.pos.shape[1] - 1
        if h > 0:
            min_human = min(min_human, float(np.linalg.norm(s.pos[0, 0] - s.pos[0, h])))
        if term[0] or trunc[0]:
            return info["episodes"][0], min_human
    return {"outcome": "unfinished"}, min_human


@pytest.mark.parametrize("name", PLANNERS)
def test_planner_reaches_the_goal_in_an_empty_arena(name):
    env = _custom_world(name, [], (-4.0, -3.0), (3.0, 2.5), 2.0)
    record, _ = _run(name, env)
    assert record["outcome"] == "success", record


CORRIDOR = [[0.0, 1.0, 3.0, 0.3, 0.0], [0.0, -1.0, 3.0, 0.3, 0.0]]  # 1.4 m wide gap


@pytest.mark.parametrize("name", PLANNERS)
def test_planner_drives_through_a_corridor(name):
    env = _custom_world(name, CORRIDOR, (-4.5, 0.0), (4.5, 0.2), 0.3)
    record, _ = _run(name, env)
    assert record["outcome"] == "success", record


CROSSING_STARTS = (-4.3, -4.6, -4.9, -5.2)  # the human reaches the robot's line in time


@pytest.mark.parametrize("name", ["dwa", "orca"])
@pytest.mark.parametrize("y0", CROSSING_STARTS)
def test_planner_keeps_clear_of_a_crossing_human(name, y0):
    # the human walks across the robot's straight line to the goal, ignoring the robot
    env = _custom_world(name, [], (-4.0, 0.0), (4.0, 0.0), 0.0, human=((0.5, y0), (0.5, 5.0)))
    record, min_dist = _run(name, env)
    assert record["outcome"] == "success", record
    assert min_dist > 0.2 + 0.3  # bodies never touched


def test_the_crossing_human_really_blocks_a_robot_that_ignores_humans():
    outcomes = []
    for y0 in CROSSING_STARTS:
        env = _custom_world("astar", [], (-4.0, 0.0), (4.0, 0.0), 0.0,
                            human=((0.5, y0), (0.5, 5.0)))
        outcomes.append(_run("astar", env)[0]["outcome"])
    assert outcomes == ["collision_human"] * len(CROSSING_STARTS)


def test_final_obs_of_an_ended_episode_carries_that_episodes_plan():
    """The truncation bootstrap values the ending episode: its final observation's
    waypoints and sub-goal come from the ending episode's path, not from the next
    episode the env has already reset to (the bug of issue 17)."""
    from heightnav.policies.astar import PlannerObservations

    env = PlannerObservations(BatchedNavEnv("hallway", 6, autoreset=True,
                                            overrides={"world.max_steps": 15}),
                              ("waypoints", "subgoal"), lookahead=1.5)
    obs, _ = env.reset(seed=7)
    shapes = env.observation_shapes()
    assert set(obs) == set(shapes)  # the wrapper's shapes are what it returns
    for k, (shape, dtype) in shapes.items():
        assert obs[k].shape == (env.num_envs, *shape) and obs[k].dtype == dtype, k
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(40):
        before = {k: obs[k].copy() for k in ("waypoints", "subgoal")}
        paths = [env.inputs.follower.path(b).copy() for b in range(env.num_envs)]
        obs, _, _, _, info = env.step(rng.integers(0, 9, env.num_envs))
        for b in np.flatnonzero(info["done"]):
            final = info["final_obs"]
            np.testing.assert_array_equal(final["waypoints"][b], before["waypoints"][b])
            expected = pure_pursuit_subgoal(paths[b], final["robot"][b, :2].astype(float), 1.5)
            np.testing.assert_allclose(final["subgoal"][b], expected, atol=1e-6)
            # the env has moved on: the new episode's plan is another one
            assert not np.array_equal(obs["waypoints"][b], final["waypoints"][b])
            checked += 1
    assert checked >= 6


def test_stand_still_commands_rest_from_any_motion():
    """The unavoidable-collision baseline: from any commanded (v, w) it brakes to 0 at the
    rate the action space allows and then stays there."""
    from heightnav.policies import make
    from heightnav.sim.env import BatchedNavEnv

    env = BatchedNavEnv("train", 4, overrides={"world.max_steps": 60})
    policy = make("stand_still", env)
    obs, _ = env.reset(seed=0)
    for _ in range(5):  # get moving first
        obs, *_ = env.step(np.array([8, 6, 2, 0]))
    assert np.abs(env.state.v).min() > 0 and np.abs(env.state.w).min() > 0
    for _ in range(25):
        obs, *_ = env.step(policy(obs))
    # summed deltas of 0.05 leave ~1e-17 (the Jackal's spin rule has the same tolerance)
    np.testing.assert_allclose(env.state.v, 0.0, atol=1e-12)
    np.testing.assert_allclose(env.state.w, 0.0, atol=1e-12)


def test_the_authors_waypoint_reward_pays_once_per_waypoint_reached():
    """reward.waypoint_reward (the authors' A*+CNN): the A* follower walks its path; the
    reward with the bonus minus the reward without it is 0 or the bonus at every step,
    at most 6 per episode (one per waypoint, each within two robot radii when paid), and
    the episodes it finishes collect some; off (0) the rewards are the plain ones."""
    from heightnav.policies.astar import PlannerObservations

    def env_with(bonus):
        return PlannerObservations(BatchedNavEnv(
            "hallway", 4, autoreset=True, overrides={"reward.waypoint_reward": bonus,
                                                     "world.max_steps": 120}),
            ("waypoints",), lookahead=0.8)

    paid, plain = env_with(1.0), env_with(0.0)
    obs, _ = paid.reset(seed=3)
    plain.reset(seed=3)
    planner = make("astar", paid.unwrapped)
    reach = 2 * paid.unwrapped.cfg.robot.radius
    per_episode, totals = np.zeros(4), []
    for _ in range(400):
        actions = planner(obs)
        shown = obs["waypoints"].copy()
        obs, r_paid, _, _, info = paid.step(actions)
        _, r_plain, _, _, _ = plain.step(actions)
        extra = r_paid - r_plain
        assert np.isin(np.round(extra, 5), [0.0, 1.0]).all()
        robot = obs["robot"].copy()
        if info["done"].any():  # an ended episode was paid where it ended
            robot[info["done"]] = info["final_obs"]["robot"][info["done"]]
        for b in np.flatnonzero(extra > 0.5):  # a waypoint within reach when paid
            assert np.linalg.norm(shown[b] - robot[b, :2], axis=1).min() < reach + 1e-6
        per_episode += extra
        for b in np.flatnonzero(info["done"]):
            totals.append(per_episode[b])
            per_episode[b] = 0.0
    assert len(totals) >= 4 and max(totals) <= 6 and sum(totals) >= 4
