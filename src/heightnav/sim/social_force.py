"""Social-force humans (Helbing and Molnar, Phys. Rev. E 51, 4282, 1995), batched.

A dynamic human with ``S.social_force[b, i]`` set walks by the social force model
instead of ORCA: its velocity changes by ``time_step`` times the sum of

* the driving force ``(pref - vel) / relaxation_time`` towards its preferred velocity
  (the goal direction at its preferred speed, as ORCA humans are given);
* a repulsion from every other agent ``j`` it reacts to (``S.ignore``: a non-reactive
  human ignores the robot): ``agent_strength * exp((r_ij - d_ij) / agent_range)`` along
  the unit vector from ``j`` to ``i``, with ``r_ij`` the sum of body radii and ``d_ij``
  the centre distance, weighted by the anisotropy ``lambda + (1 - lambda) (1 + cos phi)
  / 2`` (``phi``: the angle between the human's walking direction and the direction to
  ``j``: people react less to what is behind them);
* a repulsion from every obstacle rectangle and the arena walls:
  ``obstacle_strength * exp((r_i - d_iW) / obstacle_range)`` away from the nearest point
  of each.

The new velocity is capped at the human's preferred speed. Exponential repulsion with
an anisotropy is the form of Helbing, Farkas and Vicsek (Nature 407, 487, 2000) per unit
mass; the values are in :class:`heightnav.config.SocialForceConfig`.
"""

from __future__ import annotations

import math

from .jit import leaf


@leaf
def _rect_repulsion(px, py, cx, cy, half_w, half_h, angle):
    """(distance, nx, ny): the distance from a point outside a rotated rectangle to its
    nearest point, and the unit vector from that point to the point (0 inside)."""
    c = math.cos(angle)
    s = math.sin(angle)
    dx = px - cx
    dy = py - cy
    lx = c * dx + s * dy  # the point in the rectangle's frame
    ly = -s * dx + c * dy
    qx = min(max(lx, -half_w), half_w)
    qy = min(max(ly, -half_h), half_h)
    ex = lx - qx
    ey = ly - qy
    d = math.sqrt(ex * ex + ey * ey)
    if d <= 1e-12:
        return 0.0, 0.0, 0.0
    ex /= d
    ey /= d
    return d, c * ex - s * ey, s * ex + c * ey


@leaf
def social_force_velocity(S, P, b, i):
    """The new velocity (vx, vy) of social-force human ``i`` of env ``b``."""
    dt = P.time_step
    px = S.pos[b, i, 0]
    py = S.pos[b, i, 1]
    vx = S.vel[b, i, 0]
    vy = S.vel[b, i, 1]
    fx = (S.pref[b, i, 0] - vx) / P.sf_relaxation_time
    fy = (S.pref[b, i, 1] - vy) / P.sf_relaxation_time
    # the walking direction the anisotropy is measured from: the preferred one
    ex = S.pref[b, i, 0]
    ey = S.pref[b, i, 1]
    e_norm = math.sqrt(ex * ex + ey * ey)
    ri = P.human_radius
    n_agents = S.pos.shape[1]
    H = n_agents - 1
    for j in range(n_agents):
        if j == i or not S.active[b, j] or S.ignore[b, i, j]:
            continue
        rj = P.robot_radius if j == H else P.human_radius
        nx = px - S.pos[b, j, 0]
        ny = py - S.pos[b, j, 1]
        d = math.sqrt(nx * nx + ny * ny)
        if d <= 1e-12:
            continue
        nx /= d
        ny /= d
        weight = 1.0
        if e_norm > 1e-12:
            cos_phi = -(nx * ex + ny * ey) / e_norm  # direction to j vs walking direction
            weight = P.sf_anisotropy + (1.0 - P.sf_anisotropy) * 0.5 * (1.0 + cos_phi)
        mag = P.sf_agent_strength * math.exp((ri + rj - d) / P.sf_agent_range) * weight
        fx += mag * nx
        fy += mag * ny
    for k in range(S.n_rects[b]):
        d, nx, ny = _rect_repulsion(px, py, S.rects[b, k, 0], S.rects[b, k, 1],
                                    S.rects[b, k, 2], S.rects[b, k, 3], S.rects[b, k, 4])
        if d > 0.0:
            mag = P.sf_obstacle_strength * math.exp((ri - d) / P.sf_obstacle_range)
            fx += mag * nx
            fy += mag * ny
    # the arena walls at +-half
    half = P.half
    for k in range(4):
        side = 1.0 if k % 2 == 0 else -1.0
        d = half - side * (px if k < 2 else py)  # distance to the wall at side * half
        mag = P.sf_obstacle_strength * math.exp((ri - d) / P.sf_obstacle_range)
        if k < 2:
            fx -= side * mag
        else:
            fy -= side * mag
    nvx = vx + fx * dt
    nvy = vy + fy * dt
    speed = math.sqrt(nvx * nvx + nvy * nvy)
    v_max = S.max_speed[b, i]
    if speed > v_max:
        scale = v_max / speed
        nvx *= scale
        nvy *= scale
    return nvx, nvy


@leaf
def social_force_batch(S, P, new_vel):
    """Replace ``new_vel`` of every social-force human (ORCA's for the others stays).
    All forces use the state at the start of the step (a simultaneous update)."""
    n_env = S.pos.shape[0]
    H = S.pos.shape[1] - 1
    for b in range(n_env):
        for i in range(H):
            if S.compute[b, i] and S.social_force[b, i]:
                new_vel[b, i, 0], new_vel[b, i, 1] = social_force_velocity(S, P, b, i)
