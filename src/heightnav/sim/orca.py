"""Batched ORCA (optimal reciprocal collision avoidance), numba-compiled.

The algorithm is that of van den Berg et al. 2011 as realised in the RVO2 library:
agent-agent half-planes, obstacle-edge half-planes with RVO2's convexity, "already
covered" and foreign-leg rules, and its three linear programs. Differences from
RVO2, by design:

* All B environments of a batch are solved in one call; agent ``i`` of env ``b``
  reacts to agent ``j`` unless ``ignore[b, i, j]``. This replaces the reference's
  one-simulator-per-human trick for humans that do not see the robot.
* Neighbour search is an exact scan (nearest ``max_neighbors`` within
  ``neighbor_dist``, and every edge closer than the obstacle range with the agent
  on its outer side) instead of k-d trees; RVO2's obstacle tree additionally cuts
  edges at split lines, which does not change the half-planes beyond float noise.
* float64 instead of float32.

Parity with the RVO2 library (``pyrvo``) is tested in ``tests/test_orca.py``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import leaf

EPS = 1e-5  # RVO2's RVO_EPSILON


@njit(cache=True, inline="always")
def _det(ax, ay, bx, by):
    return ax * by - ay * bx


@leaf
def _lp1(lp, ld, line_no, radius, opt_x, opt_y, direction_opt, result):
    """Solve on line ``line_no`` subject to lines [0, line_no) and the speed circle."""
    px = lp[line_no, 0]
    py = lp[line_no, 1]
    dx = ld[line_no, 0]
    dy = ld[line_no, 1]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(line_no):
        denom = _det(dx, dy, ld[i, 0], ld[i, 1])
        numer = _det(ld[i, 0], ld[i, 1], px - lp[i, 0], py - lp[i, 1])
        if abs(denom) <= EPS:
            if numer < 0.0:
                return False
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        if opt_x * dx + opt_y * dy > 0.0:
            result[0] = px + t_right * dx
            result[1] = py + t_right * dy
        else:
            result[0] = px + t_left * dx
            result[1] = py + t_left * dy
    else:
        t = dx * (opt_x - px) + dy * (opt_y - py)
        if t < t_left:
            t = t_left
        elif t > t_right:
            t = t_right
        result[0] = px + t * dx
        result[1] = py + t * dy
    return True


@leaf
def _lp2(lp, ld, n_lines, radius, opt_x, opt_y, direction_opt, result):
    """Optimize towards opt within the speed circle and all lines; returns the index of
    the first line that could not be satisfied (n_lines on success)."""
    if direction_opt:
        result[0] = opt_x * radius
        result[1] = opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        n = math.sqrt(opt_x * opt_x + opt_y * opt_y)
        result[0] = opt_x / n * radius
        result[1] = opt_y / n * radius
    else:
        result[0] = opt_x
        result[1] = opt_y
    for i in range(n_lines):
        if _det(ld[i, 0], ld[i, 1], lp[i, 0] - result[0], lp[i, 1] - result[1]) > 0.0:
            tx = result[0]
            ty = result[1]
            if not _lp1(lp, ld, i, radius, opt_x, opt_y, direction_opt, result):
                result[0] = tx
                result[1] = ty
                return i
    return n_lines


@leaf
def _lp3(lp, ld, n_lines, n_obst_lines, begin_line, radius, result, proj_p, proj_d):
    """Least-violation fallback when the program is infeasible (obstacle lines hard)."""
    distance = 0.0
    for i in range(begin_line, n_lines):
        if _det(ld[i, 0], ld[i, 1], lp[i, 0] - result[0], lp[i, 1] - result[1]) > distance:
            n_proj = 0
            for j in range(n_obst_lines):
                proj_p[n_proj, 0] = lp[j, 0]
                proj_p[n_proj, 1] = lp[j, 1]
                proj_d[n_proj, 0] = ld[j, 0]
                proj_d[n_proj, 1] = ld[j, 1]
                n_proj += 1
            for j in range(n_obst_lines, i):
                determinant = _det(ld[i, 0], ld[i, 1], ld[j, 0], ld[j, 1])
                if abs(determinant) <= EPS:
                    if ld[i, 0] * ld[j, 0] + ld[i, 1] * ld[j, 1] > 0.0:
                        continue
                    qx = 0.5 * (lp[i, 0] + lp[j, 0])
                    qy = 0.5 * (lp[i, 1] + lp[j, 1])
                else:
                    s = _det(ld[j, 0], ld[j, 1], lp[i, 0] - lp[j, 0], lp[i, 1] - lp[j, 1])
                    s /= determinant
                    qx = lp[i, 0] + s * ld[i, 0]
                    qy = lp[i, 1] + s * ld[i, 1]
                ddx = ld[j, 0] - ld[i, 0]
                ddy = ld[j, 1] - ld[i, 1]
                nrm = math.sqrt(ddx * ddx + ddy * ddy)
                proj_p[n_proj, 0] = qx
                proj_p[n_proj, 1] = qy
                proj_d[n_proj, 0] = ddx / nrm
                proj_d[n_proj, 1] = ddy / nrm
                n_proj += 1
            tx = result[0]
            ty = result[1]
            if _lp2(proj_p, proj_d, n_proj, radius, -ld[i, 1], ld[i, 0], True, result) < n_proj:
                result[0] = tx
                result[1] = ty
            distance = _det(ld[i, 0], ld[i, 1], lp[i, 0] - result[0], lp[i, 1] - result[1])


@leaf
def _obstacle_lines(px, py, vx, vy, radius, max_speed, time_horizon_obst, verts, nxt, prv,
                    vdir, convex, n_verts, lp, ld, nb_idx, nb_dist):
    """Append the obstacle half-planes of one agent to (lp, ld); returns their count."""
    range_sq = (time_horizon_obst * max_speed + radius) ** 2
    # neighbours: edges with the agent strictly on their right (outer) side, by distance
    n_nb = 0
    for k in range(n_verts):
        j = nxt[k]
        ax = verts[k, 0]
        ay = verts[k, 1]
        bx = verts[j, 0]
        by = verts[j, 1]
        left_of = _det(ax - px, ay - py, bx - ax, by - ay)
        if left_of >= 0.0:
            continue
        ex = bx - ax
        ey = by - ay
        r = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
        if r < 0.0:
            d = (px - ax) ** 2 + (py - ay) ** 2
        elif r > 1.0:
            d = (px - bx) ** 2 + (py - by) ** 2
        else:
            d = (px - ax - r * ex) ** 2 + (py - ay - r * ey) ** 2
        if d < range_sq:
            i = n_nb
            while i > 0 and d < nb_dist[i - 1]:
                nb_dist[i] = nb_dist[i - 1]
                nb_idx[i] = nb_idx[i - 1]
                i -= 1
            nb_dist[i] = d
            nb_idx[i] = k
            n_nb += 1

    inv_th = 1.0 / time_horizon_obst
    radius_sq = radius * radius
    n = 0
    for q in range(n_nb):
        o1 = nb_idx[q]
        o2 = nxt[o1]
        r1x = verts[o1, 0] - px
        r1y = verts[o1, 1] - py
        r2x = verts[o2, 0] - px
        r2y = verts[o2, 1] - py

        covered = False
        for j in range(n):
            if (_det(inv_th * r1x - lp[j, 0], inv_th * r1y - lp[j, 1], ld[j, 0], ld[j, 1])
                    - inv_th * radius >= -EPS
                    and _det(inv_th * r2x - lp[j, 0], inv_th * r2y - lp[j, 1], ld[j, 0],
                             ld[j, 1]) - inv_th * radius >= -EPS):
                covered = True
                break
        if covered:
            continue

        dist_sq1 = r1x * r1x + r1y * r1y
        dist_sq2 = r2x * r2x + r2y * r2y
        ovx = verts[o2, 0] - verts[o1, 0]
        ovy = verts[o2, 1] - verts[o1, 1]
        s = (-r1x * ovx - r1y * ovy) / (ovx * ovx + ovy * ovy)
        dist_sq_line = (-r1x - s * ovx) ** 2 + (-r1y - s * ovy) ** 2

        # collision with the obstacle right now
        if s < 0.0 and dist_sq1 <= radius_sq:
            if convex[o1]:
                nr = math.sqrt(dist_sq1)
                lp[n, 0] = 0.0
                lp[n, 1] = 0.0
                ld[n, 0] = -r1y / nr
                ld[n, 1] = r1x / nr
                n += 1
            continue
        if s > 1.0 and dist_sq2 <= radius_sq:
            if convex[o2] and _det(r2x, r2y, vdir[o2, 0], vdir[o2, 1]) >= 0.0:
                nr = math.sqrt(dist_sq2)
                lp[n, 0] = 0.0
                lp[n, 1] = 0.0
                ld[n, 0] = -r2y / nr
                ld[n, 1] = r2x / nr
                n += 1
            continue
        if 0.0 <= s <= 1.0 and dist_sq_line <= radius_sq:
            lp[n, 0] = 0.0
            lp[n, 1] = 0.0
            ld[n, 0] = -vdir[o1, 0]
            ld[n, 1] = -vdir[o1, 1]
            n += 1
            continue

        # no collision: legs of the truncated velocity obstacle
        if s < 0.0 and dist_sq_line <= radius_sq:
            # seen obliquely: the obstacle is a point (o1)
            if not convex[o1]:
                continue
            o2 = o1
            leg1 = math.sqrt(dist_sq1 - radius_sq)
            llx = (r1x * leg1 - r1y * radius) / dist_sq1
            lly = (r1x * radius + r1y * leg1) / dist_sq1
            rlx = (r1x * leg1 + r1y * radius) / dist_sq1
            rly = (-r1x * radius + r1y * leg1) / dist_sq1
        elif s > 1.0 and dist_sq_line <= radius_sq:
            if not convex[o2]:
                continue
            o1 = o2
            leg2 = math.sqrt(dist_sq2 - radius_sq)
            llx = (r2x * leg2 - r2y * radius) / dist_sq2
            lly = (r2x * radius + r2y * leg2) / dist_sq2
            rlx = (r2x * leg2 + r2y * radius) / dist_sq2
            rly = (-r2x * radius + r2y * leg2) / dist_sq2
        else:
            if convex[o1]:
                leg1 = math.sqrt(dist_sq1 - radius_sq)
                llx = (r1x * leg1 - r1y * radius) / dist_sq1
                lly = (r1x * radius + r1y * leg1) / dist_sq1
            else:
                llx = -vdir[o1, 0]
                lly = -vdir[o1, 1]
            if convex[o2]:
                leg2 = math.sqrt(dist_sq2 - radius_sq)
                rlx = (r2x * leg2 + r2y * radius) / dist_sq2
                rly = (-r2x * radius + r2y * leg2) / dist_sq2
            else:
                rlx = vdir[o1, 0]
                rly = vdir[o1, 1]

        # legs pointing into a neighbouring edge are replaced by that edge ("foreign")
        left_nb = prv[o1]
        left_foreign = False
        right_foreign = False
        if convex[o1] and _det(llx, lly, -vdir[left_nb, 0], -vdir[left_nb, 1]) >= 0.0:
            llx = -vdir[left_nb, 0]
            lly = -vdir[left_nb, 1]
            left_foreign = True
        if convex[o2] and _det(rlx, rly, vdir[o2, 0], vdir[o2, 1]) <= 0.0:
            rlx = vdir[o2, 0]
            rly = vdir[o2, 1]
            right_foreign = True

        lcx = inv_th * (verts[o1, 0] - px)
        lcy = inv_th * (verts[o1, 1] - py)
        rcx = inv_th * (verts[o2, 0] - px)
        rcy = inv_th * (verts[o2, 1] - py)
        cvx = rcx - lcx
        cvy = rcy - lcy
        same = o1 == o2
        if same:
            t = 0.5
        else:
            t = ((vx - lcx) * cvx + (vy - lcy) * cvy) / (cvx * cvx + cvy * cvy)
        t_left = (vx - lcx) * llx + (vy - lcy) * lly
        t_right = (vx - rcx) * rlx + (vy - rcy) * rly

        if (t < 0.0 and t_left < 0.0) or (same and t_left < 0.0 and t_right < 0.0):
            # project on the left cut-off circle
            wx = vx - lcx
            wy = vy - lcy
            wl = math.sqrt(wx * wx + wy * wy)
            ux = wx / wl
            uy = wy / wl
            ld[n, 0] = uy
            ld[n, 1] = -ux
            lp[n, 0] = lcx + radius * inv_th * ux
            lp[n, 1] = lcy + radius * inv_th * uy
            n += 1
            continue
        if t > 1.0 and t_right < 0.0:
            wx = vx - rcx
            wy = vy - rcy
            wl = math.sqrt(wx * wx + wy * wy)
            ux = wx / wl
            uy = wy / wl
            ld[n, 0] = uy
            ld[n, 1] = -ux
            lp[n, 0] = rcx + radius * inv_th * ux
            lp[n, 1] = rcy + radius * inv_th * uy
            n += 1
            continue

        if t < 0.0 or t > 1.0 or same:
            d_cut = np.inf
        else:
            d_cut = (vx - (lcx + t * cvx)) ** 2 + (vy - (lcy + t * cvy)) ** 2
        d_left = np.inf if t_left < 0.0 else (vx - (lcx + t_left * llx)) ** 2 + (
            vy - (lcy + t_left * lly)) ** 2
        d_right = np.inf if t_right < 0.0 else (vx - (rcx + t_right * rlx)) ** 2 + (
            vy - (rcy + t_right * rly)) ** 2

        if d_cut <= d_left and d_cut <= d_right:
            # project on the cut-off line
            dx = -vdir[o1, 0]
            dy = -vdir[o1, 1]
            ld[n, 0] = dx
            ld[n, 1] = dy
            lp[n, 0] = lcx + radius * inv_th * (-dy)
            lp[n, 1] = lcy + radius * inv_th * dx
            n += 1
            continue
        if d_left <= d_right:
            if left_foreign:
                continue
            ld[n, 0] = llx
            ld[n, 1] = lly
            lp[n, 0] = lcx + radius * inv_th * (-lly)
            lp[n, 1] = lcy + radius * inv_th * llx
            n += 1
            continue
        if right_foreign:
            continue
        ld[n, 0] = -rlx
        ld[n, 1] = -rly
        lp[n, 0] = rcx + radius * inv_th * rly
        lp[n, 1] = rcy + radius * inv_th * (-rlx)
        n += 1
    return n


@leaf
def _agent_velocity(i, pos, vel, pref, radius, max_speed, active, ignore, verts, nxt, prv,
                    vdir, convex, n_verts, time_step, neighbor_dist, max_neighbors,
                    time_horizon, time_horizon_obst, lp, ld, nb_idx, nb_dist, proj_p, proj_d,
                    out):
    px = pos[i, 0]
    py = pos[i, 1]
    vx = vel[i, 0]
    vy = vel[i, 1]
    r_i = radius[i]
    n_obst = _obstacle_lines(px, py, vx, vy, r_i, max_speed[i], time_horizon_obst, verts, nxt,
                             prv, vdir, convex, n_verts, lp, ld, nb_idx, nb_dist)

    # agent neighbours: the max_neighbors nearest within neighbor_dist, by distance
    range_sq = neighbor_dist * neighbor_dist
    n_nb = 0
    n_agents = pos.shape[0]
    if max_neighbors > 0:
        for j in range(n_agents):
            if j == i or not active[j] or ignore[i, j]:
                continue
            d = (pos[j, 0] - px) ** 2 + (pos[j, 1] - py) ** 2
            if d < range_sq:
                if n_nb < max_neighbors:
                    n_nb += 1
                k = n_nb - 1
                while k > 0 and d < nb_dist[k - 1]:
                    nb_dist[k] = nb_dist[k - 1]
                    nb_idx[k] = nb_idx[k - 1]
                    k -= 1
                nb_dist[k] = d
                nb_idx[k] = j
                if n_nb == max_neighbors:
                    range_sq = nb_dist[n_nb - 1]

    inv_th = 1.0 / time_horizon
    n = n_obst
    for q in range(n_nb):
        j = nb_idx[q]
        rpx = pos[j, 0] - px
        rpy = pos[j, 1] - py
        rvx = vx - vel[j, 0]
        rvy = vy - vel[j, 1]
        dist_sq = rpx * rpx + rpy * rpy
        comb = r_i + radius[j]
        comb_sq = comb * comb
        if dist_sq > comb_sq:
            wx = rvx - inv_th * rpx
            wy = rvy - inv_th * rpy
            w_len_sq = wx * wx + wy * wy
            dot = wx * rpx + wy * rpy
            if dot < 0.0 and dot * dot > comb_sq * w_len_sq:
                # project on the cut-off circle
                w_len = math.sqrt(w_len_sq)
                ux = wx / w_len
                uy = wy / w_len
                dirx = uy
                diry = -ux
                s = comb * inv_th - w_len
                u_x = s * ux
                u_y = s * uy
            else:
                # project on a leg
                leg = math.sqrt(dist_sq - comb_sq)
                if _det(rpx, rpy, wx, wy) > 0.0:
                    dirx = (rpx * leg - rpy * comb) / dist_sq
                    diry = (rpx * comb + rpy * leg) / dist_sq
                else:
                    dirx = -(rpx * leg + rpy * comb) / dist_sq
                    diry = -(-rpx * comb + rpy * leg) / dist_sq
                dp = rvx * dirx + rvy * diry
                u_x = dp * dirx - rvx
                u_y = dp * diry - rvy
        else:
            # already colliding: resolve within one time step
            inv_ts = 1.0 / time_step
            wx = rvx - inv_ts * rpx
            wy = rvy - inv_ts * rpy
            w_len = math.sqrt(wx * wx + wy * wy)
            ux = wx / w_len
            uy = wy / w_len
            dirx = uy
            diry = -ux
            s = comb * inv_ts - w_len
            u_x = s * ux
            u_y = s * uy
        ld[n, 0] = dirx
        ld[n, 1] = diry
        lp[n, 0] = vx + 0.5 * u_x
        lp[n, 1] = vy + 0.5 * u_y
        n += 1

    fail = _lp2(lp, ld, n, max_speed[i], pref[i, 0], pref[i, 1], False, out)
    if fail < n:
        _lp3(lp, ld, n, n_obst, fail, max_speed[i], out, proj_p, proj_d)


@njit(cache=True)
def orca_batch(pos, vel, pref, radius, max_speed, active, compute, ignore, verts, nxt, prv,
               vdir, convex, n_verts, time_step, neighbor_dist, max_neighbors, time_horizon,
               time_horizon_obst, new_vel):
    """New ORCA velocities for every agent ``i`` of env ``b`` with ``compute[b, i]``.

    Shapes: pos/vel/pref/new_vel (B, A, 2); radius/max_speed (B, A); active/compute (B, A)
    bool; ignore (B, A, A) bool; verts/vdir (B, V, 2); nxt/prv (B, V) int; convex (B, V)
    bool; n_verts (B,). Agents with ``active`` False do not exist for anyone.
    Agents not computed keep ``new_vel = vel``.
    """
    n_agents = pos.shape[1]
    n_max = verts.shape[1] + n_agents
    n_nb = max(verts.shape[1], n_agents) + 1
    _orca_batch(pos, vel, pref, radius, max_speed, active, compute, ignore, verts, nxt, prv,
                vdir, convex, n_verts, time_step, neighbor_dist, max_neighbors, time_horizon,
                time_horizon_obst, new_vel, np.empty((n_max, 2)), np.empty((n_max, 2)),
                np.empty((n_max, 2)), np.empty((n_max, 2)), np.empty(n_nb, np.int64),
                np.empty(n_nb), np.empty(2))


@leaf
def _orca_batch(pos, vel, pref, radius, max_speed, active, compute, ignore, verts, nxt, prv,
                vdir, convex, n_verts, time_step, neighbor_dist, max_neighbors, time_horizon,
                time_horizon_obst, new_vel, lp, ld, proj_p, proj_d, nb_idx, nb_dist, out):
    """:func:`orca_batch` with its scratch arrays given (allocation-free)."""
    n_env, n_agents, _ = pos.shape
    for b in range(n_env):
        pos_b = pos[b]
        vel_b = vel[b]
        pref_b = pref[b]
        radius_b = radius[b]
        speed_b = max_speed[b]
        active_b = active[b]
        ignore_b = ignore[b]
        verts_b = verts[b]
        nxt_b = nxt[b]
        prv_b = prv[b]
        vdir_b = vdir[b]
        convex_b = convex[b]
        for i in range(n_agents):
            if compute[b, i] and active_b[i]:
                _agent_velocity(i, pos_b, vel_b, pref_b, radius_b, speed_b, active_b, ignore_b,
                                verts_b, nxt_b, prv_b, vdir_b, convex_b, n_verts[b], time_step,
                                neighbor_dist, max_neighbors, time_horizon, time_horizon_obst,
                                lp, ld, nb_idx, nb_dist, proj_p, proj_d, out)
                new_vel[b, i, 0] = out[0]
                new_vel[b, i, 1] = out[1]
            else:
                new_vel[b, i, 0] = vel[b, i, 0]
                new_vel[b, i, 1] = vel[b, i, 1]


# ----------------------------------------------------------------------- polygons


def polygons_to_vertices(polygons: list[np.ndarray], max_vertices: int | None = None):
    """Linked-vertex arrays (RVO2 layout) for a list of (K, 2) polygons.

    Counter-clockwise polygons are solid obstacles; a clockwise polygon encloses the
    agents (e.g. arena walls). A 2-vertex polygon is a two-sided segment.
    Returns verts (V, 2), nxt (V,), prv (V,), direction (V, 2), convex (V,), count.
    """
    total = sum(len(p) for p in polygons)
    size = max_vertices if max_vertices is not None else total
    if total > size:
        raise ValueError(f"{total} obstacle vertices exceed max_vertices={size}")
    verts = np.zeros((size, 2))
    nxt = np.zeros(size, np.int64)
    prv = np.zeros(size, np.int64)
    vdir = np.zeros((size, 2))
    convex = np.zeros(size, np.bool_)
    count = 0
    for poly in polygons:
        poly = np.asarray(poly, dtype=np.float64)
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 2:
            raise ValueError(f"obstacle polygon must have shape (K>=2, 2), got {poly.shape}")
        count = _add_polygon(poly, verts, nxt, prv, vdir, convex, count)
    return verts, nxt, prv, vdir, convex, count


@njit(cache=True)
def _add_polygon(poly, verts, nxt, prv, vdir, convex, start):
    k = poly.shape[0]
    for m in range(k):
        v = start + m
        verts[v, 0] = poly[m, 0]
        verts[v, 1] = poly[m, 1]
        nxt[v] = start + (m + 1) % k
        prv[v] = start + (m - 1) % k
        nx = poly[(m + 1) % k]
        dx = nx[0] - poly[m, 0]
        dy = nx[1] - poly[m, 1]
        n = math.sqrt(dx * dx + dy * dy)
        vdir[v, 0] = dx / n
        vdir[v, 1] = dy / n
        if k == 2:
            convex[v] = True
        else:
            p = poly[(m - 1) % k]
            # left of (prev -> this) for next: >= 0 means convex (RVO2)
            convex[v] = _det(p[0] - nx[0], p[1] - nx[1], poly[m, 0] - p[0],
                             poly[m, 1] - p[1]) >= 0.0
    return start + k


def orca_velocities(
    positions: np.ndarray,
    velocities: np.ndarray,
    pref_velocities: np.ndarray,
    radii: np.ndarray,
    max_speeds: np.ndarray,
    obstacles: list[np.ndarray],
    *,
    time_step: float = 0.1,
    neighbor_dist: float = 10.0,
    max_neighbors: int = 10,
    time_horizon: float = 5.0,
    time_horizon_obst: float = 5.0,
    ignore: np.ndarray | None = None,
) -> np.ndarray:
    """New velocities of one crowd under ORCA (the kernel of :func:`orca_batch`, B = 1).

    positions, velocities, pref_velocities: (N, 2); radii, max_speeds: (N,);
    obstacles: list of (K, 2) polygons, counter-clockwise as in RVO2;
    ignore: optional (N, N) bool, True where agent i must not react to agent j.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    n = pos.shape[0] if pos.ndim == 2 else -1
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), got {np.shape(positions)}")
    vel = np.ascontiguousarray(velocities, dtype=np.float64)
    pref = np.ascontiguousarray(pref_velocities, dtype=np.float64)
    rad = np.ascontiguousarray(radii, dtype=np.float64)
    spd = np.ascontiguousarray(max_speeds, dtype=np.float64)
    for name, arr, shape in [("velocities", vel, (n, 2)), ("pref_velocities", pref, (n, 2)),
                             ("radii", rad, (n,)), ("max_speeds", spd, (n,))]:
        if arr.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    for name, arr in [("positions", pos), ("velocities", vel), ("pref_velocities", pref),
                      ("radii", rad), ("max_speeds", spd)]:
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or inf")
    if np.any(rad < 0) or np.any(spd < 0):
        raise ValueError("radii and max_speeds must be >= 0")
    if ignore is None:
        ign = np.zeros((n, n), np.bool_)
    else:
        ign = np.ascontiguousarray(ignore, dtype=np.bool_)
        if ign.shape != (n, n):
            raise ValueError(f"ignore must have shape {(n, n)}, got {ign.shape}")
    verts, nxt, prv, vdir, convex, count = polygons_to_vertices(list(obstacles))
    if verts.shape[0] == 0:  # keep array shapes valid for the kernel
        verts, nxt, prv, vdir, convex = (np.zeros((1, 2)), np.zeros(1, np.int64),
                                         np.zeros(1, np.int64), np.zeros((1, 2)),
                                         np.zeros(1, np.bool_))
    out = np.empty((1, n, 2))
    ones = np.ones((1, n), np.bool_)
    orca_batch(pos[None], vel[None], pref[None], rad[None], spd[None], ones, ones, ign[None],
               verts[None], nxt[None], prv[None], vdir[None], convex[None],
               np.array([count], np.int64), float(time_step), float(neighbor_dist),
               int(max_neighbors), float(time_horizon), float(time_horizon_obst), out)
    return out[0]
