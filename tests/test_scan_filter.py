"""The LiDAR scan filter: map returns removed, people kept; the core on a synthetic scan
and the ROS node through real rclpy processes."""

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from heightnav.deploy.scan_filter import MapReturnFilter, sensor_pose
from heightnav.maps.io import OccupancyMap, load_map, save_map

RES = 0.05
PERSON = (1.5, 0.0, 0.25)  # a person (x, y, radius) 0.5 m in front of the inner wall


def _room(tmp_path):
    """A 6 m x 6 m room (0.1 m walls) with an inner wall at x = 2.0-2.1, |y| <= 1."""
    n = int(6 / RES)
    occ = np.zeros((n, n), bool)
    occ[:2], occ[-2:], occ[:, :2], occ[:, -2:] = True, True, True, True
    col = int((2.0 + 3) / RES)
    occ[int((-1 + 3) / RES):int((1 + 3) / RES), col:col + 2] = True
    path = save_map(occ, RES, (-3.0, -3.0), tmp_path / "room.yaml")
    return path, load_map(path)


def _scan(grid: OccupancyMap, pose, n=360, person=PERSON, range_max=10.0):
    """Ranges by marching each ray to the first occupied cell or the person's disc, and
    which rays ended on the person."""
    ranges, on_person = np.full(n, np.inf), np.zeros(n, bool)
    steps = np.arange(1, int(range_max / 0.002)) * 0.002
    for k in range(n):
        a = pose[2] + 2 * math.pi * k / n
        xs, ys = pose[0] + steps * math.cos(a), pose[1] + steps * math.sin(a)
        r = np.floor((ys - grid.origin[1]) / RES).astype(int)
        c = np.floor((xs - grid.origin[0]) / RES).astype(int)
        inside = (r >= 0) & (r < grid.occupied.shape[0]) & (c >= 0) & \
            (c < grid.occupied.shape[1])
        wall = np.zeros(len(steps), bool)
        wall[inside] = grid.occupied[r[inside], c[inside]]
        body = np.hypot(xs - person[0], ys - person[1]) <= person[2]
        first = np.flatnonzero(wall | body)
        if len(first):
            ranges[k] = steps[first[0]]
            on_person[k] = body[first[0]]
    return ranges, on_person


def test_core_removes_exactly_the_map_returns_and_keeps_the_person(tmp_path):
    _, grid = _room(tmp_path)
    pose = (0.0, 0.0, 0.3)
    ranges, on_person = _scan(grid, pose)
    assert on_person.sum() >= 10 and np.isfinite(ranges).all()
    filt = MapReturnFilter(grid, tolerance=0.15)
    out, removed = filt.filter(ranges, 0.0, 2 * math.pi / 360, 0.05, 10.0, pose)
    np.testing.assert_array_equal(removed, ~on_person)  # every wall return, no person one
    assert np.isinf(out[removed]).all()
    np.testing.assert_array_equal(out[on_person], ranges[on_person].astype(np.float32))
    # no returns (inf, NaN, beyond range_max) stay what they were
    odd = ranges.copy()
    odd[[0, 1, 2]] = [np.inf, np.nan, 50.0]
    out, removed = filt.filter(odd, 0.0, 2 * math.pi / 360, 0.05, 10.0, pose)
    assert not removed[:3].any() and np.isinf(out[0]) and np.isnan(out[1]) and out[2] == 50.0


def test_tolerance_is_a_distance_to_the_cells_squares(tmp_path):
    _, grid = _room(tmp_path)
    filt = MapReturnFilter(grid, tolerance=0.15)
    # the inner wall's face is x = 2.0 (|y| < 1): 0.14 m off it is on the map, 0.16 not
    pts = np.array([[2.0 - 0.14, 0.0], [2.0 - 0.16, 0.0], [2.05, 0.5], [0.0, 0.0],
                    [2.0 - 0.1, 1.0 + 0.1]])  # the last: 0.141 m from the wall's corner
    assert filt.on_map(pts).tolist() == [True, False, True, False, True]
    with pytest.raises(ValueError, match="tolerance"):
        MapReturnFilter(grid, tolerance=-1.0)


def test_sensor_pose_applies_the_mounting_offset():
    x, y, yaw = sensor_pose((1.0, 2.0, math.pi / 2), (0.2, 0.0, 0.1))
    assert (x, y, yaw) == pytest.approx((1.0, 2.2, math.pi / 2 + 0.1))


def test_scan_filter_node_through_ros(tmp_path):
    rclpy = pytest.importorskip("rclpy")
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    path, grid = _room(tmp_path)
    pose = (-0.5, 0.3, -0.4)
    ranges, on_person = _scan(grid, pose, n=240)
    domain = str(120 + os.getpid() % 80)
    env = {**os.environ, "ROS_DOMAIN_ID": domain}
    proc = subprocess.Popen([sys.executable, "-m", "heightnav.cli", "ros", "scan-filter",
                             "--map", str(path), "--duration", "60", "--ros-args",
                             "-p", "tolerance:=0.15", "-p", "scan_topic:=front_scan"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = domain
    rclpy.init()
    node = rclpy.create_node("scan_filter_test")
    got = []
    node.create_subscription(LaserScan, "scan_filtered", got.append, 10)
    scan_pub = node.create_publisher(LaserScan, "front_scan", 10)
    odom_pub = node.create_publisher(Odometry, "odom", 10)
    scan = LaserScan()
    scan.header.frame_id = "laser"
    scan.angle_min, scan.angle_increment = 0.0, 2 * math.pi / 240
    scan.angle_max = scan.angle_increment * 239
    scan.range_min, scan.range_max = 0.05, 10.0
    scan.ranges = ranges.astype(np.float32).tolist()
    scan.intensities = [float(k) for k in range(240)]
    odom = Odometry()
    odom.header.frame_id = "map"
    odom.pose.pose.position.x, odom.pose.pose.position.y = pose[0], pose[1]
    odom.pose.pose.orientation.z = math.sin(pose[2] / 2)
    odom.pose.pose.orientation.w = math.cos(pose[2] / 2)
    try:
        deadline = time.monotonic() + 45
        while not got and time.monotonic() < deadline and proc.poll() is None:
            odom_pub.publish(odom)
            scan_pub.publish(scan)
            rclpy.spin_once(node, timeout_sec=0.1)
        assert got, "no filtered scan arrived"
        out = np.array(got[-1].ranges)
        np.testing.assert_array_equal(np.isinf(out), ~on_person)
        np.testing.assert_array_equal(out[on_person], ranges[on_person].astype(np.float32))
        assert list(got[-1].intensities) == list(scan.intensities)
        assert got[-1].header.frame_id == "laser"
    finally:
        node.destroy_node()
        rclpy.shutdown()
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old
        proc.terminate()
        out_text, _ = proc.communicate(timeout=30)
    assert '"returns_removed"' in out_text, out_text


# ---- the scan as the policy's point cloud (issue 44) --------------------------------

from heightnav.deploy.scan_filter import Scan, ScanPointCloud, scan_problem  # noqa: E402


def _wall_scan(n=360, wall_x=2.0, origin=(0.0, 0.0)):
    """A 360 degree scan of a wall at x = wall_x (nothing else), taken at ``origin``."""
    ang = np.arange(n) * 2 * np.pi / n
    with np.errstate(divide="ignore"):
        r = np.where(np.cos(ang) > 1e-9, (wall_x - origin[0]) / np.cos(ang), np.inf)
    return Scan(r.astype(np.float32), 0.0, 2 * np.pi / n, 0.0, 25.0)


def test_the_scan_point_cloud_is_binned_around_the_robot_centre_from_an_offset_laser():
    cloud = ScanPointCloud(180, 25.0, 0.3, laser_offset=(0.2, 0.0, 0.0))
    out = cloud.ranges(_wall_scan(origin=(0.2, 0.0)), (0.0, 0.0, 0.0), np.zeros((0, 2)))
    assert out[0] == pytest.approx(2.0, abs=1e-4)  # 1.8 m from the laser, 2 m from the base
    assert out[90] == 25.0  # straight back: no return
    # ray 30 (60 degrees) holds the nearest return of the beams within +-1 degree of it
    # (seen from the base): 2 / cos(59) .. 2 / cos(60) m
    assert 2 / np.cos(np.radians(59)) - 1e-4 <= out[30] <= 4.0 + 1e-4


def test_returns_on_detected_people_are_removed_and_the_furniture_kept():
    scan = _wall_scan(n=180, wall_x=2.0)
    r = scan.ranges.copy()
    r[0] = 1.0  # a person standing 1 m ahead (0.3 m radius: its front at 1.0)
    cloud = ScanPointCloud(180, 25.0, 0.3)
    out = cloud.ranges(scan._replace(ranges=r), (0.0, 0.0, 0.0), np.array([[1.3, 0.0]]))
    assert out[0] == 25.0  # the person's return removed
    assert out[5] == pytest.approx(2.0 / np.cos(np.radians(10)), abs=1e-4)  # the wall kept
    out = cloud.ranges(scan._replace(ranges=r), (0.0, 0.0, 0.0), np.zeros((0, 2)))
    assert out[0] == pytest.approx(1.0)  # not detected: an obstacle like any other


def test_invalid_returns_and_a_coarse_scan_read_no_return():
    r = np.array([np.nan, np.inf, 0.01, 30.0] + [3.0] * 86, np.float32)
    scan = Scan(r, 0.0, 2 * np.pi / 90, 0.05, 25.0)
    out = ScanPointCloud(180, 25.0, 0.3).ranges(scan, (0.0, 0.0, 0.0), np.zeros((0, 2)))
    assert (out[[0, 2, 4, 6]] == 25.0).all()  # NaN, inf, below range_min, above range_max
    assert out[8] == pytest.approx(3.0) and (out[1::2] == 25.0).all()  # no beam: no return


@pytest.mark.parametrize("scan, why", [
    (Scan(np.ones(10, np.float32), 0.0, 0.0, 0.0, 25.0), "angle_increment"),
    (Scan(np.ones(10, np.float32), float("nan"), 0.1, 0.0, 25.0), "non-finite"),
    (Scan(np.ones(10, np.float32), 0.0, 0.1, 5.0, 2.0), "range limits"),
    (Scan(np.ones(0, np.float32), 0.0, 0.1, 0.0, 25.0), "no ranges"),
    (Scan(np.ones(100, np.float32), 0.0, 0.1, 0.0, 25.0), "more than a turn"),
])
def test_a_malformed_scan_is_named(scan, why):
    assert why in scan_problem(scan)
    with pytest.raises(ValueError, match=why):
        ScanPointCloud(180, 25.0, 0.3).ranges(scan, (0.0, 0.0, 0.0), np.zeros((0, 2)))


def test_the_robot_side_scan_point_cloud_equals_the_simulators_lidar_source():
    """On drifted scenes: the scan the bridge publishes, turned into the point cloud on
    the robot, is the simulator's 'lidar' source ray for ray (the robot removes returns
    near a detection; the simulator those whose ray hit a detected person first)."""
    from heightnav.deploy.harness import BRIDGE_SENSORS, sim_scan
    from heightnav.sim.env import BatchedNavEnv

    env = BatchedNavEnv("train", 1, overrides={**BRIDGE_SENSORS, "drift.moved_fraction": 0.3,
                                                "sensors.point_cloud_source": "lidar"})
    obs, _ = env.reset(seeds=[5])
    s, h = env.state, env.max_humans
    cloud = ScanPointCloud(180, 25.0, env.cfg.humans.radius)
    rng = np.random.default_rng(0)
    removed = 0
    for _ in range(40):
        pose = (s.pos[0, h, 0], s.pos[0, h, 1], s.theta[0])
        robot_side = cloud.ranges(sim_scan(env, obs), pose, s.pos[0, :h][env.detected[0]])
        np.testing.assert_allclose(robot_side, obs["point_cloud"][0], atol=1e-4)
        removed += int(((obs["lidar"][0] < 25.0) & (robot_side == 25.0)).sum())
        obs, *_ = env.step(rng.integers(0, 9, 1))
    assert removed > 0  # people were in the scan and came out
