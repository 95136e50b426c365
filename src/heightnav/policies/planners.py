"""Model-based robot controllers: DWA, ORCA and social force, behind one interface.

A planner is built with the env it drives (``make("dwa", env)``) and called on a batch
of observations: ``planner(obs) -> actions`` (B,) in the 9-action space. Each planner
computes a desired velocity; :func:`~heightnav.sim.actions.nearest_actions` re-maps it
to the robot's kinematics and action space (the paper's "re-mapping"): the one reachable
next (v, w) closest to the command. Holonomic commands (ORCA, social force) first go through
:func:`holonomic_to_unicycle`. All per-env work is numba-compiled over the batch.

What each planner knows: DWA uses the observation only (detected humans, obstacles as
small circles, as in the paper); ORCA and social force use the detected humans from the
observation and the static map (the env's obstacle polygons / rectangles), as a
map-based robot would.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..sim.actions import nearest_actions
from ..sim.geometry import wall_distance
from ..sim.orca import orca_batch


@njit(cache=True)
def holonomic_to_unicycle(vx, vy, theta, v_max, w_max, turn_time, allow_reverse):
    """A world-frame velocity command -> (v, w) of a unicycle: turn towards it within
    ``turn_time`` seconds, drive with its projection on the heading."""
    n = vx.shape[0]
    v_des = np.empty(n)
    w_des = np.empty(n)
    for b in range(n):
        speed = math.hypot(vx[b], vy[b])
        if speed < 1e-9:
            v_des[b], w_des[b] = 0.0, 0.0
            continue
        err = math.atan2(vy[b], vx[b]) - theta[b]
        err = math.atan2(math.sin(err), math.cos(err))
        proj = speed * math.cos(err)
        if allow_reverse and proj < 0.0:
            # driving backwards along the command beats turning around
            err = math.atan2(math.sin(err + math.pi), math.cos(err + math.pi))
        elif proj < 0.0:
            proj = 0.0
        v_des[b] = min(v_max, max(-v_max, proj))
        w_des[b] = min(w_max, max(-w_max, err / turn_time))
    return v_des, w_des


class _Planner:
    sensor_overrides: dict[str, Any] = {}

    def __init__(self, env: Any) -> None:
        world = env.world
        cfg, robot = world.cfg, world.robot
        self.env = env
        self.cfg = cfg
        self.robot_radius = robot.radius
        self.human_radius = cfg.humans.radius
        self.v_max = robot.max_speed
        self.w_max = robot.max_rotation
        self.dv = robot.delta_speed
        self.dw = robot.delta_rotation
        self.dt = cfg.world.time_step
        self.half = world.arena_half

    def bind(self, env: Any) -> None:
        """Drive ``env`` from now on (the map-based planners read its obstacles)."""
        self.env = env

    def _robot(self, obs):
        r = obs["robot"].astype(np.float64)
        return r[:, 0], r[:, 1], r[:, 2], r[:, 3], r[:, 4], r[:, 5], r[:, 6]

    def _map(self, v_des, w_des, v, w):
        return nearest_actions(np.ascontiguousarray(v_des), np.ascontiguousarray(w_des),
                            np.ascontiguousarray(v), np.ascontiguousarray(w), self.dv, self.dw,
                            self.v_max, self.w_max)


# ----------------------------------------------------------------------------------- DWA


@njit(cache=True)
def _dwa(px, py, gx, gy, th, v, w, humans, hmask, circles, cmask, circle_r, human_r,
         robot_r, half, v_max, w_max, dv, dw, dt, window_steps, n_v, n_w, horizon,
         heading_weight, clearance_weight, speed_weight, progress_weight, clearance_cap,
         v_out, w_out):
    n_steps = max(1, int(round(horizon / dt)))
    for b in range(px.shape[0]):
        v_lo = max(0.0, v[b] - window_steps * dv)
        v_hi = min(v_max, v[b] + window_steps * dv)
        w_lo = max(-w_max, w[b] - window_steps * dw)
        w_hi = min(w_max, w[b] + window_steps * dw)
        best_score, best_v, best_w = -1e300, 0.0, 0.0
        fallback_clear, fb_v, fb_w = -1e300, 0.0, w_lo if w[b] < 0 else w_hi
        d_goal0 = math.hypot(gx[b] - px[b], gy[b] - py[b])
        for iv in range(n_v):
            cv = v_lo + (v_hi - v_lo) * (iv / (n_v - 1) if n_v > 1 else 0.0)
            for iw in range(n_w):
                cw = w_lo + (w_hi - w_lo) * (iw / (n_w - 1) if n_w > 1 else 0.5)
                x, y, t = px[b], py[b], th[b]
                clear = 1e300
                reached = False
                for k in range(1, n_steps + 1):
                    if abs(cw) > 1e-9:
                        nt = t + cw * dt
                        x += cv / cw * (math.sin(nt) - math.sin(t))
                        y -= cv / cw * (math.cos(nt) - math.cos(t))
                        t = nt
                    else:
                        x += cv * math.cos(t) * dt
                        y += cv * math.sin(t) * dt
                    tk = k * dt
                    c = wall_distance(x, y, half) - robot_r
                    for j in range(humans.shape[1]):
                        if hmask[b, j]:
                            hx = px[b] + humans[b, j, 0] + humans[b, j, 2] * tk
                            hy = py[b] + humans[b, j, 1] + humans[b, j, 3] * tk
                            c = min(c, math.hypot(x - hx, y - hy) - robot_r - human_r)
                    for j in range(circles.shape[1]):
                        if cmask[b, j]:
                            cx = px[b] + circles[b, j, 0]
                            cy = py[b] + circles[b, j, 1]
                            near = clearance_cap + 1.0  # farther circles cannot matter
                            if abs(cx - x) < near and abs(cy - y) < near:
                                c = min(c, math.hypot(x - cx, y - cy) - robot_r - circle_r)
                    clear = min(clear, c)
                    if clear <= 0.0:
                        break
                    if math.hypot(gx[b] - x, gy[b] - y) < robot_r:
                        reached = True
                        break
                if clear > fallback_clear:
                    fallback_clear, fb_v, fb_w = clear, cv, cw
                if clear <= 0.0:
                    continue  # inadmissible: a collision within the horizon
                ang = math.atan2(gy[b] - y, gx[b] - x) - t
                ang = abs(math.atan2(math.sin(ang), math.cos(ang)))
                d_goal = math.hypot(gx[b] - x, gy[b] - y)
                score = (heading_weight * (1.0 - ang / math.pi)
                         + clearance_weight * min(clear, clearance_cap) / clearance_cap
                         + speed_weight * cv / v_max
                         + progress_weight * (d_goal0 - d_goal) / (v_max * horizon))
                if reached:
                    score += 10.0
                if score > best_score:
                    best_score, best_v, best_w = score, cv, cw
        if best_score == -1e300:  # everything collides: take the most clearance
            best_v, best_w = fb_v, fb_w
        v_out[b] = best_v
        w_out[b] = best_w


class DWA(_Planner):
    """Dynamic window approach (Fox et al. 1997) over the robot's reachable (v, w).

    Candidates: an n_v x n_w grid of (v, w) reachable within ``window_steps`` control
    steps (v >= 0); each is rolled out at constant (v, w) for ``horizon`` seconds
    against humans moving at constant velocity, obstacle circles and walls. Candidates
    that collide are inadmissible; the rest are scored by goal heading, clearance
    (capped), speed and progress. Humans and obstacles are circles, as in the paper.
    """

    sensor_overrides = {"sensors.obstacle_circles": True}

    def __init__(self, env: Any, window_steps: int = 10, n_v: int = 7, n_w: int = 11,
                 horizon: float = 2.0, heading_weight: float = 1.0,
                 clearance_weight: float = 1.0, speed_weight: float = 0.5,
                 progress_weight: float = 1.0, clearance_cap: float = 1.0) -> None:
        super().__init__(env)
        if not env.cfg.sensors.obstacle_circles:
            raise ValueError("dwa needs sensors.obstacle_circles=true (see sensor_overrides)")
        self.params = (int(window_steps), int(n_v), int(n_w), float(horizon),
                       float(heading_weight), float(clearance_weight), float(speed_weight),
                       float(progress_weight), float(clearance_cap))
        self.circle_radius = env.cfg.sensors.obstacle_circle_spacing / 2

    def command(self, obs):
        px, py, gx, gy, th, v, w = self._robot(obs)
        n = px.shape[0]
        v_out, w_out = np.empty(n), np.empty(n)
        _dwa(px, py, gx, gy, th, v, w, obs["humans"].astype(np.float64), obs["human_mask"],
             obs["obstacle_circles"].astype(np.float64), obs["obstacle_circle_mask"],
             self.circle_radius, self.human_radius, self.robot_radius, self.half, self.v_max,
             self.w_max, self.dv, self.dw, self.dt, *self.params, v_out, w_out)
        return v_out, w_out

    def __call__(self, obs):
        v_des, w_des = self.command(obs)
        _, _, _, _, _, v, w = self._robot(obs)
        return self._map(v_des, w_des, v, w)


# ---------------------------------------------------------------------------------- ORCA


class ORCAPlanner(_Planner):
    """The robot as an ORCA agent (van den Berg et al. 2011) among the detected humans
    (assumed to keep their velocity) and the map's obstacle polygons, solved with the
    simulator's own ORCA kernel; the holonomic result is re-mapped to the unicycle."""

    def __init__(self, env: Any, time_horizon: float = 2.0, time_horizon_obst: float = 1.0,
                 neighbor_dist: float = 10.0, max_neighbors: int = 10,
                 safety_margin: float = 0.15, turn_time: float = 0.5) -> None:
        super().__init__(env)
        self.time_horizon = float(time_horizon)
        self.time_horizon_obst = float(time_horizon_obst)
        self.neighbor_dist = float(neighbor_dist)
        self.max_neighbors = int(max_neighbors)
        self.safety_margin = float(safety_margin)
        self.turn_time = float(turn_time)

    def command(self, obs):
        px, py, gx, gy, th, v, w = self._robot(obs)
        hum = obs["humans"].astype(np.float64)
        hmask = obs["human_mask"]
        b, m = hmask.shape
        pos = np.zeros((b, m + 1, 2))
        vel = np.zeros((b, m + 1, 2))
        pos[:, 0] = np.stack([px, py], 1)
        vel[:, 0] = np.stack([v * np.cos(th), v * np.sin(th)], 1)
        pos[:, 1:] = pos[:, :1] + hum[..., :2]
        vel[:, 1:] = hum[..., 2:]
        to_goal = np.stack([gx - px, gy - py], 1)
        dist = np.linalg.norm(to_goal, axis=1, keepdims=True)
        # slow down on the last metre instead of overshooting
        pref = np.zeros_like(vel)
        pref[:, 0] = to_goal / np.maximum(dist, 1e-9) * np.minimum(self.v_max, dist / 1.0)
        pref[:, 1:] = vel[:, 1:]
        radius = np.full((b, m + 1), self.human_radius)
        radius[:, 0] = self.robot_radius + self.safety_margin
        speed = np.full((b, m + 1), 2.0)
        speed[:, 0] = self.v_max
        active = np.concatenate([np.ones((b, 1), np.bool_), hmask], axis=1)
        compute = np.zeros((b, m + 1), np.bool_)
        compute[:, 0] = True
        ignore = np.zeros((b, m + 1, m + 1), np.bool_)
        s = self.env.state
        out = np.zeros((b, m + 1, 2))
        orca_batch(pos, vel, pref, radius, speed, active, compute, ignore, s.map_verts,
                   s.map_nxt, s.map_prv, s.map_vdir, s.map_convex, s.n_map_verts, self.dt,
                   self.neighbor_dist, self.max_neighbors, self.time_horizon,
                   self.time_horizon_obst, out)
        return holonomic_to_unicycle(out[:, 0, 0].copy(), out[:, 0, 1].copy(), th, self.v_max,
                                     self.w_max, self.turn_time, False)

    def __call__(self, obs):
        v_des, w_des = self.command(obs)
        _, _, _, _, _, v, w = self._robot(obs)
        return self._map(v_des, w_des, v, w)


# --------------------------------------------------------------------------- social force


@njit(cache=True)
def _nearest_on_rect(px, py, cx, cy, hw, hh, ang):
    c, s = math.cos(ang), math.sin(ang)
    lx = c * (px - cx) + s * (py - cy)
    ly = -s * (px - cx) + c * (py - cy)
    qx = min(hw, max(-hw, lx))
    qy = min(hh, max(-hh, ly))
    return cx + c * qx - s * qy, cy + s * qx + c * qy


@njit(cache=True)
def _social_force(px, py, gx, gy, th, v, humans, hmask, rects, n_rects, half, robot_r,
                  human_r, v_max, relax_time, human_a, human_b, anisotropy, obst_a, obst_b,
                  dt, vx_out, vy_out):
    for b in range(px.shape[0]):
        ux, uy = v[b] * math.cos(th[b]), v[b] * math.sin(th[b])
        ex, ey = gx[b] - px[b], gy[b] - py[b]
        d = math.hypot(ex, ey)
        speed0 = min(v_max, d / 1.0)  # arrive gently
        if d > 1e-9:
            ex, ey = ex / d, ey / d
        fx = (speed0 * ex - ux) / relax_time
        fy = (speed0 * ey - uy) / relax_time
        # heading for the anisotropy: the desired direction of motion
        for j in range(humans.shape[1]):
            if not hmask[b, j]:
                continue
            dx, dy = -humans[b, j, 0], -humans[b, j, 1]  # from the human to the robot
            dist = math.hypot(dx, dy)
            if dist < 1e-9:
                continue
            nx, ny = dx / dist, dy / dist
            mag = human_a * math.exp((robot_r + human_r - dist) / human_b)
            cos_phi = -(nx * ex + ny * ey)  # human ahead of the robot: cos_phi = 1
            mag *= anisotropy + (1.0 - anisotropy) * (1.0 + cos_phi) / 2.0
            fx += mag * nx
            fy += mag * ny
        for k in range(n_rects[b]):
            qx, qy = _nearest_on_rect(px[b], py[b], rects[b, k, 0], rects[b, k, 1],
                                      rects[b, k, 2], rects[b, k, 3], rects[b, k, 4])
            dx, dy = px[b] - qx, py[b] - qy
            dist = math.hypot(dx, dy)
            if dist < 1e-9 or dist > 3.0:
                continue
            mag = obst_a * math.exp((robot_r - dist) / obst_b)
            fx += mag * dx / dist
            fy += mag * dy / dist
        # the four walls
        for wx, wy, dist in ((1.0, 0.0, px[b] + half), (-1.0, 0.0, half - px[b]),
                             (0.0, 1.0, py[b] + half), (0.0, -1.0, half - py[b])):
            if dist < 3.0:
                mag = obst_a * math.exp((robot_r - dist) / obst_b)
                fx += mag * wx
                fy += mag * wy
        nx_, ny_ = ux + fx * dt, uy + fy * dt
        sp = math.hypot(nx_, ny_)
        if sp > v_max:
            nx_, ny_ = nx_ / sp * v_max, ny_ / sp * v_max
        vx_out[b] = nx_
        vy_out[b] = ny_


class SocialForce(_Planner):
    """Helbing-Molnar social force model (Helbing & Molnar 1995) for the robot.

    Acceleration = (v0 e - u) / relax_time (goal attraction)
    + sum over detected humans of human_a exp((r_r + r_h - d) / human_b) n, weighted by
    the anisotropy lambda + (1 - lambda)(1 + cos phi)/2 (humans ahead count fully)
    + sum over obstacles and walls of obst_a exp((r_r - d) / obst_b) n from the nearest
    point. The integrated velocity is re-mapped to the unicycle.
    """

    def __init__(self, env: Any, relax_time: float = 0.5, human_a: float = 2.1,
                 human_b: float = 0.3, anisotropy: float = 0.35, obst_a: float = 2.0,
                 obst_b: float = 0.2, turn_time: float = 0.5) -> None:
        super().__init__(env)
        self.params = (float(relax_time), float(human_a), float(human_b), float(anisotropy),
                       float(obst_a), float(obst_b))
        self.turn_time = float(turn_time)

    def command(self, obs):
        px, py, gx, gy, th, v, w = self._robot(obs)
        n = px.shape[0]
        vx, vy = np.empty(n), np.empty(n)
        s = self.env.state
        _social_force(px, py, gx, gy, th, v, obs["humans"].astype(np.float64),
                      obs["human_mask"], s.map_rects, s.n_map_rects, self.half, self.robot_radius,
                      self.human_radius, self.v_max, *self.params, self.dt, vx, vy)
        return holonomic_to_unicycle(vx, vy, th, self.v_max, self.w_max, self.turn_time, False)

    def __call__(self, obs):
        v_des, w_des = self.command(obs)
        _, _, _, _, _, v, w = self._robot(obs)
        return self._map(v_des, w_des, v, w)
