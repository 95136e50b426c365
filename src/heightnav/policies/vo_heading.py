"""DRL-VO's heading reward (Xie and Dames): reward the robot for facing the free direction
nearest its sub-goal, where "free" means outside every detected person's velocity
obstacle.

For a candidate heading theta (robot frame) the robot would move at its current speed v
along theta; against a person at bearing phi and distance d with velocity u, that motion
is blocked when the relative velocity v (cos theta, sin theta) - u points into the
person's collision cone: within asin(R / d) of phi, R = 3 robot radii (the whole half-plane,
pi / 2, once the robot is inside that radius). Of the free candidates the one nearest the
sub-goal's direction is d_theta (pi / 2 when none is free; the sub-goal's direction itself
when nobody is detected), and the step's reward is ``weight * (pi / 6 - |d_theta|)``: most
when the free direction is straight ahead. Only people within 7 m count.

The authors draw 60 random candidate headings per step; here they are 60 evenly spaced
ones (the step's reward a pure function of the state). Their angle tests are not wrapped
at +-pi and their cone is undefined inside R; both are mended here (docs/fidelity.md).
"""

from __future__ import annotations

import math

import numpy as np

CANDIDATE_HEADINGS = 60
"""Candidate headings, evenly spaced over the circle from -pi (0, straight ahead, is one)."""
CONE_RADII = 3.0
"""The collision cone's radius in robot radii (the authors' 3 * ROBOT_RADIUS)."""
MAX_RANGE = 7.0
"""People farther than this (m) are ignored."""
ANGLE_THRESHOLD = math.pi / 6
"""The heading error at which the reward changes sign."""


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def candidate_headings() -> np.ndarray:
    """The K candidate headings (rad), -pi first, 0 exactly among them."""
    k = np.arange(CANDIDATE_HEADINGS) - CANDIDATE_HEADINGS // 2
    return k * (2 * np.pi / CANDIDATE_HEADINGS)


def free_heading(rel_pos: np.ndarray, vel: np.ndarray, mask: np.ndarray, speed: np.ndarray,
                 preferred: np.ndarray, cone_radius: float) -> np.ndarray:
    """d_theta per env (B,): the free candidate heading nearest ``preferred``.

    All in the robot frame: ``rel_pos`` (B, M, 2) the people's positions, ``vel``
    (B, M, 2) their velocities, ``mask`` (B, M) the detected ones, ``speed`` (B,) the
    robot's speed, ``preferred`` (B,) the sub-goal's direction (rad)."""
    theta = candidate_headings()
    dist = np.linalg.norm(rel_pos, axis=-1)  # (B, M)
    near = mask & (dist <= MAX_RANGE)
    bearing = np.arctan2(rel_pos[..., 1], rel_pos[..., 0])
    ratio = np.divide(cone_radius, dist, out=np.full_like(dist, 2.0), where=dist > 0)
    half_angle = np.where(ratio < 1.0, np.arcsin(np.minimum(ratio, 1.0)), np.pi / 2)
    rx = speed[:, None, None] * np.cos(theta)[None, :, None] - vel[:, None, :, 0]
    ry = speed[:, None, None] * np.sin(theta)[None, :, None] - vel[:, None, :, 1]
    moving = np.hypot(rx, ry) > 1e-9  # no relative motion: no collision course
    into = np.abs(_wrap(np.arctan2(ry, rx) - bearing[:, None, :])) <= half_angle[:, None, :]
    blocked = (near[:, None, :] & moving & into).any(-1)  # (B, K)
    error = np.abs(_wrap(theta[None, :] - preferred[:, None]))
    error = np.where(blocked, np.inf, error)
    best = error.argmin(-1)
    out = np.where(np.isfinite(error[np.arange(len(best)), best]), theta[best], np.pi / 2)
    return np.where(mask.any(-1), out, preferred)


def heading_reward(robot: np.ndarray, humans: np.ndarray, human_mask: np.ndarray,
                   subgoal: np.ndarray, robot_radius: float, weight: float) -> np.ndarray:
    """The step's heading reward per env from an observation: ``robot`` (B, 7), ``humans``
    (B, M, 4) (relative positions and velocities, world frame), ``human_mask`` (B, M) and
    the pure-pursuit ``subgoal`` (B, 2, world frame)."""
    # the networks' own NumPy frame rules (imported here: that module is heavy to import)
    from .numpy_nets import _points_in_robot_frame, _robot_frame

    robot = robot.astype(np.float64)
    _, rel = _robot_frame(robot, humans.astype(np.float64))
    sub = _points_in_robot_frame(robot, subgoal.astype(np.float64)[:, None], absolute=True)
    preferred = np.arctan2(sub[:, 0, 1], sub[:, 0, 0])
    d_theta = free_heading(rel[..., :2], rel[..., 2:], human_mask.astype(bool), robot[:, 5],
                           preferred, CONE_RADII * robot_radius)
    return weight * (ANGLE_THRESHOLD - np.abs(d_theta))
