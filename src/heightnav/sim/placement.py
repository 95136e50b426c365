"""Episode placement: obstacles, robot start/goal, humans; one numba kernel per batch.

An episode's world is a pure function of its seed: env ``b`` draws everything from
its own stream ``State.rng[b]``, seeded from ``State.seed[b]``. Every placement rule
has a bounded number of tries and an explicit, counted fallback
(:data:`~heightnav.sim.state.FALLBACK_NAMES`); nothing loops forever.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .geometry import obstacle_distance, rect_signed_distance, segment_hits_rect
from .jit import leaf
from .orca import _add_polygon
from .replay import place_robot_replay
from .rng import normal, randint, uniform, uniform_range
from .state import SO_D0, SO_HEAD0, SO_THETA

# fallback columns (see state.FALLBACK_NAMES)
(FB_GAP, FB_OBST_DROP, FB_RULE, FB_ROBOT, FB_HUMAN_DROP, FB_GOAL, FB_DRIFT,
 FB_UNMAPPED) = range(8)
_CLEAR = 0.05  # free margin kept around bodies at placement (m)
# the second stream of an episode (State.extra_rng) starts at the episode stream's start
# XOR this constant: a SplitMix64 walk far from the first one's
EXTRA_STREAM = np.uint64(0xD1B54A32D192ED03)


@leaf
def _rects_separated(a, b, gap):
    """True if oriented rectangles a and b (cx, cy, hw, hh, angle) are >= gap apart
    along one of their four edge normals (separating-axis test)."""
    for which in range(2):
        ang = a[4] if which == 0 else b[4]
        for k in range(2):
            ax = math.cos(ang + k * 0.5 * math.pi)
            ay = math.sin(ang + k * 0.5 * math.pi)
            ra = abs(a[2] * (math.cos(a[4]) * ax + math.sin(a[4]) * ay)) + abs(
                a[3] * (-math.sin(a[4]) * ax + math.cos(a[4]) * ay))
            rb = abs(b[2] * (math.cos(b[4]) * ax + math.sin(b[4]) * ay)) + abs(
                b[3] * (-math.sin(b[4]) * ax + math.cos(b[4]) * ay))
            dist = abs((b[0] - a[0]) * ax + (b[1] - a[1]) * ay)
            if dist - ra - rb >= gap:
                return True
    return False


@njit(cache=True)
def _place_obstacles(S, P, L, b):
    """The map's rectangles (if any), then the random ones, clear of all placed."""
    rng = S.rng
    n_want = randint(rng, b, P.obstacle_min, P.obstacle_max)
    rects = S.rects[b]
    gap = P.min_gap
    n = L.rects.shape[0]
    rects[:n] = L.rects
    cand = np.zeros(5)
    for _ in range(n_want):
        placed = False
        while not placed:
            for _t in range(P.obstacle_tries):
                wdt = min(P.size_max, max(P.size_min, P.size_mean + P.size_std * normal(rng, b)))
                lng = min(P.size_max, max(P.size_min, P.size_mean + P.size_std * normal(rng, b)))
                ang = uniform_range(rng, b, 0.0, math.pi) if P.rotate else 0.0
                c = abs(math.cos(ang))
                s = abs(math.sin(ang))
                ext_x = c * wdt / 2 + s * lng / 2
                ext_y = s * wdt / 2 + c * lng / 2
                if ext_x >= P.half or ext_y >= P.half:
                    continue
                if P.corner_place:
                    # the reference's rule: lower-left corner uniform in a fixed range
                    cand[0] = uniform_range(rng, b, P.corner_lo, P.corner_hi) + ext_x
                    cand[1] = uniform_range(rng, b, P.corner_lo, P.corner_hi) + ext_y
                else:
                    cand[0] = uniform_range(rng, b, -P.half + ext_x, P.half - ext_x)
                    cand[1] = uniform_range(rng, b, -P.half + ext_y, P.half - ext_y)
                cand[2] = wdt / 2
                cand[3] = lng / 2
                cand[4] = ang
                ok = True
                for k in range(n):
                    if not _rects_separated(rects[k], cand, gap):
                        ok = False
                        break
                if ok:
                    rects[n, :] = cand
                    n += 1
                    placed = True
                    break
            if not placed:
                gap *= 0.5
                S.fallbacks[b, FB_GAP] += 1
                if gap < 0.05:
                    S.fallbacks[b, FB_OBST_DROP] += 1
                    break
    S.n_rects[b] = n


@njit(cache=True, inline="always")
def rect_corner(rect, m):
    """Corner ``m`` (0-3) of a rectangle ``[cx, cy, half width, half length, angle]``,
    counter-clockwise from (-half width, -half length) of its own frame: the one corner
    order of the polygons (``_build_polygons``) and the obstacle-vertex sensor."""
    cx, cy, hw, hh, ang = rect[0], rect[1], rect[2], rect[3], rect[4]
    lx = -hw if m == 0 or m == 3 else hw
    ly = -hh if m < 2 else hh
    c = math.cos(ang)
    s = math.sin(ang)
    return cx + c * lx - s * ly, cy + s * lx + c * ly


@njit(cache=True)
def _build_polygons(rects, n_rects, verts, nxt, prv, vdir, convex, half):
    """Obstacle polygons for ORCA and rays: rectangles CCW, then the arena CW; returns
    the vertex count."""
    poly = np.empty((4, 2))
    count = 0
    for k in range(n_rects):
        for m in range(4):
            poly[m, 0], poly[m, 1] = rect_corner(rects[k], m)
        count = _add_polygon(poly, verts, nxt, prv, vdir, convex, count)
    poly[0, 0], poly[0, 1] = -half, -half
    poly[1, 0], poly[1, 1] = -half, half
    poly[2, 0], poly[2, 1] = half, half
    poly[3, 0], poly[3, 1] = half, -half
    return _add_polygon(poly, verts, nxt, prv, vdir, convex, count)


@leaf
def _build_circles(S, P, b):
    """The obstacle circles (DS-RNN's input) of env b in the world frame: static for the
    episode, so a step only shifts them to the robot (sensors._obstacle_circles)."""
    n = 0
    cap = S.circle_world.shape[1]
    verts = S.map_verts[b]
    for k in range(S.n_map_rects[b]):
        base = 4 * k  # rectangle k owns vertices 4k..4k+3 (_build_polygons)
        for m in range(4):
            e = base + m
            j = S.map_nxt[b, e]
            ax = verts[e, 0]
            ay = verts[e, 1]
            length = math.sqrt((verts[j, 0] - ax) ** 2 + (verts[j, 1] - ay) ** 2)
            count = max(1, int(math.ceil(length / P.circle_spacing)))
            for c in range(count):
                if n >= cap:
                    S.n_circle_world[b] = n
                    return
                t = c / count
                S.circle_world[b, n, 0] = ax + t * (verts[j, 0] - ax)
                S.circle_world[b, n, 1] = ay + t * (verts[j, 1] - ay)
                n += 1
    S.n_circle_world[b] = n


@njit(cache=True)
def build_static(S, P, b):
    """Everything derived from env b's rectangles: the world's ORCA/ray polygons, the
    robot's map (a copy of the world, or without drift, or built from ``S.map_rects``
    under drift) and its obstacle circles. Call it after changing ``S.rects`` /
    ``S.n_rects`` (under drift: or ``S.map_rects``) by hand."""
    S.n_verts[b] = _build_polygons(S.rects[b], S.n_rects[b], S.verts[b], S.nxt[b],
                                   S.prv[b], S.vdir[b], S.convex[b], P.half)
    if P.drift:
        S.n_map_verts[b] = _build_polygons(S.map_rects[b], S.n_map_rects[b], S.map_verts[b],
                                           S.map_nxt[b], S.map_prv[b], S.map_vdir[b],
                                           S.map_convex[b], P.half)
    else:
        n = S.n_rects[b]
        S.map_rects[b, :n] = S.rects[b, :n]
        S.n_map_rects[b] = n
        nv = S.n_verts[b]
        S.map_verts[b, :nv] = S.verts[b, :nv]
        S.map_nxt[b, :nv] = S.nxt[b, :nv]
        S.map_prv[b, :nv] = S.prv[b, :nv]
        S.map_vdir[b, :nv] = S.vdir[b, :nv]
        S.map_convex[b, :nv] = S.convex[b, :nv]
        S.n_map_verts[b] = nv
    if S.circle_world.shape[1] > 0:
        _build_circles(S, P, b)


@leaf
def _touches_edge(rect, half):
    """The rectangle reaches the arena's edge (within 1 cm): a map's outer wall."""
    c = abs(math.cos(rect[4]))
    s = abs(math.sin(rect[4]))
    ext_x = c * rect[2] + s * rect[3]
    ext_y = s * rect[2] + c * rect[3]
    return abs(rect[0]) + ext_x >= half - 0.01 or abs(rect[1]) + ext_y >= half - 0.01


@njit(cache=True)
def _drift_obstacles(S, P, L, b):
    """The map keeps the obstacles as placed (``S.map_rects``); in the world each drifting
    one (the random ones; with ``drift.map_obstacles`` the map file's too, except those
    touching the arena's edge: its outer walls) is moved, removed or kept. A moved one
    keeps ``_CLEAR`` from every other obstacle, clear of the robot's start and goal as
    the robot placement keeps them, and its centre inside the arena (else it stays put,
    counted)."""
    rng = S.extra_rng  # not the episode stream: the same seed keeps its people
    H = S.pos.shape[1] - 1
    keep = P.robot_radius + 0.25 + _CLEAR
    n = S.n_map_rects[b]
    n_file = L.rects.shape[0]
    out = 0  # the world's rectangles, compacted in place (out <= k)
    cand = np.zeros(5)
    for k in range(n):
        if k < n_file and not (P.drift_map_rects and not _touches_edge(S.rects[b, k], P.half)):
            S.rects[b, out] = S.map_rects[b, k]
            out += 1
            continue
        u = uniform(rng, b)
        if u >= P.drift_moved + P.drift_removed:
            S.rects[b, out] = S.map_rects[b, k]
            out += 1
            continue
        if u >= P.drift_moved:
            continue  # removed from the world, still in the map
        moved = False
        for _t in range(P.drift_tries):
            ang = uniform_range(rng, b, -math.pi, math.pi)
            cand[:] = S.map_rects[b, k]
            cand[0] += P.drift_distance * math.cos(ang)
            cand[1] += P.drift_distance * math.sin(ang)
            if P.drift_rotation > 0.0:
                cand[4] += uniform_range(rng, b, -P.drift_rotation, P.drift_rotation)
            if abs(cand[0]) >= P.half or abs(cand[1]) >= P.half:
                continue
            if (_covers(cand, S.pos[b, H], keep) or _covers(cand, S.goal[b, H], keep)
                    or not _clear_of_people(S, P, b, cand)):
                continue
            # clear of the world's final rectangles so far and of those still to come
            moved = True
            for j in range(out):
                if not _rects_separated(S.rects[b, j], cand, _CLEAR):
                    moved = False
                    break
            for j in range(k + 1, n):
                if not moved:
                    break
                if not _rects_separated(S.map_rects[b, j], cand, _CLEAR):
                    moved = False
            if moved:
                break
        if moved:
            S.rects[b, out] = cand
        else:
            S.rects[b, out] = S.map_rects[b, k]
            S.fallbacks[b, FB_DRIFT] += 1
        out += 1
    S.n_rects[b] = out


@leaf
def _covers(rect, point, keep):
    """The rectangle comes within ``keep`` of ``point`` (the robot's start or goal)."""
    return rect_signed_distance(point[0], point[1], rect[0], rect[1], rect[2], rect[3],
                                rect[4]) <= keep


@leaf
def _clear_of_people(S, P, b, rect):
    """A drifted obstacle covers no person of the episode, nor a walking one's goal
    (recorded people walk through anything: not checked)."""
    if P.replay:
        return True
    H = S.pos.shape[1] - 1
    reach = P.human_radius + _CLEAR
    for i in range(H):
        if S.active[b, i] and (_covers(rect, S.pos[b, i], reach)
                               or (S.compute[b, i] and _covers(rect, S.goal[b, i], reach))):
            return False
    return True


@njit(cache=True)
def _place_unmapped(S, P, b):
    """Obstacles the map lacks, added to the world after the robot's start and goal are
    drawn: anywhere free, or across the start-goal line (``drift.unmapped_placement``);
    clear of the other obstacles, and of the start and the goal as the robot placement
    keeps them (else left out, counted)."""
    rng = S.extra_rng
    H = S.pos.shape[1] - 1
    sx, sy = S.pos[b, H, 0], S.pos[b, H, 1]
    gx, gy = S.goal[b, H, 0], S.goal[b, H, 1]
    keep = P.robot_radius + 0.25 + _CLEAR
    cand = np.zeros(5)
    for _j in range(P.drift_unmapped):
        placed = False
        for _t in range(P.drift_tries):
            wdt = uniform_range(rng, b, P.drift_size_min, P.drift_size_max)
            lng = uniform_range(rng, b, P.drift_size_min, P.drift_size_max)
            if P.drift_on_path:
                f = uniform_range(rng, b, 0.3, 0.7)
                cand[0] = sx + f * (gx - sx)
                cand[1] = sy + f * (gy - sy)
                ang = math.atan2(gy - sy, gx - sx)
            else:
                ang = uniform_range(rng, b, 0.0, math.pi)
                ext = 0.5 * math.sqrt(wdt * wdt + lng * lng)
                if ext >= P.half:
                    continue
                cand[0] = uniform_range(rng, b, -P.half + ext, P.half - ext)
                cand[1] = uniform_range(rng, b, -P.half + ext, P.half - ext)
            cand[2] = wdt / 2
            cand[3] = lng / 2
            cand[4] = ang
            if (_covers(cand, S.pos[b, H], keep) or _covers(cand, S.goal[b, H], keep)
                    or not _clear_of_people(S, P, b, cand)):
                continue
            placed = True
            for j in range(S.n_rects[b]):
                if not _rects_separated(S.rects[b, j], cand, _CLEAR):
                    placed = False
                    break
            if placed:
                break
        if placed:
            S.rects[b, S.n_rects[b]] = cand
            S.n_rects[b] += 1
        else:
            S.fallbacks[b, FB_UNMAPPED] += 1


@leaf
def is_free(S, P, b, x, y, radius):
    """A disc of ``radius`` at (x, y) is inside the arena and clear of all rectangles."""
    if abs(x) > P.half - radius - _CLEAR or abs(y) > P.half - radius - _CLEAR:
        return False
    return obstacle_distance(x, y, S.rects[b], S.n_rects[b]) > radius + _CLEAR


@leaf
def _in_region(S, b, regions, lim):
    """A uniform point in a uniformly chosen box of ``regions`` (R, 4), kept inside
    +-lim."""
    box = regions[randint(S.rng, b, 0, regions.shape[0] - 1)]
    x = uniform_range(S.rng, b, max(-lim, box[0]), min(lim, box[2]))
    y = uniform_range(S.rng, b, max(-lim, box[1]), min(lim, box[3]))
    return x, y


@leaf
def _place_robot(S, P, L, b):
    rng = S.rng
    H = S.pos.shape[1] - 1
    rr = P.robot_radius
    lim = P.half - rr - _CLEAR
    best = -1
    sx = sy = gx = gy = 0.0
    tries = P.robot_tries
    t = 0
    while t < tries or (best < 0 and t < 10 * tries):
        t += 1
        if L.robot_start.shape[0] > 0:
            x0, y0 = _in_region(S, b, L.robot_start, lim)
        elif P.start_box > 0.0:
            x0 = uniform_range(rng, b, -P.start_box, P.start_box)
            y0 = uniform_range(rng, b, -P.start_box, P.start_box)
        else:
            x0 = uniform_range(rng, b, -lim, lim)
            y0 = uniform_range(rng, b, -lim, lim)
        if not is_free(S, P, b, x0, y0, rr + 0.25):
            continue
        if L.robot_goal.shape[0] > 0:
            x1, y1 = _in_region(S, b, L.robot_goal, lim)
            dist = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
            if dist < P.goal_dist_min or dist > P.goal_dist_max:
                continue
        elif P.start_box > 0.0 and L.robot_start.shape[0] == 0:
            # start and goal each uniform in the box, redrawn until the distance fits
            x1 = uniform_range(rng, b, -P.start_box, P.start_box)
            y1 = uniform_range(rng, b, -P.start_box, P.start_box)
            dist = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
            if dist < P.goal_dist_min or dist > P.goal_dist_max:
                continue
        else:
            dist = uniform_range(rng, b, P.goal_dist_min, P.goal_dist_max)
            ang = uniform_range(rng, b, -math.pi, math.pi)
            x1 = x0 + dist * math.cos(ang)
            y1 = y0 + dist * math.sin(ang)
        if not is_free(S, P, b, x1, y1, rr + 0.25):
            continue
        crossed = 0
        if P.min_crossed > 0:
            for k in range(S.n_rects[b]):
                r = S.rects[b, k]
                if segment_hits_rect(x0, y0, x1, y1, r[0], r[1], r[2], r[3], r[4]):
                    crossed += 1
        if crossed > best:
            best = crossed
            sx, sy, gx, gy = x0, y0, x1, y1
        if best >= P.min_crossed:
            break
    if best < 0:
        # no free start/goal pair found: keep the arena centre line, counted
        S.fallbacks[b, FB_ROBOT] += 1
        sx, sy, gx, gy = -0.5 * P.goal_dist_min, 0.0, 0.5 * P.goal_dist_min, 0.0
    elif best < P.min_crossed:
        S.fallbacks[b, FB_RULE] += 1
    S.pos[b, H, 0] = sx
    S.pos[b, H, 1] = sy
    S.goal[b, H, 0] = gx
    S.goal[b, H, 1] = gy
    S.theta[b] = uniform_range(rng, b, -math.pi, math.pi)


@leaf
def _clear_of_agents(S, P, b, x, y, n_placed, start_clearance):
    """(x, y) keeps a human clear of the humans placed so far, of the robot's goal, and at
    least ``start_clearance`` (and 0.3 m between surfaces) from the robot's start."""
    H = S.pos.shape[1] - 1
    hr = P.human_radius
    for j in range(n_placed):
        if (S.pos[b, j, 0] - x) ** 2 + (S.pos[b, j, 1] - y) ** 2 < (2 * hr + _CLEAR) ** 2:
            return False
    near = hr + P.robot_radius + 0.3
    for k in range(2):  # robot start and robot goal
        px = S.pos[b, H, 0] if k == 0 else S.goal[b, H, 0]
        py = S.pos[b, H, 1] if k == 0 else S.goal[b, H, 1]
        clearance = max(near, start_clearance) if k == 0 else near
        if (px - x) ** 2 + (py - y) ** 2 < clearance * clearance:
            return False
    return True


@leaf
def random_human_goal(S, P, L, b, i):
    """A new free goal for human i: uniform in the arena, or in one of the map's human
    regions; the mirrored position as fallback."""
    hr = P.human_radius
    lim = P.half - hr - _CLEAR
    for _t in range(P.human_tries):
        if L.human_regions.shape[0] > 0:
            x, y = _in_region(S, b, L.human_regions, lim)
        elif P.circle_goals:
            # the reference's rule: a circle point plus U(0, noise) on each axis
            ang = uniform_range(S.rng, b, -math.pi, math.pi)
            x = P.circle_radius * math.cos(ang) + uniform_range(S.rng, b, 0.0, P.circle_noise)
            y = P.circle_radius * math.sin(ang) + uniform_range(S.rng, b, 0.0, P.circle_noise)
        else:
            x = uniform_range(S.rng, b, -lim, lim)
            y = uniform_range(S.rng, b, -lim, lim)
        if is_free(S, P, b, x, y, hr):
            S.goal[b, i, 0] = x
            S.goal[b, i, 1] = y
            return
    S.fallbacks[b, FB_GOAL] += 1
    S.goal[b, i, 0] = -S.pos[b, i, 0]
    S.goal[b, i, 1] = -S.pos[b, i, 1]


@leaf
def _place_humans(S, P, L, b):
    rng = S.rng
    H = S.pos.shape[1] - 1
    hr = P.human_radius
    if P.static_added:  # the reference: dynamic humans plus static ones on top
        n_dyn = randint(rng, b, P.human_min, P.human_max)
        n_static = randint(rng, b, P.static_min, P.static_max)
        n_h = n_dyn + n_static
    else:
        n_h = randint(rng, b, P.human_min, P.human_max)
        n_static = randint(rng, b, P.static_min, min(P.static_max, n_h))
    lim = P.half - hr - _CLEAR
    n = 0
    for k in range(n_h):
        dynamic = k < n_h - n_static
        placed = False
        for _t in range(P.human_tries):
            if L.human_regions.shape[0] > 0:
                x, y = _in_region(S, b, L.human_regions, lim)
                ang = 0.0
            elif dynamic or P.static_on_circle:
                ang = uniform_range(rng, b, -math.pi, math.pi)
                x = P.circle_radius * math.cos(ang) + uniform_range(rng, b, -P.circle_noise,
                                                                     P.circle_noise)
                y = P.circle_radius * math.sin(ang) + uniform_range(rng, b, -P.circle_noise,
                                                                     P.circle_noise)
            else:
                x = uniform_range(rng, b, -lim, lim)
                y = uniform_range(rng, b, -lim, lim)
            clearance = P.start_clearance if dynamic else P.static_start_clearance
            if L.human_regions.shape[0] > 0:
                clearance = 0.0  # map regions place people where the map's author chose
            if not (is_free(S, P, b, x, y, hr) and _clear_of_agents(S, P, b, x, y, n, clearance)):
                continue
            if (dynamic and P.mirror_goal and L.human_regions.shape[0] == 0
                    and not is_free(S, P, b, -x, -y, hr)):
                continue  # the reference redraws a start whose mirrored goal is blocked
            placed = True
            break
        if not placed:
            S.fallbacks[b, FB_HUMAN_DROP] += 1
            continue
        S.pos[b, n, 0] = x
        S.pos[b, n, 1] = y
        S.active[b, n] = True
        S.radius[b, n] = hr + P.safety_margin
        if dynamic:
            S.compute[b, n] = True
            S.max_speed[b, n] = uniform_range(rng, b, P.speed_min, P.speed_max)
            S.reactive[b, n] = uniform(rng, b) < P.reactive_fraction
            if P.sf_fraction > 0.0:  # drawn only then: ORCA-only episodes stay as they were
                S.social_force[b, n] = uniform(rng, b) < P.sf_fraction
            if L.human_regions.shape[0] > 0:
                random_human_goal(S, P, L, b, n)
            elif P.mirror_goal:
                S.goal[b, n, 0] = -x
                S.goal[b, n, 1] = -y
            else:
                # circle crossing: goal opposite the start; random free goal if blocked
                gx = -P.circle_radius * math.cos(ang) + uniform_range(rng, b, -P.circle_noise,
                                                                       P.circle_noise)
                gy = -P.circle_radius * math.sin(ang) + uniform_range(rng, b, -P.circle_noise,
                                                                       P.circle_noise)
                if is_free(S, P, b, gx, gy, hr):
                    S.goal[b, n, 0] = gx
                    S.goal[b, n, 1] = gy
                else:
                    random_human_goal(S, P, L, b, n)
        else:
            S.goal[b, n, 0] = x
            S.goal[b, n, 1] = y
        n += 1
    # reactive humans see the robot (agent H); the others do not
    for i in range(H):
        S.ignore[b, i, H] = not S.reactive[b, i]


@njit(cache=True, inline="always")
def record_pose(S, b):
    """Store env b's robot pose of this step in the observation-delay ring."""
    k = S.pose_hist.shape[1]
    if k > 1:
        H = S.pos.shape[1] - 1
        slot = S.step[b] % k
        S.pose_hist[b, slot, 0] = S.pos[b, H, 0]
        S.pose_hist[b, slot, 1] = S.pos[b, H, 1]
        S.pose_hist[b, slot, 2] = S.theta[b]


@njit(cache=True, inline="always")
def observed_pose(S, b):
    """The robot pose the observation uses: observation_delay steps old (the start pose
    before that many steps were taken)."""
    k = S.pose_hist.shape[1]
    H = S.pos.shape[1] - 1
    if k == 1:
        return S.pos[b, H, 0], S.pos[b, H, 1], S.theta[b]
    slot = (S.step[b] + 1) % k  # written k-1 steps ago
    return S.pose_hist[b, slot, 0], S.pose_hist[b, slot, 1], S.pose_hist[b, slot, 2]


@njit(cache=True)
def reset_envs(S, P, L, R, mask, seeds, seed_rng):
    """Start a new episode in every env b with ``mask[b]`` from ``seeds[b]``; ``L`` is
    the scenario's :class:`~heightnav.maps.layout.MapLayout` (empty for the random arena),
    ``R`` its :class:`~heightnav.crowds.table.ReplayTable` (empty without replay).

    ``seed_rng`` holds the scrambled seeds (see :func:`heightnav.sim.rng.seed_state`).
    """
    H = S.pos.shape[1] - 1
    for b in range(S.pos.shape[0]):
        if not mask[b]:
            continue
        S.seed[b] = seeds[b]
        S.rng[b] = seed_rng[b]
        S.extra_rng[b] = seed_rng[b] ^ EXTRA_STREAM
        S.pos[b] = 0.0
        S.vel[b] = 0.0
        S.pref[b] = 0.0
        S.goal[b] = 0.0
        S.radius[b] = 0.0
        S.max_speed[b] = 0.0
        S.active[b] = False
        S.compute[b] = False
        S.reactive[b] = False
        S.social_force[b] = False
        S.ignore[b] = False
        S.speed_hist[b] = 0.0
        S.rects[b] = 0.0
        S.fallbacks[b] = 0
        _place_obstacles(S, P, L, b)
        if P.drift:  # the map: the obstacles as placed; the world drifts from it below
            S.map_rects[b, :S.n_rects[b]] = S.rects[b, :S.n_rects[b]]
            S.n_map_rects[b] = S.n_rects[b]
        build_static(S, P, b)
        if P.replay:
            S.step[b] = 0
            place_robot_replay(S, P, R, b)
        else:
            _place_robot(S, P, L, b)
            _place_humans(S, P, L, b)
        if P.drift:
            # last, from the second stream: a seed keeps its start, goal and people
            _drift_obstacles(S, P, L, b)
            if P.drift_unmapped > 0:
                _place_unmapped(S, P, b)
            build_static(S, P, b)
        # the robot as an ORCA agent, seen by reactive humans only
        S.active[b, H] = True
        # reactive humans may give the robot a wider berth (robot_radius_scale)
        S.radius[b, H] = P.robot_radius * P.robot_radius_scale + P.safety_margin
        S.max_speed[b, H] = P.max_speed
        S.v[b] = 0.0
        S.w[b] = 0.0
        S.cmd_hist[b] = 0.0
        S.exec_vw[b] = 0.0
        S.step[b] = 0
        for k in range(S.pose_hist.shape[1]):
            S.pose_hist[b, k, 0] = S.pos[b, H, 0]
            S.pose_hist[b, k, 1] = S.pos[b, H, 1]
            S.pose_hist[b, k, 2] = S.theta[b]
        S.outcome[b] = 0
        dx = S.goal[b, H, 0] - S.pos[b, H, 0]
        dy = S.goal[b, H, 1] - S.pos[b, H, 1]
        S.prev_goal_dist[b] = math.sqrt(dx * dx + dy * dy)
        S.path_length[b] = 0.0
        S.min_human_dist[b] = np.inf
        S.near_human_steps[b] = 0
        S.social[b] = 0.0
        err = math.atan2(dy, dx) - S.theta[b]
        S.social[b, SO_HEAD0] = abs(math.atan2(math.sin(err), math.cos(err)))
        S.social[b, SO_THETA] = S.theta[b]
        S.social[b, SO_D0] = S.prev_goal_dist[b]
        S.reward_terms[b] = 0.0
        S.episode_return[b] = 0.0
