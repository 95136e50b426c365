"""The paper's baselines (dwa_reference, orca_reference) against plain re-statements of the
authors' rules: ORCA through the RVO2 library itself (pyrvo), DWA as a straightforward
per-candidate loop over Python lists. Actions must agree step by step over real episodes."""

import math

import numpy as np
import pytest

from heightnav.policies import make
from heightnav.sim.env import BatchedNavEnv

# the reference's action order: index k -> (dv, dw) = ((1 - k // 3) 0.05, (1 - k % 3) 0.1)
REF_DELTAS = [((1 - k // 3) * 0.05, (1 - k % 3) * 0.1) for k in range(9)]


def ours_from_ref(k):
    dv, dw = round(REF_DELTAS[k][0] / 0.05), round(REF_DELTAS[k][1] / 0.1)
    return 3 * (dv + 1) + (dw + 1)


def _drive(policy_name, check, n_envs=4, steps=80, seed=123):
    env = BatchedNavEnv("train", n_envs, autoreset=True)
    obs, _ = env.reset(seed=seed)
    policy = make(policy_name, env)
    agree = total = 0
    for _ in range(steps):
        actions = policy(obs)
        for b in range(n_envs):
            agree += int(check(env, b) == actions[b])
            total += 1
        obs, *_ = env.step(actions)
    return agree / total


def test_orca_reference_matches_rvo2_driven_as_the_authors_do():
    pyrvo = pytest.importorskip("pyrvo", reason="the RVO2 reference (pip install --no-deps pyrvo)")

    def authors_action(env, b):
        s, cfg = env.state, env.cfg
        h = s.pos.shape[1] - 1
        humans = [i for i in range(h) if s.active[b, i]]
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(cfg.world.time_step)
        radius = cfg.robot.radius + 0.01 + 0.1
        v = s.exec_vw[b, 0]  # the robot's measured speed
        th = s.theta[b]
        sim.add_agent(tuple(s.pos[b, h]), 10.0, max(1, len(humans)), 5.0, 5.0, radius,
                      cfg.robot.max_speed, (v * math.cos(th), v * math.sin(th)))
        for i in humans:
            sim.add_agent(tuple(s.pos[b, i]), 10.0, max(1, len(humans)), 5.0, 5.0,
                          cfg.humans.radius + 0.11, 1.0, tuple(s.vel[b, i]))
        for k in range(s.n_rects[b]):
            cx, cy, hw, hh, _ = s.rects[b, k]
            sim.add_obstacle([(cx - hw, cy - hh), (cx + hw, cy - hh), (cx + hw, cy + hh),
                              (cx - hw, cy + hh)])
        sim.process_obstacles()
        to_goal = s.goal[b, h] - s.pos[b, h]
        dist = np.linalg.norm(to_goal)
        sim.set_agent_pref_velocity(0, tuple(to_goal / dist if dist > 1.0 else to_goal))
        for j, i in enumerate(humans):
            sim.set_agent_pref_velocity(j + 1, tuple(s.vel[b, i]))
        sim.do_step()
        vx, vy = sim.get_agent_velocity(0).to_tuple()
        head = (math.atan2(vy, vx) - th + math.pi) % (2 * math.pi) - math.pi
        target = (math.hypot(vx, vy) - s.v[b], head / cfg.world.time_step - s.w[b])
        costs = [(target[0] - dv) ** 2 + (target[1] - dw) ** 2 for dv, dw in REF_DELTAS]
        return ours_from_ref(int(np.argmin(costs)))

    assert _drive("orca_reference", authors_action) >= 0.99


def _authors_dwa(env, b):
    """The authors' DWA, restated candidate by candidate (crowd_nav/policy/dwa.py)."""
    s, cfg = env.state, env.cfg
    rr, hr, dt = cfg.robot.radius, cfg.humans.radius, cfg.world.time_step
    h = s.pos.shape[1] - 1

    def outline(x0, y0, x1, y1):
        pts = [(x1, y1)]
        for x in np.arange(x0, x1, rr):
            pts += [(x, y0), (x, y1)]
        for y in np.arange(y0, y1, rr):
            pts += [(x0, y), (x1, y)]
        return pts

    ob = []
    for k in range(s.n_rects[b]):
        cx, cy, hw, hh, _ = s.rects[b, k]
        ob += outline(cx - hw, cy - hh, cx + hw, cy + hh)
    theta = math.acos((2 * hr * hr - rr * rr) / (2 * hr * hr))
    for i in range(h):
        if s.active[b, i]:
            px, py = s.pos[b, i]
            ob.append((px, py + hr))
            for m in range(int(math.floor(2 * math.pi / theta))):
                ang = theta * (m + 1)
                ob.append((px + math.sin(ang) * hr, py + math.cos(ang) * hr))
    ob += outline(-6.0, -6.0, 6.0, 6.0)
    ob = np.array(ob)
    x0 = [s.pos[b, h, 0], s.pos[b, h, 1], s.theta[b], s.exec_vw[b, 0], s.exec_vw[b, 1]]
    window = [max(-0.5, x0[3] - 0.5 * dt), min(0.5, x0[3] + 0.5 * dt),
              max(-1.0, x0[4] - 1.0 * dt), min(1.0, x0[4] + 1.0 * dt)]
    best, best_cost = 4, float("inf")
    for i, dv in enumerate((-1, 0, 1)):
        v_d = x0[3] + dv * 0.05
        if not window[0] <= v_d <= window[1]:
            continue
        v = x0[3] + (-(0.85 / 3.65) * x0[3] + v_d / 3.65) * dt * 4.0
        for j, dw in enumerate((-1, 0, 1)):
            w_d = x0[4] + dw * 0.1
            if not window[2] <= w_d <= window[3]:
                continue
            w = x0[4] + (-(0.22 / 4.51) * x0[4] + w_d / 4.51) * dt * 4.0
            traj, x, time = [x0[:3]], list(x0[:3]), 0.0
            while time <= 0.5:
                x[2] += w * dt
                x[0] += v * math.cos(x[2]) * dt
                x[1] += v * math.sin(x[2]) * dt
                traj.append(list(x))
                time += dt
            traj = np.array(traj)
            r = np.hypot(traj[:, 0][None] - ob[:, 0][:, None], traj[:, 1][None] - ob[:, 1][:, None])
            ob_cost = float("inf") if (r <= rr).any() else 1.0 / r.min()
            gx, gy = s.goal[b, h]
            err = math.atan2(gy - traj[-1, 1], gx - traj[-1, 0]) - traj[-1, 2]
            cost = 0.1 * abs(math.atan2(math.sin(err), math.cos(err))) + 0.8 * (0.5 - v) + ob_cost
            if best_cost >= cost:
                best_cost, best = cost, 3 * i + j
                if abs(v) < 0.008 and abs(x0[3]) < 0.008:
                    best = ours_from_ref(2)  # the reference's stuck action
    return best


def test_dwa_reference_matches_the_authors_rules():
    assert _drive("dwa_reference", _authors_dwa, n_envs=3, steps=60) >= 0.99


def test_reference_planners_are_labelled_and_refuse_rotated_obstacles():
    from heightnav.eval.report import method_label

    assert method_label("dwa") == "DWA (tuned)"
    assert method_label("orca_reference") == "ORCA (paper's)"
    env = BatchedNavEnv("train", 2)
    with pytest.raises(ValueError, match="axis-aligned"):
        make("dwa_reference", BatchedNavEnv("train", 1, overrides={"obstacles.rotate": True}))
    assert make("orca_reference", env)(env.reset(seed=0)[0]).shape == (2,)
