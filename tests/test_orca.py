"""ORCA against the reference RVO2 library (pyrvo), and the ignore-mask semantics."""

import numpy as np
import pytest

from heightnav.sim.orca import orca_velocities

pyrvo = pytest.importorskip("pyrvo", reason="the RVO2 reference (pip install --no-deps pyrvo)")

TIME_STEP = 0.1


def _rect(cx, cy, w, h):
    return np.array([[cx - w / 2, cy - h / 2], [cx + w / 2, cy - h / 2],
                     [cx + w / 2, cy + h / 2], [cx - w / 2, cy + h / 2]])


def _scene(rng, n_agents=12, n_obstacles=5):
    obstacles, boxes = [], []
    for _ in range(n_obstacles):
        c = rng.uniform(-4, 4, 2)
        size = rng.uniform(0.3, 2, 2)
        obstacles.append(_rect(*c, *size))
        boxes.append((c, size / 2))
    pos = []
    while len(pos) < n_agents:
        p = rng.uniform(-5, 5, 2)
        if all(np.linalg.norm(p - q) > 0.7 for q in pos) and all(
                np.any(np.abs(p - c) > h + 0.35) for c, h in boxes):
            pos.append(p)
    pos = np.array(pos)
    goals = -pos + rng.normal(0, 0.5, pos.shape)
    vel = rng.normal(0, 0.3, pos.shape)
    return pos, vel, goals, np.full(n_agents, 0.3), rng.uniform(0.4, 0.6, n_agents), obstacles


def _pref(goals, pos, speed):
    d = goals - pos
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return d / np.maximum(n, 1e-9) * np.minimum(speed[:, None], n)


def _rvo_sim(pos, vel, radii, speeds, obstacles, horizon=5.0, horizon_obst=5.0):
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(TIME_STEP)
    for i in range(len(pos)):
        sim.add_agent(tuple(pos[i]), 10.0, 10, horizon, horizon_obst, float(radii[i]),
                      float(speeds[i]), tuple(vel[i]))
    for o in obstacles:
        sim.add_obstacle([tuple(v) for v in o])
    sim.process_obstacles()
    return sim


def _rvo_state(sim, n):
    p = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)])
    v = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)])
    return p, v


def test_per_step_velocities_match_rvo2():
    """From RVO2's own state at every step of 100-step rollouts (20 random crowds with
    obstacles), our velocities agree to 1e-3 m/s for >= 99% of agent-steps."""
    errors = _per_step_errors(np.random.default_rng(0), scenes=20, steps=100)
    assert np.mean(errors < 1e-3) >= 0.99, np.mean(errors < 1e-3)


def _per_step_errors(rng, scenes, steps, horizon=5.0, horizon_obst=5.0):
    """|ours - RVO2| per agent-step, our velocities computed from RVO2's own state."""
    errors = []
    for _ in range(scenes):
        pos, vel, goals, radii, speeds, obstacles = _scene(rng)
        sim = _rvo_sim(pos, vel, radii, speeds, obstacles, horizon, horizon_obst)
        for _ in range(steps):
            p, v = _rvo_state(sim, len(pos))
            pref = _pref(goals, p, speeds)
            ours = orca_velocities(p, v, pref, radii, speeds, obstacles, time_step=TIME_STEP,
                                   time_horizon=horizon, time_horizon_obst=horizon_obst)
            for i in range(len(pos)):
                sim.set_agent_pref_velocity(i, tuple(pref[i]))
            sim.do_step()
            _, ref = _rvo_state(sim, len(pos))
            errors.append(np.linalg.norm(ours - ref, axis=1))
    return np.concatenate(errors)


@pytest.mark.parametrize("horizon, horizon_obst", [(2.0, 6.0), (6.0, 1.0)])
def test_unequal_time_horizons_match_rvo2(horizon, horizon_obst):
    """The agent and obstacle horizons each enter their own constraints: with them
    unequal (either way round), per-step velocities still agree with RVO2."""
    errors = _per_step_errors(np.random.default_rng(2), scenes=10, steps=60,
                              horizon=horizon, horizon_obst=horizon_obst)
    assert np.mean(errors < 1e-3) >= 0.99, np.mean(errors < 1e-3)


def test_free_running_trajectories_match_rvo2():
    """Independent 100-step rollouts stay within 1e-2 m of RVO2 for >= 95% of agents.

    The rest diverge where RVO2's float32 and our float64 fall on different sides of a
    branch (measured: agents pressed exactly to contact, |p_i - p_j| = r_i + r_j)."""
    rng = np.random.default_rng(1)
    within = []
    for _ in range(20):
        pos, vel, goals, radii, speeds, obstacles = _scene(rng)
        sim = _rvo_sim(pos, vel, radii, speeds, obstacles)
        p, v = pos.copy(), vel.copy()
        worst = np.zeros(len(pos))
        for _ in range(100):
            rp, _ = _rvo_state(sim, len(pos))
            for i in range(len(pos)):
                sim.set_agent_pref_velocity(i, tuple(_pref(goals, rp, speeds)[i]))
            sim.do_step()
            v = orca_velocities(p, v, _pref(goals, p, speeds), radii, speeds, obstacles)
            p = p + TIME_STEP * v
            rp, _ = _rvo_state(sim, len(pos))
            worst = np.maximum(worst, np.linalg.norm(p - rp, axis=1))
        within.append(worst < 1e-2)
    within = np.concatenate(within)
    assert within.mean() >= 0.95, within.mean()


def test_ignore_mask_equals_removing_the_agent():
    rng = np.random.default_rng(2)
    pos, vel, goals, radii, speeds, obstacles = _scene(rng, n_agents=6)
    pref = _pref(goals, pos, speeds)
    ignore = np.zeros((6, 6), bool)
    ignore[0, 5] = True  # agent 0 does not see agent 5
    masked = orca_velocities(pos, vel, pref, radii, speeds, obstacles, ignore=ignore)
    removed = orca_velocities(pos[:5], vel[:5], pref[:5], radii[:5], speeds[:5], obstacles)
    assert np.allclose(masked[0], removed[0], atol=1e-12)
    # head-on pair: the agent that sees the other swerves, the one that ignores it not
    p = np.array([[0.0, 0.0], [1.0, 0.01]])
    v = np.array([[0.5, 0.0], [-0.5, 0.0]])
    r = np.full(2, 0.3)
    s = np.full(2, 0.5)
    ign = np.array([[False, True], [False, False]])
    new = orca_velocities(p, v, v, r, s, [], ignore=ign)
    assert np.allclose(new[0], v[0])  # blind to agent 1: keeps its preferred velocity
    assert abs(new[1, 1]) > 0.05  # sees agent 0 and takes the whole avoidance


def test_input_validation():
    z = np.zeros((2, 2))
    with pytest.raises(ValueError, match="radii must have shape"):
        orca_velocities(z, z, z, np.ones(3), np.ones(2), [])
    with pytest.raises(ValueError, match="NaN"):
        orca_velocities(np.full((2, 2), np.nan), z, z, np.ones(2), np.ones(2), [])
    with pytest.raises(ValueError, match="ignore must have shape"):
        orca_velocities(np.eye(2), z, z, np.ones(2) * 0.1, np.ones(2), [],
                        ignore=np.zeros((3, 3), bool))


def _dense_crowd(rng, n=20, spread=3.0, radius=0.15):
    pos = []
    while len(pos) < n:
        p = rng.uniform(-spread / 2, spread / 2, 2)
        if all(np.linalg.norm(p - q) > 2 * radius + 0.05 for q in pos):
            pos.append(p)
    pos = np.array(pos)
    return pos, rng.normal(0, 0.3, pos.shape), -pos + rng.normal(0, 0.3, pos.shape)


def test_only_the_k_nearest_neighbours_constrain_an_agent_in_a_dense_crowd():
    """20 agents within 3 m, max_neighbors 3: each agent reacts to its 3 nearest only.
    Against RVO2 with the same cap, and against our own run that masks out all but the 3
    nearest; and the cap must matter here (with 19 neighbours the velocities differ),
    or the test would not reach the rule."""
    rng = np.random.default_rng(5)
    k, checked, capped_mattered = 3, 0, 0
    for _ in range(10):
        pos, vel, goals = _dense_crowd(rng)
        n = len(pos)
        radii, speeds = np.full(n, 0.15), np.full(n, 0.5)
        pref = _pref(goals, pos, speeds)
        capped = orca_velocities(pos, vel, pref, radii, speeds, [], time_step=TIME_STEP,
                                 max_neighbors=k)
        every = orca_velocities(pos, vel, pref, radii, speeds, [], time_step=TIME_STEP,
                                max_neighbors=n - 1)
        dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        np.fill_diagonal(dist, np.inf)
        nearest = np.argsort(dist, axis=1)[:, :k]
        ignore = np.ones((n, n), bool)
        np.put_along_axis(ignore, nearest, False, axis=1)
        masked = orca_velocities(pos, vel, pref, radii, speeds, [], time_step=TIME_STEP,
                                 max_neighbors=n - 1, ignore=ignore)
        np.testing.assert_allclose(capped, masked, atol=1e-9)
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(TIME_STEP)
        for i in range(n):
            sim.add_agent(tuple(pos[i]), 10.0, k, 5.0, 5.0, 0.15, 0.5, tuple(vel[i]))
            sim.set_agent_pref_velocity(i, tuple(pref[i]))
        sim.do_step()
        ref = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)])
        assert np.mean(np.linalg.norm(capped - ref, axis=1) < 1e-3) >= 0.95
        checked += n
        capped_mattered += int(np.sum(np.linalg.norm(capped - every, axis=1) > 1e-3))
    assert checked == 200 and capped_mattered >= 20, capped_mattered
