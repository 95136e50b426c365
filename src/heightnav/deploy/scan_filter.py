"""Remove the LiDAR returns that fall on the pre-built map, so a people detector (DR-SPAAM
and the like) sees people, not walls and furniture: the paper's TurtleBot pipeline does
this before detection (its appendix, "Real-world experiment setup"). And the reverse, for
a policy whose point cloud is the live scan (``heightnav ros run --point-cloud scan``):
:class:`ScanPointCloud` removes the returns on the detected people (the policy sees them
as humans already) and keeps the furniture, resampled to the policy's rays.

:class:`MapReturnFilter` is the ROS-free core: a return is *on the map* when its end
point lies within ``tolerance`` metres of an occupied map cell (the cell's square, not its
centre). ``heightnav ros scan-filter`` (:class:`ScanFilterNode`, needs the [ros] extra)
subscribes to a ``sensor_msgs/LaserScan`` and the robot's pose and publishes the scan with
those returns set to +inf ("no return", REP 117), every other field unchanged.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np

from ..maps.io import OccupancyMap


class MapReturnFilter:
    """Which scan end points lie within ``tolerance`` m of the map's occupied cells."""

    def __init__(self, grid: OccupancyMap, tolerance: float) -> None:
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise ValueError(f"tolerance={tolerance!r}: must be metres >= 0")
        self.grid = grid
        self.tolerance = float(tolerance)
        res = grid.resolution
        reach = int(math.ceil(self.tolerance / res)) + 1
        offs = np.arange(-reach, reach + 1)
        dr, dc = np.meshgrid(offs, offs, indexing="ij")
        self._offsets = np.stack([dr.ravel(), dc.ravel()], 1)  # cells to look at

    def on_map(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool for (N, 2) world points: within tolerance of an occupied cell."""
        g = self.grid
        res, (ox, oy) = g.resolution, g.origin
        rows, cols = g.occupied.shape
        pts = np.asarray(points, float).reshape(-1, 2)
        out = np.zeros(len(pts), bool)
        finite = np.isfinite(pts).all(1)
        if not finite.any():
            return out
        p = pts[finite]
        cell = np.floor((p - [ox, oy]) / res).astype(np.int64)[:, ::-1]  # (row, col)
        hit = np.zeros(len(p), bool)
        for dr, dc in self._offsets:
            r, c = cell[:, 0] + dr, cell[:, 1] + dc
            inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
            occ = np.zeros(len(p), bool)
            occ[inside] = g.occupied[r[inside], c[inside]]
            if not occ.any():
                continue
            # distance from the point to the cell's square
            lo_x, lo_y = ox + c * res, oy + r * res
            dx = np.maximum(np.maximum(lo_x - p[:, 0], 0.0), p[:, 0] - (lo_x + res))
            dy = np.maximum(np.maximum(lo_y - p[:, 1], 0.0), p[:, 1] - (lo_y + res))
            hit |= occ & (np.hypot(dx, dy) <= self.tolerance + 1e-9)
        out[finite] = hit
        return out

    def filter(self, ranges: np.ndarray, angle_min: float, angle_increment: float,
               range_min: float, range_max: float, pose: tuple[float, float, float]
               ) -> tuple[np.ndarray, np.ndarray]:
        """(filtered ranges, removed mask) of one scan taken from the sensor pose
        (x, y, yaw) in the map frame; returns outside [range_min, range_max] are kept
        as they are (they are no returns already)."""
        r = np.asarray(ranges, np.float64)
        ang = pose[2] + angle_min + angle_increment * np.arange(len(r))
        valid = np.isfinite(r) & (r >= range_min) & (r <= range_max)
        pts = np.stack([pose[0] + r * np.cos(ang), pose[1] + r * np.sin(ang)], 1)
        pts[~valid] = np.nan
        removed = self.on_map(pts) & valid
        out = np.asarray(ranges, np.float32).copy()
        out[removed] = np.inf
        return out, removed


def sensor_pose(base: tuple[float, float, float], offset: tuple[float, float, float]
                ) -> tuple[float, float, float]:
    """The LiDAR's pose in the map frame from the base pose and the base->laser offset."""
    x, y, yaw = base
    lx, ly, lyaw = offset
    return (x + math.cos(yaw) * lx - math.sin(yaw) * ly,
            y + math.sin(yaw) * lx + math.cos(yaw) * ly, yaw + lyaw)


class Scan(NamedTuple):
    """One ``sensor_msgs/LaserScan``'s geometry and ranges (REP 117: inf / NaN or a range
    outside [range_min, range_max] is no return)."""

    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float


def scan_problem(scan: Scan) -> str | None:
    """Why a scan cannot be used (None: it can): the checks the policy node applies."""
    values = (scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max)
    if not all(math.isfinite(v) for v in values):
        return "a non-finite angle or range limit"
    if scan.angle_increment <= 0:
        return f"angle_increment {scan.angle_increment!r} <= 0"
    if not 0 <= scan.range_min < scan.range_max:
        return f"range limits [{scan.range_min!r}, {scan.range_max!r}] are not 0 <= min < max"
    n = len(scan.ranges)
    if n == 0:
        return "no ranges"
    if n * scan.angle_increment > 2 * math.pi + 1e-6 * n:
        return f"{n} beams of {scan.angle_increment!r} rad cover more than a turn"
    return None


class ScanPointCloud:
    """A live LiDAR scan as the policy's point cloud: the returns on detected people
    removed (within ``person_radius + tolerance`` of one), the rest binned to the policy's
    ``num_rays`` rays around the robot's centre (ray k at heading + k 2 pi / num_rays; the
    nearest return of a ray's beams; a ray no beam falls into reads ``ray_range``, so give
    it a scan at least as fine), capped at ``ray_range``. ``laser_offset``: the sensor's
    (x, y, yaw) on the base.

    The simulator's 'lidar' source knows which person each ray hit; a robot only knows
    where its detections are, hence the distance rule here."""

    def __init__(self, num_rays: int, ray_range: float, person_radius: float,
                 tolerance: float = 0.1,
                 laser_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise ValueError(f"tolerance={tolerance!r}: must be metres >= 0")
        self.num_rays, self.ray_range = int(num_rays), float(ray_range)
        self.person_reach = float(person_radius) + float(tolerance)
        self.laser_offset = tuple(float(v) for v in laser_offset)

    def ranges(self, scan: Scan, pose: tuple[float, float, float],
               people: np.ndarray) -> np.ndarray:
        """(num_rays,) float32 ranges of ``scan`` taken at the base ``pose`` (x, y, yaw,
        map frame), ``people``: (K, 2) detections in the map frame."""
        why = scan_problem(scan)
        if why:
            raise ValueError(f"scan: {why}")
        r = np.asarray(scan.ranges, np.float64)
        valid = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        sx, sy, syaw = sensor_pose(pose, self.laser_offset)
        ang = syaw + scan.angle_min + scan.angle_increment * np.arange(len(r))
        rv = np.where(valid, r, 0.0)
        px, py = sx + rv * np.cos(ang), sy + rv * np.sin(ang)
        people = np.asarray(people, np.float64).reshape(-1, 2)
        if len(people):
            near = np.hypot(px[:, None] - people[None, :, 0],
                            py[:, None] - people[None, :, 1]).min(axis=1)
            valid &= near > self.person_reach
        dx, dy = px - pose[0], py - pose[1]
        step = 2 * math.pi / self.num_rays
        bearing = np.mod(np.arctan2(dy, dx) - pose[2], 2 * math.pi)
        k = np.rint(bearing / step).astype(np.int64) % self.num_rays
        out = np.full(self.num_rays, self.ray_range)
        np.minimum.at(out, k[valid], np.minimum(np.hypot(dx, dy)[valid], self.ray_range))
        return out.astype(np.float32)


def make_node(map_yaml: str | None) -> Any:
    """The ROS 2 node (imports rclpy only here: the core above works without it)."""
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan

    from ..maps.io import clean_occupancy, load_map, resolve_map_file

    class ScanFilterNode(Node):
        """LaserScan + odometry (map frame) in, the scan without map returns out."""

        def __init__(self) -> None:
            super().__init__("heightnav_scan_filter")

            def param(name, default):
                return self.declare_parameter(
                    name, default, ParameterDescriptor(dynamic_typing=True)).value

            path = map_yaml or param("map", "")
            if not path:
                raise ValueError("the scan filter needs a map (--map or -p map:=...)")
            tol = float(param("tolerance", 0.15))
            min_cells = int(param("map_min_blob_cells", 0))
            grid = load_map(resolve_map_file(str(path)))
            if min_cells:
                grid = OccupancyMap(clean_occupancy(grid.occupied, min_cells),
                                    grid.resolution, grid.origin)
            self.filter = MapReturnFilter(grid, tol)
            self.offset = tuple(float(param(f"laser_{k}", 0.0)) for k in ("x", "y", "yaw"))
            self.stale_s = float(param("stale_timeout", 0.5))
            if not 0 < self.stale_s < 3600:
                raise ValueError(f"stale_timeout={self.stale_s}: seconds in (0, 3600)")
            scan_topic = str(param("scan_topic", "scan"))
            odom_topic = str(param("odom_topic", "odom"))
            out_topic = str(param("output_topic", "scan_filtered"))
            self.pose: tuple[float, float, float] | None = None
            self.pose_time = -math.inf  # arrival, monotonic
            self.scans = self.removed = 0
            self._warned = 0.0
            self.pub = self.create_publisher(LaserScan, out_topic, 10)
            self.create_subscription(Odometry, odom_topic, self.on_odom, 10)
            self.create_subscription(LaserScan, scan_topic, self.on_scan, 10)

        def on_odom(self, msg) -> None:
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            if all(map(math.isfinite, (p.x, p.y, yaw))):
                self.pose = (p.x, p.y, yaw)
                self.pose_time = time.monotonic()

        def on_scan(self, msg) -> None:
            # without a fresh pose the map cannot be placed: publish nothing (a detector
            # then sees no scan, and the policy node stops on stale detections)
            if self.pose is None or time.monotonic() - self.pose_time > self.stale_s:
                now = time.monotonic()
                if now - self._warned > 2.0:
                    self.get_logger().warning("no fresh pose: scan not filtered, not passed on")
                    self._warned = now
                return
            ranges, removed = self.filter.filter(
                np.asarray(msg.ranges), msg.angle_min, msg.angle_increment, msg.range_min,
                msg.range_max, sensor_pose(self.pose, self.offset))
            out = LaserScan()
            out.header = msg.header
            for key in ("angle_min", "angle_max", "angle_increment", "time_increment",
                        "scan_time", "range_min", "range_max"):
                setattr(out, key, getattr(msg, key))
            out.ranges = ranges.tolist()
            out.intensities = list(msg.intensities)
            self.pub.publish(out)
            self.scans += 1
            self.removed += int(removed.sum())

    return ScanFilterNode()
