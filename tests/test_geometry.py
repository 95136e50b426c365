"""The raycaster and the collision test against brute-force references."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from heightnav.sim.geometry import (
    cast_ray,
    cast_scan,
    obstacle_distance,
    ray_direction,
    ray_table,
    rect_signed_distance,
    segment_hits_rect,
    wall_distance,
)
from heightnav.sim.orca import polygons_to_vertices


def rect_polygon(cx, cy, hw, hh, ang):
    c, s = math.cos(ang), math.sin(ang)
    local = [(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)]  # counter-clockwise
    return np.array([(cx + c * x - s * y, cy + s * x + c * y) for x, y in local])


rect_st = st.tuples(
    st.floats(-5, 5), st.floats(-5, 5), st.floats(0.05, 2), st.floats(0.05, 2),
    st.floats(0, math.pi),
)


def _scene(rects, circles, origin):
    """Linked vertices of the rectangles plus a 12 m arena, whether the origin is in free
    space, and the circle centres."""
    half = 6.0
    polys = [rect_polygon(*r) for r in rects]
    polys.append(np.array([(-half, -half), (-half, half), (half, half), (half, -half)]))
    verts, nxt, _, _, _, count = polygons_to_vertices(polys)
    rect_arr = np.array(rects, dtype=np.float64).reshape(-1, 5)
    free = obstacle_distance(origin[0], origin[1], rect_arr, len(rects)) > 0.0
    return verts, nxt, count, free, np.array(circles, dtype=np.float64).reshape(-1, 2)


@settings(max_examples=60, deadline=None)
@given(
    rects=st.lists(rect_st, min_size=0, max_size=8),
    circles=st.lists(st.tuples(st.floats(-5.5, 5.5), st.floats(-5.5, 5.5)), max_size=8),
    origin=st.tuples(st.floats(-5.8, 5.8), st.floats(-5.8, 5.8)),
    heading=st.floats(-math.pi, math.pi),
    n_rays=st.sampled_from([7, 90, 180, 360]),
)
def test_scan_equals_brute_force_rays(rects, circles, origin, heading, n_rays):
    verts, nxt, count, free, centres = _scene(rects, circles, origin)
    ox, oy = origin
    valid = np.ones(len(centres), np.bool_)
    table = ray_table(n_rays)
    dist = np.empty(n_rays)
    hit = np.empty(n_rays, np.int64)
    # culling is only claimed for an origin in free space; test both flags where valid
    for flag in ([True, False] if free else [False]):
        cast_scan(ox, oy, heading, table, verts, nxt, count, flag, centres, 0.3, valid,
                  len(centres), 25.0, dist, hit)
        for k in range(n_rays):
            dx, dy = ray_direction(table, k, math.cos(heading), math.sin(heading))
            ref_d, ref_h = cast_ray(ox, oy, dx, dy, verts, nxt, count, centres, 0.3, valid,
                                    len(centres), 25.0)
            assert dist[k] == ref_d and hit[k] == ref_h, (k, dist[k], ref_d, hit[k], ref_h)


def _point_in_convex(poly, x, y):
    for i in range(4):
        ax, ay = poly[i]
        bx, by = poly[(i + 1) % 4]
        if (bx - ax) * (y - ay) - (by - ay) * (x - ax) < 0:
            return False
    return True


def _seg_dist(x, y, a, b):
    ab = b - a
    t = np.clip(np.dot([x - a[0], y - a[1]], ab) / np.dot(ab, ab), 0, 1)
    return math.hypot(x - a[0] - t * ab[0], y - a[1] - t * ab[1])


@settings(max_examples=200, deadline=None)
@given(rect=rect_st, p=st.tuples(st.floats(-8, 8), st.floats(-8, 8)))
def test_rect_signed_distance_is_exact(rect, p):
    poly = rect_polygon(*rect)
    boundary = min(_seg_dist(p[0], p[1], poly[i], poly[(i + 1) % 4]) for i in range(4))
    expected = -boundary if _point_in_convex(poly, *p) else boundary
    got = rect_signed_distance(p[0], p[1], *rect)
    assert abs(got - expected) < 1e-9


@settings(max_examples=200, deadline=None)
@given(rect=rect_st, a=st.tuples(st.floats(-8, 8), st.floats(-8, 8)),
       b=st.tuples(st.floats(-8, 8), st.floats(-8, 8)))
def test_segment_hits_rect_matches_dense_sampling(rect, a, b):
    ts = np.linspace(0, 1, 4001)
    pts = np.outer(1 - ts, a) + np.outer(ts, b)
    d = np.array([rect_signed_distance(x, y, *rect) for x, y in pts])
    got = segment_hits_rect(a[0], a[1], b[0], b[1], *rect)
    step = math.hypot(b[0] - a[0], b[1] - a[1]) / 4000
    if d.min() < -step:  # clearly crosses
        assert got
    if d.min() > step:  # clearly misses
        assert not got


@settings(max_examples=200, deadline=None)
@given(st.floats(-5.9, 5.9), st.floats(-5.9, 5.9))
def test_wall_distance_is_the_distance_to_the_nearest_of_the_four_walls(x, y):
    half = 6.0
    walls = [half - x, half + x, half - y, half + y]  # right, left, top, bottom
    assert wall_distance(x, y, half) == min(walls)
    # near the top wall the y wall decides, whatever x is
    assert wall_distance(0.0, 5.9, half) == 6.0 - 5.9
    assert wall_distance(-5.5, 0.0, half) == 0.5
