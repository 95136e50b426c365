"""A simple model-based controller: steer to the goal, slow down and turn away from
whatever the rays (static point cloud) and detected humans put in front of the robot.

It is the demo's fallback when no trained checkpoint is installed and a cheap sanity
baseline; it is not one of the paper's baselines (those are ``dwa_reference`` and
``orca_reference``; heightnav's tuned DWA, ORCA and social force are in
:mod:`heightnav.policies.planners`).
"""

from __future__ import annotations

import numpy as np

from ..sim.actions import nearest_actions


class GoalSeeker:
    """Chooses, per env, the action whose next (v, w) is closest to a desired (v, w)."""

    def __init__(self, env, lookahead: float = 1.0, gain: float = 1.5) -> None:
        robot = env.world.robot
        self.radius = robot.radius
        self.human_radius = env.world.cfg.humans.radius
        self.v_max = robot.max_speed
        self.w_max = robot.max_rotation
        self.dv = robot.delta_speed
        self.dw = robot.delta_rotation
        self.lookahead = lookahead
        self.gain = gain

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        robot = obs["robot"].astype(np.float64)
        px, py, gx, gy, theta, v, w = robot.T
        pc = obs["point_cloud"].astype(np.float64)
        n = pc.shape[1]
        rel_goal = np.arctan2(gy - py, gx - px) - theta
        rel_goal = np.arctan2(np.sin(rel_goal), np.cos(rel_goal))
        # free distance in the forward cone (+-30 deg), obstacles and humans
        ang = np.arange(n) * (2 * np.pi / n)
        ang = np.where(ang > np.pi, ang - 2 * np.pi, ang)
        cone = np.abs(ang) < np.radians(30)
        front = pc[:, cone].min(axis=1) - self.radius
        hum = obs["humans"].astype(np.float64)
        mask = obs["human_mask"]
        h_ang = np.arctan2(hum[..., 1], hum[..., 0]) - theta[:, None]
        h_ang = np.arctan2(np.sin(h_ang), np.cos(h_ang))
        h_dist = np.hypot(hum[..., 0], hum[..., 1]) - self.radius - self.human_radius
        blocking = mask & (np.abs(h_ang) < np.radians(40))
        front = np.minimum(front, np.where(blocking, h_dist, np.inf).min(axis=1, initial=np.inf))
        # left/right free space decides which way to dodge
        left = pc[:, (ang > 0.2) & (ang < 1.4)].mean(axis=1)
        right = pc[:, (ang < -0.2) & (ang > -1.4)].mean(axis=1)
        dodge = np.where(left >= right, 1.0, -1.0)
        w_des = np.clip(self.gain * rel_goal, -self.w_max, self.w_max)
        close = front < self.lookahead
        w_des = np.where(close, dodge * self.w_max, w_des)
        v_des = self.v_max * np.clip(front / self.lookahead, 0.0, 1.0) * np.cos(rel_goal).clip(0.2)
        v_des = np.where(front < 0.15, 0.0, v_des)
        return nearest_actions(np.ascontiguousarray(v_des), np.ascontiguousarray(w_des),
                               np.ascontiguousarray(v), np.ascontiguousarray(w), self.dv,
                               self.dw, self.v_max, self.w_max)


class StandStill:
    """Commands (v, w) = (0, 0) and never moves (but for wheel noise): every collision it
    suffers is one somebody walked into, so its collision rate is the part of a world's
    collisions no robot policy can be blamed for (the unavoidable-collision baseline)."""

    def __init__(self, env) -> None:
        r = env.world.robot
        self.limits = (r.delta_speed, r.delta_rotation, r.max_speed, r.max_rotation)

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        robot = obs["robot"].astype(np.float64)
        zeros = np.zeros(len(robot))
        return nearest_actions(zeros, zeros, np.ascontiguousarray(robot[:, 5]),
                               np.ascontiguousarray(robot[:, 6]), *self.limits)
