"""Geometry kernels: the one collision test and the one raycaster.

Static geometry of an environment is a set of polygons stored as linked vertices
(RVO2's layout): vertex ``k`` starts the edge ``verts[k] -> verts[next[k]]``.
Rectangles are counter-clockwise (agents outside); the arena boundary is one
clockwise polygon (agents inside). Collisions use the rectangles themselves
(exact signed distance to a rotated rectangle) and the wall lines; ORCA and every
ray use the edges. Both are built from the same rectangles in :mod:`world`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import leaf

INF = np.inf


# ----------------------------------------------------------------------- distances


@njit(cache=True, inline="always")
def point_segment_dist_sq(px, py, ax, ay, bx, by):
    ex = bx - ax
    ey = by - ay
    len_sq = ex * ex + ey * ey
    t = 0.0
    if len_sq > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey) / len_sq
        t = min(1.0, max(0.0, t))
    dx = px - (ax + t * ex)
    dy = py - (ay + t * ey)
    return dx * dx + dy * dy


@njit(cache=True, inline="always")
def rect_signed_distance(px, py, cx, cy, half_w, half_h, angle):
    """Signed distance from a point to a rotated rectangle (negative inside)."""
    c = math.cos(angle)
    s = math.sin(angle)
    dx = px - cx
    dy = py - cy
    lx = abs(c * dx + s * dy) - half_w
    ly = abs(-s * dx + c * dy) - half_h
    ox = max(lx, 0.0)
    oy = max(ly, 0.0)
    return math.sqrt(ox * ox + oy * oy) + min(max(lx, ly), 0.0)


@njit(cache=True, inline="always")
def wall_distance(px, py, half):
    """Distance from a point inside the arena to the nearest wall (negative outside)."""
    return min(half - abs(px), half - abs(py))


@leaf
def obstacle_distance(px, py, rects, n_rects):
    """Smallest signed distance from a point to any rectangle (INF if none).

    ``rects`` rows are (cx, cy, half_w, half_h, angle).
    """
    best = INF
    for k in range(n_rects):
        d = rect_signed_distance(px, py, rects[k, 0], rects[k, 1], rects[k, 2], rects[k, 3],
                                 rects[k, 4])
        if d < best:
            best = d
    return best


@njit(cache=True)
def segment_hits_rect(ax, ay, bx, by, cx, cy, half_w, half_h, angle):
    """True if the segment a-b intersects the (closed) rotated rectangle (slab test)."""
    c = math.cos(angle)
    s = math.sin(angle)
    # segment in the rectangle frame
    x0 = c * (ax - cx) + s * (ay - cy)
    y0 = -s * (ax - cx) + c * (ay - cy)
    x1 = c * (bx - cx) + s * (by - cy)
    y1 = -s * (bx - cx) + c * (by - cy)
    t_lo = 0.0
    t_hi = 1.0
    dx = x1 - x0
    dy = y1 - y0
    for axis in range(2):
        p0 = x0 if axis == 0 else y0
        d = dx if axis == 0 else dy
        h = half_w if axis == 0 else half_h
        if abs(d) < 1e-12:
            if p0 < -h or p0 > h:
                return False
        else:
            t1 = (-h - p0) / d
            t2 = (h - p0) / d
            if t1 > t2:
                t1, t2 = t2, t1
            t_lo = max(t_lo, t1)
            t_hi = min(t_hi, t2)
            if t_lo > t_hi:
                return False
    return True


# ----------------------------------------------------------------------- rays


@njit(cache=True, inline="always")
def ray_segment(ox, oy, dx, dy, ax, ay, bx, by):
    """Distance along the unit ray (o, d) to segment a-b, INF if it misses."""
    ex = bx - ax
    ey = by - ay
    denom = dx * ey - dy * ex
    if abs(denom) < 1e-12:
        return INF
    wx = ax - ox
    wy = ay - oy
    t_num = wx * ey - wy * ex
    u_num = wx * dy - wy * dx
    if denom < 0.0:  # one division, only for hits
        denom = -denom
        t_num = -t_num
        u_num = -u_num
    if t_num >= 0.0 and 0.0 <= u_num <= denom:
        return t_num / denom
    return INF


@njit(cache=True, inline="always")
def ray_circle(ox, oy, dx, dy, cx, cy, radius):
    """Distance along the unit ray to the circle's boundary; 0 if o is inside."""
    wx = cx - ox
    wy = cy - oy
    c = wx * wx + wy * wy - radius * radius
    if c <= 0.0:
        return 0.0
    b = wx * dx + wy * dy
    if b <= 0.0:
        return INF
    disc = b * b - c
    if disc < 0.0:
        return INF
    return b - math.sqrt(disc)


@leaf
def cast_ray(ox, oy, dx, dy, verts, nxt, n_verts, circles, radius, circle_valid, n_circles,
             max_range):
    """Cast one ray along the unit vector (dx, dy); returns (distance, hit) where hit is
    -1 for nothing or a static edge, else the index of the circle hit first.
    Brute force over all primitives: the reference the scans are tested against."""
    best = max_range
    hit = -1
    for k in range(n_verts):
        j = nxt[k]
        t = ray_segment(ox, oy, dx, dy, verts[k, 0], verts[k, 1], verts[j, 0], verts[j, 1])
        if t < best:
            best = t
            hit = -1
    for k in range(n_circles):
        if circle_valid[k]:
            t = ray_circle(ox, oy, dx, dy, circles[k, 0], circles[k, 1], radius)
            if t < best:
                best = t
                hit = k
    return best, hit


@njit(cache=True, inline="always")
def _edge(verts, nxt, k):
    """Endpoints (ax, ay, bx, by) of edge k of the linked polygon vertices."""
    j = nxt[k]
    return verts[k, 0], verts[k, 1], verts[j, 0], verts[j, 1]


@njit(cache=True, inline="always")
def _back_face(ox, oy, ax, ay, bx, by):
    """The origin lies strictly left of edge a->b, i.e. inside its solid side (solid is
    left of every edge: CCW obstacles, CW arena); a ray from free space cannot hit such an
    edge first."""
    return (bx - ax) * (oy - ay) - (by - ay) * (ox - ax) > 0.0


def ray_table(n_rays: int) -> np.ndarray:
    """(n_rays, 2) unit directions of a full scan relative to the heading: ray k at
    angle k * 2pi / n_rays (counter-clockwise)."""
    ang = np.arange(n_rays) * (2.0 * math.pi / n_rays)
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


@njit(cache=True, inline="always")
def ray_direction(table, k, cos_h, sin_h):
    """World direction of ray k of a scan whose heading has (cos_h, sin_h)."""
    return (cos_h * table[k, 0] - sin_h * table[k, 1],
            sin_h * table[k, 0] + cos_h * table[k, 1])


@njit(cache=True, inline="always")
def fast_atan2(y, x):
    """atan2 within 1e-5 rad (odd minimax polynomial); used only to find which rays an
    edge or circle may hit, where one ray of margin absorbs the error."""
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    if mx == 0.0:
        return 0.0
    a = min(ax, ay) / mx
    s = a * a
    r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a
    if ay > ax:
        r = 1.57079637 - r
    if x < 0.0:
        r = 3.14159265 - r
    if y < 0.0:
        r = -r
    return r


@njit(cache=True, inline="always")
def _wrap_2pi(x):
    """``x % (2 pi)``, bit for bit, without the float modulo (slow in a hot loop): for
    |x| < 4 pi one exact (Sterbenz) or identically rounded add/subtract does it."""
    two_pi = 2.0 * math.pi
    if x >= 0.0:
        if x < two_pi:
            return x
        if x < 2.0 * two_pi:
            return x - two_pi
    elif x > -2.0 * two_pi:
        if x >= -two_pi:
            return x + two_pi
        return (x + two_pi) + two_pi
    return x % two_pi


@njit(cache=True)
def _span_rays(rel_lo, rel_span, d_angle, n_rays):
    """First ray index and count of rays that may hit an angular interval."""
    if rel_span >= math.pi - 0.01:
        return 0, n_rays
    first = int(math.floor(rel_lo / d_angle)) - 1
    last = int(math.ceil((rel_lo + rel_span) / d_angle)) + 1
    return first, min(last - first + 1, n_rays)


@leaf
def scan_segments(ox, oy, heading, table, verts, nxt, n_verts, in_free_space, out_dist,
                  out_hit):
    """Lower ``out_dist`` (ray k along :func:`ray_direction`) by every static edge.

    Equals :func:`cast_ray` ray by ray (tested); faster because each edge only tests
    the rays inside its angular span, and, when the origin is in free space, only
    edges facing it: solid lies left of every edge (CCW obstacles, CW arena), so a
    ray from free space enters the solid through an edge that has the origin on its
    right. Rays lowered by an edge get ``out_hit = -1``.
    """
    n_rays = out_dist.shape[0]
    two_pi = 2.0 * math.pi
    d_angle = two_pi / n_rays
    cos_h = math.cos(heading)
    sin_h = math.sin(heading)
    for e in range(n_verts):
        ax, ay, bx, by = _edge(verts, nxt, e)
        if in_free_space and _back_face(ox, oy, ax, ay, bx, by):
            continue
        a0 = fast_atan2(ay - oy, ax - ox) - heading
        a1 = fast_atan2(by - oy, bx - ox) - heading
        diff = _wrap_2pi(a1 - a0)  # in [0, 2pi)
        if diff > math.pi:  # the short way goes from a1 to a0
            lo = a1
            span = two_pi - diff
        else:
            lo = a0
            span = diff
        first, count = _span_rays(_wrap_2pi(lo), span, d_angle, n_rays)
        k = first % n_rays
        for _c in range(count):
            dx, dy = ray_direction(table, k, cos_h, sin_h)
            t = ray_segment(ox, oy, dx, dy, ax, ay, bx, by)
            if t < out_dist[k]:
                out_dist[k] = t
                out_hit[k] = -1
            k += 1
            if k == n_rays:
                k = 0


@leaf
def scan_circles(ox, oy, heading, table, circles, radius, circle_valid, n_circles, out_dist,
                 out_hit):
    """Lower ``out_dist`` by every valid circle; ``out_hit[k]`` = circle index hit."""
    n_rays = out_dist.shape[0]
    two_pi = 2.0 * math.pi
    d_angle = two_pi / n_rays
    cos_h = math.cos(heading)
    sin_h = math.sin(heading)
    for h in range(n_circles):
        if not circle_valid[h]:
            continue
        cx = circles[h, 0]
        cy = circles[h, 1]
        dist = math.sqrt((cx - ox) ** 2 + (cy - oy) ** 2)
        if dist <= radius:
            first, count = 0, n_rays
        else:
            half = math.asin(radius / dist)
            centre = fast_atan2(cy - oy, cx - ox) - heading
            first, count = _span_rays(_wrap_2pi(centre - half), 2.0 * half, d_angle, n_rays)
        k = first % n_rays
        for _c in range(count):
            dx, dy = ray_direction(table, k, cos_h, sin_h)
            t = ray_circle(ox, oy, dx, dy, cx, cy, radius)
            if t < out_dist[k]:
                out_dist[k] = t
                out_hit[k] = h
            k += 1
            if k == n_rays:
                k = 0


@leaf
def cast_scan(ox, oy, heading, table, verts, nxt, n_verts, in_free_space, circles, radius,
              circle_valid, n_circles, max_range, out_dist, out_hit):
    """A full scan (ray k along :func:`ray_direction`): edges first, then circles, in the
    order :func:`cast_ray` takes them. Misses read ``max_range``."""
    out_dist[:] = max_range
    out_hit[:] = -1
    scan_segments(ox, oy, heading, table, verts, nxt, n_verts, in_free_space, out_dist,
                  out_hit)
    scan_circles(ox, oy, heading, table, circles, radius, circle_valid, n_circles, out_dist,
                 out_hit)
