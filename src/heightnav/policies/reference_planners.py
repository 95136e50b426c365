"""The paper's DWA and ORCA baselines as the authors ran them (Table II's rows).

heightnav's own ``dwa`` and ``orca`` (:mod:`.planners`) are tuned planners, much stronger
than the ones behind the paper's numbers (DWA 0.16, ORCA 0.34 success). These two follow
the behaviour of the authors' code (CrowdNav_HEIGHT; read there, written here):

``dwa_reference`` (``crowd_nav/policy/dwa.py``, settings ``crowd_nav/configs/config.py:502``)
    Only the 9 next actions are candidates. From the robot's *measured* (v, w) each
    candidate's target (v_d, w_d) = measured +- one action step goes through a first-order
    TurtleBot response model (v + (v_d / 3.65 - 0.85 / 3.65 v) dt 4, likewise w with
    4.51 / 0.22), is held for a 0.5 s look-ahead (6 Euler steps, heading first), and is
    scored 0.1 |goal heading error at the end| + 0.8 (v_max - v) + 1 / (nearest obstacle
    point) - infinite when any point of the rollout, its start included, is within the
    robot radius of one. Obstacle points: rectangle edges and the 12 m boundary sampled
    every robot radius, every human (ground truth, standing still) as points on its
    circle. Ties go to the later candidate; a candidate with |v| and the measured |v|
    both under 0.008 m/s is replaced by the "stuck" action (+dv, -dw).

``orca_reference`` (branch ``jackal``, ``crowd_nav/policy/orca_baseline.py:82-158``)
    One ORCA step for the robot among every human (ground truth position and velocity,
    assumed to keep it) and the exact obstacle rectangles (no arena walls), 10 m neighbour
    distance, 5 s / 5 s horizons, radii + 0.11 m, robot top speed v_max, preferred
    velocity towards the goal at 1 m/s (less within the last metre). The result becomes
    v_des = |v_orca| (never reverse, no projection on the heading) and w_des = heading
    error / time step; the action is the one whose (dv, dw) is nearest to
    (v_des - v, w_des - w) of the *commanded* velocity, first minimum in the reference's
    action order.

Both read the simulator's ground truth (``env.state``), as the authors' do.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..sim.actions import N_ACTIONS, action_deltas
from ..sim.orca import orca_batch

# the reference's action order: index k -> (dv sign, dw sign) = (1 - k // 3, 1 - k % 3).
# Its discretisation (unnormalized squared error of the deltas, this order for ties) is
# the authors' rule, kept on purpose; heightnav's planners use sim.actions.nearest_actions.
_REF_ORDER = np.array([3 * (1 - k // 3 + 1) + (1 - k % 3 + 1) for k in range(N_ACTIONS)],
                      np.int64)
_STUCK_ACTION = 3 * 2 + 0  # +dv, -dw (the reference's stuck_action 2)


@njit(cache=True)
def _edge_points(x0, y0, x1, y1, spacing, out, n):
    """The reference's sampling of an axis-aligned rectangle's outline: corner (x1, y1),
    then points every ``spacing`` along the bottom and top edges, then along the left and
    right ones (the reference skips repeated points; kept here, they cannot change the
    nearest distance)."""
    out[n, 0], out[n, 1] = x1, y1
    n += 1
    k = 0
    while x0 + k * spacing < x1:
        x = x0 + k * spacing
        out[n, 0], out[n, 1] = x, y0
        out[n + 1, 0], out[n + 1, 1] = x, y1
        n += 2
        k += 1
    k = 0
    while y0 + k * spacing < y1:
        y = y0 + k * spacing
        out[n, 0], out[n, 1] = x0, y
        out[n + 1, 0], out[n + 1, 1] = x1, y
        n += 2
        k += 1
    return n


@njit(cache=True)
def _circle_points(cx, cy, radius, chord, out, n):
    """Points on a circle ``chord`` apart (the reference's human outline)."""
    theta = math.acos((2 * radius * radius - chord * chord) / (2 * radius * radius))
    count = int(math.floor(2 * math.pi / theta))
    out[n, 0], out[n, 1] = cx, cy + radius
    n += 1
    for i in range(count):
        out[n, 0] = cx + math.sin(theta * (i + 1)) * radius
        out[n, 1] = cy + math.cos(theta * (i + 1)) * radius
        n += 1
    return n


@njit(cache=True)
def _dwa_reference(pos, active, rects, n_rects, theta, v_meas, w_meas, goal, half, robot_r,
                   human_r, v_min, v_max, w_max, dv, dw, dt, horizon, goal_gain, speed_gain,
                   obstacle_gain, stuck_speed, dyn_weight, points, out):
    H = pos.shape[1] - 1
    sig1, sig2, sig3, sig4 = 3.65, 4.51, 0.85, 0.22
    n_roll = 0
    t = 0.0
    while t <= horizon:  # the reference's loop: 0.5 s at 0.1 s gives 6 steps
        n_roll += 1
        t += dt
    for b in range(pos.shape[0]):
        n = 0
        for k in range(n_rects[b]):
            cx, cy, hw, hh = rects[b, k, 0], rects[b, k, 1], rects[b, k, 2], rects[b, k, 3]
            n = _edge_points(cx - hw, cy - hh, cx + hw, cy + hh, robot_r, points, n)
        for i in range(H):
            if active[b, i]:
                n = _circle_points(pos[b, i, 0], pos[b, i, 1], human_r, robot_r, points, n)
        n = _edge_points(-half, -half, half, half, robot_r, points, n)
        px, py, th = pos[b, H, 0], pos[b, H, 1], theta[b]
        v0, w0 = v_meas[b], w_meas[b]
        v_lo, v_hi = max(v_min, v0 - dv), min(v_max, v0 + dv)
        w_lo, w_hi = max(-w_max, w0 - dw), min(w_max, w0 + dw)
        best_cost = math.inf
        best_action = 4
        best_v = 0.0
        for i in range(3):
            v_d = v0 + (i - 1) * dv
            if v_d < v_lo or v_d > v_hi:
                continue
            v = v0 + (-(sig3 / sig1) * v0 + v_d / sig1) * dt * dyn_weight
            for j in range(3):
                w_d = w0 + (j - 1) * dw
                if w_d < w_lo or w_d > w_hi:
                    continue
                w = w0 + (-(sig4 / sig2) * w0 + w_d / sig2) * dt * dyn_weight
                x, y, yaw = px, py, th
                min_r = math.inf
                for step in range(n_roll + 1):
                    if step > 0:
                        yaw += w * dt
                        x += v * math.cos(yaw) * dt
                        y += v * math.sin(yaw) * dt
                    for m in range(n):
                        r = math.hypot(x - points[m, 0], y - points[m, 1])
                        if r < min_r:
                            min_r = r
                if min_r <= robot_r:
                    ob_cost = math.inf
                else:
                    ob_cost = obstacle_gain / min_r
                err = math.atan2(goal[b, 1] - y, goal[b, 0] - x) - yaw
                cost = (goal_gain * abs(math.atan2(math.sin(err), math.cos(err)))
                        + speed_gain * (v_max - v) + ob_cost)
                if best_cost >= cost:
                    best_cost = cost
                    best_v = v
                    best_action = 3 * i + j
                    if abs(best_v) < stuck_speed and abs(v0) < stuck_speed:
                        best_action = _STUCK_ACTION
        out[b] = best_action


class DWAReference:
    """The authors' DWA baseline (see the module docstring)."""

    sensor_overrides: dict[str, Any] = {}

    def __init__(self, env: Any, horizon: float = 0.5, goal_gain: float = 0.1,
                 speed_gain: float = 0.8, obstacle_gain: float = 1.0,
                 stuck_speed: float = 0.008, dynamics_weight: float = 4.0) -> None:
        self.bind(env)
        self.params = (float(horizon), float(goal_gain), float(speed_gain),
                       float(obstacle_gain), float(stuck_speed), float(dynamics_weight))

    def bind(self, env: Any) -> None:
        self.env = env
        world = env.world
        cfg, r = world.cfg, world.robot
        self.limits = (world.arena_half, r.radius, cfg.humans.radius, -r.max_speed,
                       r.max_speed, r.max_rotation, r.delta_speed, r.delta_rotation,
                       cfg.world.time_step)
        if cfg.obstacles.rotate:
            raise ValueError("dwa_reference samples axis-aligned obstacles only, as the "
                             "reference does: use dwa with obstacles.rotate")
        s = env.state
        fixed = world.layout.rects
        longest = max([cfg.obstacles.size_max, *(2 * fixed[:, 2:4]).ravel().tolist()])
        per_rect = 4 * (math.ceil(longest / r.radius) + 2)
        per_human = int(2 * math.pi / math.acos(1 - r.radius**2 / (2 * cfg.humans.radius**2)))
        walls = 4 * (math.ceil(2 * world.arena_half / r.radius) + 2)
        self._points = np.zeros((s.map_rects.shape[1] * per_rect + s.pos.shape[1] * (per_human + 2)
                                 + walls, 2))

    def __call__(self, obs: dict) -> np.ndarray:
        s = self.env.state
        out = np.empty(s.pos.shape[0], np.int64)
        _dwa_reference(s.pos, s.active, s.map_rects, s.n_map_rects, s.theta,
                       np.ascontiguousarray(s.exec_vw[:, 0]),
                       np.ascontiguousarray(s.exec_vw[:, 1]), s.goal[:, -1].copy(),
                       *self.limits, *self.params, self._points, out)
        return out


@njit(cache=True)
def _discretise(vx, vy, theta, v_cmd, w_cmd, dv, dw, dt, order, out):
    for b in range(vx.shape[0]):
        v_des = math.hypot(vx[b], vy[b])
        err = math.atan2(vy[b], vx[b]) - theta[b]
        err = (err + math.pi) % (2 * math.pi) - math.pi
        tv = v_des - v_cmd[b]
        tw = err / dt - w_cmd[b]
        best, best_cost = 4, math.inf
        for k in range(N_ACTIONS):
            a = order[k]
            sv, sw = action_deltas(a)
            cost = (tv - sv * dv) ** 2 + (tw - sw * dw) ** 2
            if cost < best_cost:
                best, best_cost = a, cost
        out[b] = best


class ORCAReference:
    """The authors' ORCA baseline (branch ``jackal``; see the module docstring)."""

    sensor_overrides: dict[str, Any] = {}

    def __init__(self, env: Any, neighbor_dist: float = 10.0, time_horizon: float = 5.0,
                 time_horizon_obst: float = 5.0, safety_space: float = 0.1,
                 human_max_speed: float = 1.0) -> None:
        self.bind(env)
        self.params = (float(neighbor_dist), float(time_horizon), float(time_horizon_obst))
        self.extra_radius = 0.01 + float(safety_space)
        self.human_max_speed = float(human_max_speed)

    def bind(self, env: Any) -> None:
        self.env = env

    def __call__(self, obs: dict) -> np.ndarray:
        env = self.env
        cfg, s = env.cfg, env.state
        b, agents = s.active.shape
        h = agents - 1
        # the robot first, then every human of the episode (ground truth)
        pos = np.concatenate([s.pos[:, h:], s.pos[:, :h]], axis=1)
        v_meas = s.exec_vw[:, 0]
        vel = np.concatenate([np.stack([v_meas * np.cos(s.theta), v_meas * np.sin(s.theta)],
                                       1)[:, None], s.vel[:, :h]], axis=1)
        to_goal = s.goal[:, h] - s.pos[:, h]
        dist = np.linalg.norm(to_goal, axis=1, keepdims=True)
        pref = vel.copy()
        pref[:, 0] = np.where(dist > 1.0, to_goal / np.maximum(dist, 1e-12), to_goal)
        radius = np.full((b, agents), cfg.humans.radius + self.extra_radius)
        radius[:, 0] = env.world.robot.radius + self.extra_radius
        speed = np.full((b, agents), self.human_max_speed)
        speed[:, 0] = env.world.robot.max_speed
        active = np.concatenate([np.ones((b, 1), np.bool_), s.active[:, :h]], axis=1)
        compute = np.zeros((b, agents), np.bool_)
        compute[:, 0] = True
        ignore = np.zeros((b, agents, agents), np.bool_)
        out = np.zeros((b, agents, 2))
        max_neighbors = max(1, int(s.active[:, :h].sum(1).max()))
        # the arena polygon is the last 4 vertices (placement._build_polygons): the
        # reference's ORCA sees the obstacle rectangles (of the robot's map) only
        n_verts = s.n_map_verts - 4
        orca_batch(pos, vel, pref, radius, speed, active, compute, ignore, s.map_verts,
                   s.map_nxt, s.map_prv, s.map_vdir, s.map_convex, n_verts, cfg.world.time_step,
                   self.params[0], max_neighbors, self.params[1], self.params[2], out)
        actions = np.empty(b, np.int64)
        _discretise(out[:, 0, 0].copy(), out[:, 0, 1].copy(), s.theta, s.v, s.w,
                    cfg.robot.delta_speed, cfg.robot.delta_rotation, cfg.world.time_step,
                    _REF_ORDER, actions)
        return actions
