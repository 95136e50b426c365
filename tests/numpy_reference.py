"""Plain-NumPy reimplementations of what the simulator's kernels compute, written from
the documented rules (not from the kernels), for tests that could catch a kernel bug:
the static point cloud, the detection set, obstacle corners and polygon distances."""

from __future__ import annotations

import math

import numpy as np


def rect_corners(rect: np.ndarray) -> np.ndarray:
    """(4, 2) corners of a rectangle (cx, cy, half_w, half_h, angle)."""
    cx, cy, hw, hh, ang = rect
    local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    return local @ rot.T + [cx, cy]


def static_segments(rects: np.ndarray, half: float) -> np.ndarray:
    """(S, 2, 2) segments: every rectangle's edges and the four arena walls."""
    segs = []
    for rect in rects:
        c = rect_corners(rect)
        segs += [(c[m], c[(m + 1) % 4]) for m in range(4)]
    wall = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    segs += [(wall[m], wall[(m + 1) % 4]) for m in range(4)]
    return np.array(segs, float)


def ray_segment_distances(origin, directions, segs) -> np.ndarray:
    """(R,) distance along each unit ray to the nearest segment (inf: none)."""
    o = np.asarray(origin, float)
    d = directions[:, None, :]  # (R, 1, 2)
    p, q = segs[None, :, 0], segs[None, :, 1]  # (1, S, 2)
    e = q - p
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    w = p - o
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / denom
        u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / denom
    ok = (np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    return np.where(ok, t, np.inf).min(axis=1)


def ray_circle_distances(origin, directions, centres, radius) -> np.ndarray:
    """(R, C) distance along each unit ray to each circle's boundary (inf: missed)."""
    o = np.asarray(origin, float)
    if len(centres) == 0:
        return np.full((len(directions), 0), np.inf)
    m = o - centres  # (C, 2)
    b = directions @ m.T  # (R, C)
    c = (m ** 2).sum(1) - radius ** 2
    disc = b ** 2 - c
    t = -b - np.sqrt(np.maximum(disc, 0))
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def scan_directions(theta: float, n_rays: int) -> np.ndarray:
    ang = theta + np.arange(n_rays) * 2 * math.pi / n_rays
    return np.stack([np.cos(ang), np.sin(ang)], 1)


def point_cloud(rects, half, pose, n_rays, ray_range) -> np.ndarray:
    """The static point cloud: per ray, the distance to the nearest obstacle or wall."""
    x, y, theta = pose
    dist = ray_segment_distances((x, y), scan_directions(theta, n_rays),
                                 static_segments(rects, half))
    return np.minimum(dist, ray_range)


def detected_set(rects, half, pose, humans, human_radius, n_rays, ray_range, fov_deg,
                 range_min, range_max, occlusion=True, center_ray=False) -> set[int]:
    """Indices of the humans (positions ``humans`` (N, 2)) the robot detects: inside the
    range and the field of view, and, with occlusion, the first thing some scan ray hits
    (or, with ``center_ray``, the first thing the ray towards its centre hits)."""
    x, y, theta = pose
    humans = np.asarray(humans, float).reshape(-1, 2)
    segs = static_segments(rects, half)
    dirs = scan_directions(theta, n_rays)
    wall = np.minimum(ray_segment_distances((x, y), dirs, segs), ray_range)
    t_h = ray_circle_distances((x, y), dirs, humans, human_radius)
    seen = set()
    if len(humans):
        nearest = t_h.argmin(1)
        for k in np.flatnonzero(t_h.min(1) < wall):
            seen.add(int(nearest[k]))
    out = set()
    for i, (hx, hy) in enumerate(humans):
        d = math.hypot(hx - x, hy - y)
        bearing = math.atan2(hy - y, hx - x) - theta
        bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
        if not range_min <= d <= range_max or abs(bearing) > math.radians(fov_deg) / 2:
            continue
        if occlusion and i not in seen:
            if not center_ray:
                continue
            u = np.array([[(hx - x) / d, (hy - y) / d]])
            w = min(ray_segment_distances((x, y), u, segs)[0], ray_range)
            t = ray_circle_distances((x, y), u, humans, human_radius)[0]
            if not (t.min() < w and int(t.argmin()) == i):
                continue
        out.add(i)
    return out


def segment_distance(a0, a1, b0, b1) -> float:
    """Euclidean distance between segments a0-a1 and b0-b1 (0 if they cross)."""
    def cross(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    if (cross(a0, a1, b0) * cross(a0, a1, b1) < 0) and (cross(b0, b1, a0) * cross(b0, b1, a1) < 0):
        return 0.0

    def point_seg(p, s0, s1):
        e = s1 - s0
        t = np.clip(np.dot(p - s0, e) / max(np.dot(e, e), 1e-300), 0, 1)
        return float(np.linalg.norm(p - (s0 + t * e)))

    return min(point_seg(a0, b0, b1), point_seg(a1, b0, b1), point_seg(b0, a0, a1),
               point_seg(b1, a0, a1))


def polygon_distance(pa: np.ndarray, pb: np.ndarray) -> float:
    """Distance between two convex polygons (0 if they overlap or one holds the other)."""
    def inside(p, poly):
        n = len(poly)
        def cross(u, v):
            return u[0] * v[1] - u[1] * v[0]

        signs = [cross(poly[(m + 1) % n] - poly[m], p - poly[m]) for m in range(n)]
        return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)

    if inside(pa[0], pb) or inside(pb[0], pa):
        return 0.0
    return min(segment_distance(pa[m], pa[(m + 1) % len(pa)], pb[k], pb[(k + 1) % len(pb)])
               for m in range(len(pa)) for k in range(len(pb)))
