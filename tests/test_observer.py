"""Deployment observations equal the simulator's for the same world."""

import numpy as np
import pytest

from heightnav.deploy.observer import DeployObserver, HumanTracker
from heightnav.sim.env import BatchedNavEnv


@pytest.mark.parametrize("overrides", [{}, {"sensors.detection_fov": 120.0,
                                            "sensors.detection_range_max": 6.0}])
def test_observer_reproduces_the_simulator_observation(overrides):
    env = BatchedNavEnv("train", 1, overrides={"sensors.occlusion": False, **overrides})
    obs, _ = env.reset(seed=21)
    s = env.state
    h = env.max_humans
    observer = DeployObserver(env.cfg, s.rects[0, :s.n_rects[0]],
                              arena_half=env.cfg.world.arena_size / 2, velocities="given")
    rng = np.random.default_rng(0)
    for step in range(30):
        active = s.active[0, :h]
        got = observer.observation((s.pos[0, h, 0], s.pos[0, h, 1], s.theta[0]), s.v[0], s.w[0],
                                   s.goal[0, h], s.pos[0, :h][active], 0.1 * step,
                                   people_velocities=s.vel[0, :h][active])
        for key in ("robot", "point_cloud", "humans", "human_mask"):
            np.testing.assert_array_equal(got[key], obs[key], err_msg=f"{key} at step {step}")
        obs, *_ = env.step(rng.integers(0, 9, 1))
        if s.outcome[0]:
            break


def test_tracker_velocities_by_finite_differences():
    tracker = HumanTracker(gate=0.6, smoothing=1.0)
    p = np.array([[0.0, 0.0], [3.0, 1.0]])
    v = np.array([[0.5, 0.0], [0.0, -0.4]])
    assert np.array_equal(tracker.update(p, 0.0), np.zeros((2, 2)))
    # next frame: order swapped and one new person far away
    nxt = np.array([p[1] + 0.1 * v[1], [9.0, 9.0], p[0] + 0.1 * v[0]])
    est = tracker.update(nxt, 0.1)
    np.testing.assert_allclose(est, [v[1], [0.0, 0.0], v[0]], atol=1e-9)


def test_bad_inputs_are_rejected():
    env = BatchedNavEnv("train", 1)
    env.reset(seed=1)
    observer = DeployObserver(env.cfg, env.state.rects[0, :1])
    with pytest.raises(ValueError, match="pose"):
        observer.observation((np.nan, 0.0, 0.0), 0.0, 0.0, (1.0, 1.0), np.zeros((0, 2)), 0.0)
    # NaN detections are dropped, not propagated
    out = observer.observation((0.0, 0.0, 0.0), 0.0, 0.0, (1.0, 1.0),
                               np.array([[np.nan, 1.0], [1.0, 0.0]]), 0.0)
    assert out["human_mask"].sum() == 1 and np.isfinite(out["humans"]).all()
