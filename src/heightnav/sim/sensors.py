"""Observations, built with the one raycaster of :mod:`geometry`.

Keys (shapes per env; all float32 except masks, which are bool):

``robot`` (7,)
    ``[px, py, gx, gy, theta, v, w]``: robot position, goal, heading (world frame,
    radians in (-pi, pi]) and commanded velocities (m/s, rad/s).
``point_cloud`` (R,)
    Ranges of R rays against the robot's map of the static obstacles and walls (the
    "artificial" point cloud), or with ``sensors.point_cloud_source`` the LiDAR's or the
    fused ranges; ray k points at ``theta + k * 2pi/R`` (robot frame, counter-clockwise
    from the heading). Misses read ``ray_range``.
``humans`` (M, 4)
    Detected humans ``[px_i - px, py_i - py, vx_i, vy_i]`` (world frame), nearest first,
    at most M (``sensors.max_humans``: the farther detected ones are left out); rows past
    the detected count are zero and masked out.
``human_mask`` (M,)
    True for a detected human. No dummy human, no fill value: use the mask.

Optional keys (computed only when enabled in ``sensors``):
``lidar`` (R,) the same rays on the true world including humans; ``obstacle_circles`` (C, 2) and
``obstacle_circle_mask`` (C,): small circles of radius spacing/2 along obstacle edges,
relative to the robot (world frame); ``obstacle_vertices`` (O, 8) and
``obstacle_vertex_mask`` (O,): each obstacle rectangle's 4 corners relative to the robot
(world frame, DS-RNN as the authors ran it); ``obstacle_edges`` (V, 4) and
``obstacle_edge_mask`` (V,): obstacle and wall segments ``[ax, ay, bx, by]`` relative
to the robot; ``human_grid`` (G, G): detected humans rasterized in the robot frame
(row = forward, column = left, robot at the centre); with ``sensors.grid_velocity``
(3, G, G): that occupancy, then each covered cell's person velocity (forward, left; m/s,
robot frame; where discs overlap, the later person in the observation's order).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .geometry import cast_ray, obstacle_distance, scan_circles, scan_segments, wall_distance
from .jit import leaf
from .placement import observed_pose, rect_corner
from .rng import normal, uniform

PC_MAP, PC_LIDAR, PC_FUSED = range(3)  # config.POINT_CLOUD_SOURCES


@njit(cache=True)
def observe(S, P, table, mask, robot, point_cloud, humans, human_mask, detected, lidar,
            want_lidar,
            circles, circle_mask, edges, edge_mask, vertices, vertex_mask, grid, grid_res):
    """Fill the observation arrays of every env with ``mask[b]``; ``detected`` (B, H)
    marks which humans (by simulator index) are in this observation.

    Optional outputs are skipped when their array has a zero-size last axis.
    """
    H = S.pos.shape[1] - 1
    n_rays = point_cloud.shape[1]
    _observe(S, P, table, mask, robot, point_cloud, humans, human_mask, detected, lidar,
             want_lidar, circles, circle_mask, edges, edge_mask, vertices, vertex_mask, grid,
             grid_res, np.empty(n_rays), np.empty(n_rays), np.empty(n_rays, np.int64),
             np.zeros(H, np.bool_), np.empty(H), np.empty(H, np.int64), np.empty(n_rays),
             np.empty(n_rays, np.int64))


@leaf
def _observe(S, P, table, mask, robot, point_cloud, humans, human_mask, detected, lidar,
             want_lidar, circles, circle_mask, edges, edge_mask, vertices, vertex_mask, grid,
             grid_res, dist, full, hit, seen, order_d, order_i, map_dist, map_hit):
    """:func:`observe` with its scratch arrays given (allocation-free, see ``jit.leaf``)."""
    n_env = S.pos.shape[0]
    H = S.pos.shape[1] - 1
    n_rays = point_cloud.shape[1]
    hr = P.human_radius
    for b in range(n_env):
        if not mask[b]:
            continue
        rx, ry, th = observed_pose(S, b)
        robot[b, 0] = rx
        robot[b, 1] = ry
        robot[b, 2] = S.goal[b, H, 0]
        robot[b, 3] = S.goal[b, H, 1]
        robot[b, 4] = th
        robot[b, 5] = S.v[b]
        robot[b, 6] = S.w[b]

        # the world's static scan, then the same rays with humans for occlusion and the
        # full lidar; the map's own scan only when it differs from the world (drift)
        dist[:] = P.ray_range
        hit[:] = -1
        free = (wall_distance(rx, ry, P.half) > 0.0
                and obstacle_distance(rx, ry, S.rects[b], S.n_rects[b]) > 0.0)
        scan_segments(rx, ry, th, table, S.verts[b], S.nxt[b], S.n_verts[b], free, dist, hit)
        plain = P.pc_source == PC_MAP and not P.drift  # the paper's point cloud
        for k in range(n_rays):
            if plain:
                point_cloud[b, k] = dist[k]
            full[k] = dist[k]
        scan_circles(rx, ry, th, table, S.pos[b], hr, S.active[b], H, full, hit)
        map_ranges = dist
        if P.drift:
            map_dist[:] = P.ray_range
            free_m = (wall_distance(rx, ry, P.half) > 0.0
                      and obstacle_distance(rx, ry, S.map_rects[b], S.n_map_rects[b]) > 0.0)
            scan_segments(rx, ry, th, table, S.map_verts[b], S.map_nxt[b], S.n_map_verts[b],
                          free_m, map_dist, map_hit)
            map_ranges = map_dist
        if want_lidar:
            for k in range(n_rays):
                lidar[b, k] = full[k]

        # detection: in field of view and range, and (with occlusion) hit first by a
        # scan ray or by the ray towards the human's centre
        seen[:] = False
        for k in range(n_rays):
            if hit[k] >= 0:
                seen[hit[k]] = True
        n_seen = 0
        for i in range(H):
            if not S.active[b, i]:
                continue
            dx = S.pos[b, i, 0] - rx
            dy = S.pos[b, i, 1] - ry
            in_view, d = within_detection(P, dx, dy, th)
            if not in_view:
                continue
            if P.occlusion and not seen[i] and d > 1e-9:
                if not P.center_ray:
                    continue
                _, first = cast_ray(rx, ry, dx / d, dy / d, S.verts[b], S.nxt[b],
                                    S.n_verts[b], S.pos[b], hr, S.active[b], H, P.ray_range)
                if first != i:
                    continue
            k = n_seen
            while k > 0 and d < order_d[k - 1]:
                order_d[k] = order_d[k - 1]
                order_i[k] = order_i[k - 1]
                k -= 1
            order_d[k] = d
            order_i[k] = i
            n_seen += 1
        for i in range(H):
            detected[b, i] = False
        m = humans.shape[1]
        # the observation holds the nearest m of them (sensors.max_humans caps the set)
        for k in range(min(n_seen, m)):
            detected[b, order_i[k]] = True
        for k in range(m):
            if k < n_seen:
                i = order_i[k]
                humans[b, k, 0] = S.pos[b, i, 0] - rx
                humans[b, k, 1] = S.pos[b, i, 1] - ry
                humans[b, k, 2] = S.vel[b, i, 0]
                humans[b, k, 3] = S.vel[b, i, 1]
                if P.pos_noise > 0.0:
                    humans[b, k, 0] += P.pos_noise * normal(S.rng, b)
                    humans[b, k, 1] += P.pos_noise * normal(S.rng, b)
                if P.vel_noise > 0.0:
                    humans[b, k, 2] += P.vel_noise * normal(S.rng, b)
                    humans[b, k, 3] += P.vel_noise * normal(S.rng, b)
                human_mask[b, k] = True
            else:
                humans[b, k, :] = 0.0
                human_mask[b, k] = False
        if not plain:
            _sourced_point_cloud(S, P, b, map_ranges, full, hit, detected, point_cloud[b])

        if circles.shape[1] > 0:
            _obstacle_circles(S, b, rx, ry, circles[b], circle_mask[b])
        if edges.shape[1] > 0:  # the robot's map, as every obstacle input
            for e in range(S.n_map_verts[b]):
                j = S.map_nxt[b, e]
                edges[b, e, 0] = S.map_verts[b, e, 0] - rx
                edges[b, e, 1] = S.map_verts[b, e, 1] - ry
                edges[b, e, 2] = S.map_verts[b, j, 0] - rx
                edges[b, e, 3] = S.map_verts[b, j, 1] - ry
                edge_mask[b, e] = True
            e = S.n_map_verts[b]  # padding: clear only what an earlier call filled
            while e < edges.shape[1] and edge_mask[b, e]:
                edges[b, e, :] = 0.0
                edge_mask[b, e] = False
                e += 1
        if vertices.shape[1] > 0:
            _obstacle_vertices(S, b, rx, ry, vertices[b], vertex_mask[b])
        if grid.shape[1] > 0:
            _human_grid(humans[b], human_mask[b], th, hr, grid_res, grid[b])


@leaf
def _sourced_point_cloud(S, P, b, map_ranges, full, hit, detected, out):
    """The point cloud of the 'lidar' or 'fused' source, or of the map when it differs
    from the world (``sensors.point_cloud_source``). ``full``: the world's rays with the
    people in them, ``hit``: the person each ray hit first (-1: static or nothing)."""
    for k in range(out.shape[0]):
        if P.pc_source == PC_MAP:
            out[k] = map_ranges[k]
            continue
        d = full[k]
        if hit[k] >= 0 and detected[b, hit[k]]:
            d = P.ray_range  # a detected person's return, removed as the scan filter does
        elif P.lidar_dropout > 0.0 and uniform(S.extra_rng, b) < P.lidar_dropout:
            d = P.ray_range
        elif P.lidar_noise > 0.0 and d < P.ray_range:
            d = min(P.ray_range, max(0.0, d + P.lidar_noise * normal(S.extra_rng, b)))
        if P.pc_source == PC_FUSED:
            d = fused_range(map_ranges[k], d, P.ray_range, P.fused_tolerance)
        out[k] = d


@njit(cache=True, inline="always")
def fused_range(map_range, scan_range, ray_range, tolerance):
    """The 'fused' source's rule for one ray, in one home (the simulator and the robot,
    ``deploy.scan_filter``): the scan's range where it returns something more than
    ``tolerance`` closer than the map (an obstacle the map lacks), else the map's (the
    scan agrees, sees farther, or returns nothing: a person's removed return, a dropout)."""
    if scan_range < ray_range and scan_range < map_range - tolerance:
        return scan_range
    return map_range


@njit(cache=True)
def fuse_point_clouds(map_ranges, scan_ranges, ray_range, tolerance, out):
    """:func:`fused_range` ray by ray into ``out``."""
    for k in range(out.shape[0]):
        out[k] = fused_range(map_ranges[k], scan_ranges[k], ray_range, tolerance)


@njit(cache=True, inline="always")
def within_detection(P, dx, dy, heading):
    """The detector's range and field-of-view rule for a body at (dx, dy) from a robot
    facing ``heading`` (occlusion aside): (inside, distance). The one home of the rule:
    the observation and the Jackal's "unseen people stop" rule both call it."""
    d = math.sqrt(dx * dx + dy * dy)
    if d < P.detect_min or d > P.detect_max:
        return False, d
    rel = math.atan2(dy, dx) - heading
    rel = math.atan2(math.sin(rel), math.cos(rel))
    return abs(rel) <= P.detect_half_fov + 1e-12, d


@leaf
def _obstacle_circles(S, b, rx, ry, out, out_mask):
    """Circles of diameter ``spacing`` along every rectangle edge (not the walls),
    relative to the robot (world positions: ``world.build_static``)."""
    n = S.n_circle_world[b]
    for c in range(n):
        out[c, 0] = S.circle_world[b, c, 0] - rx
        out[c, 1] = S.circle_world[b, c, 1] - ry
        out_mask[c] = True
    cap = out.shape[0]
    # clear what the previous call filled beyond n: the buffer holds a valid prefix
    # followed by zeros, so the first unmasked slot ends it (the padding is not rewritten
    # every step: it is most of the buffer)
    c = n
    while c < cap and out_mask[c]:
        out[c, 0] = 0.0
        out[c, 1] = 0.0
        out_mask[c] = False
        c += 1


@leaf
def _obstacle_vertices(S, b, rx, ry, out, out_mask):
    """The 4 corners of every obstacle rectangle (not the walls) relative to the robot
    (world-frame axes), ``[x0, y0, ..., x3, y3]`` in ``world.rect_corner``'s order."""
    n = S.n_map_rects[b]
    for k in range(n):
        for m in range(4):
            x, y = rect_corner(S.map_rects[b, k], m)
            out[k, 2 * m] = x - rx
            out[k, 2 * m + 1] = y - ry
        out_mask[k] = True
    k = n  # padding: clear only what an earlier call filled
    while k < out.shape[0] and out_mask[k]:
        out[k, :] = 0.0
        out_mask[k] = False
        k += 1


@leaf
def _human_grid(humans, human_mask, theta, radius, res, out):
    """``out`` (C * G, G): the C channels stacked by rows (C = 1: occupancy; 3: and the
    velocity's forward and left components)."""
    g = out.shape[1]
    velocity = out.shape[0] > g
    out[:, :] = 0.0
    c = math.cos(theta)
    s = math.sin(theta)
    centre = 0.5 * g
    for k in range(humans.shape[0]):
        if not human_mask[k]:
            continue
        # robot frame: x forward, y left
        fx = c * humans[k, 0] + s * humans[k, 1]
        fy = -s * humans[k, 0] + c * humans[k, 1]
        lo_r = max(0, int(math.floor((fx - radius) / res + centre)))
        hi_r = min(g - 1, int(math.floor((fx + radius) / res + centre)))
        lo_c = max(0, int(math.floor((fy - radius) / res + centre)))
        hi_c = min(g - 1, int(math.floor((fy + radius) / res + centre)))
        for r in range(lo_r, hi_r + 1):
            for col in range(lo_c, hi_c + 1):
                # cell centre inside the disc, or the disc centre inside the cell
                cx = (r + 0.5 - centre) * res
                cy = (col + 0.5 - centre) * res
                inside = (cx - fx) ** 2 + (cy - fy) ** 2 <= radius * radius
                holds = (abs(cx - fx) <= 0.5 * res) and (abs(cy - fy) <= 0.5 * res)
                if inside or holds:
                    out[r, col] = 1.0
                    if velocity:
                        out[g + r, col] = c * humans[k, 2] + s * humans[k, 3]
                        out[2 * g + r, col] = -s * humans[k, 2] + c * humans[k, 3]
