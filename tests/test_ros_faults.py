"""The ROS policy node under faulty input, as a real process: whenever it cannot act on
fresh, consistent input it publishes zero velocity within the watchdog period, and it
refuses at start what it cannot run. Needs the [ros] extra; skipped without it."""

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import Pose, PoseArray, PoseStamped, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402

from heightnav.core.checkpoint import shipped_checkpoint  # noqa: E402
from heightnav.deploy.ros_node import set_yaw  # noqa: E402

CKPT = shipped_checkpoint("height")
pytestmark = pytest.mark.skipif(CKPT is None, reason="no shipped HEIGHT checkpoint")
STALE = 0.3  # the node's stale_timeout in these tests (s)
CLI = [sys.executable, "-m", "heightnav.cli", "ros", "run"]


def _stamp(header, t):
    header.frame_id = "map"
    header.stamp.sec, header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9)) % 10**9


def _start_node(tmp_path, domain, *ros_args, policy=None, cli_args=()):
    world = tmp_path / "world.json"
    world.write_text(json.dumps({"rects": [[3.0, 3.0, 0.5, 0.5, 0.0]], "arena_half": 6.0}))
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    return subprocess.Popen([*CLI, "--policy", str(policy or CKPT), "--world", str(world),
                             "--duration", "60", *cli_args, "--ros-args",
                             "-p", f"stale_timeout:={STALE}", *ros_args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


class Feeder:
    """A test-side node: publishes goal, odometry and detections at 10 Hz with a chosen
    fault, and records every cmd_vel with its arrival time."""

    def __init__(self, domain, sim_time=None, scan=False):
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        rclpy.init()
        self.node = rclpy.create_node("heightnav_test_feeder")
        # with sim_time: a /clock frozen at that time, and every stamp at it
        self.sim_time = sim_time
        if sim_time is not None:
            from rosgraph_msgs.msg import Clock as ClockMsg

            self.clock = self.node.create_publisher(ClockMsg, "/clock", 10)
            self._clock_msg = ClockMsg()
            self._clock_msg.clock.sec = int(sim_time)
        self.odom = self.node.create_publisher(Odometry, "odom", 10)
        self.people = self.node.create_publisher(PoseArray, "people", 10)
        self.goal = self.node.create_publisher(PoseStamped, "goal", 10)
        self.scan = None
        if scan:  # a 360-beam LiDAR scan (the node's --point-cloud scan)
            from sensor_msgs.msg import LaserScan

            self.scan = self.node.create_publisher(LaserScan, "scan", 10)
            self._scan_type = LaserScan
        self.cmds = []
        self.node.create_subscription(Twist, "cmd_vel", lambda m: self.cmds.append(
            (time.monotonic(), m.linear.x, m.angular.z)), 10)

    def publish(self, fault=None):
        now = time.time() if self.sim_time is None else float(self.sim_time)
        if self.sim_time is not None:
            self.clock.publish(self._clock_msg)
        goal = PoseStamped()
        _stamp(goal.header, now)
        goal.pose.position.x, goal.pose.position.y = -4.0, -4.0
        self.goal.publish(goal)
        odom = Odometry()
        _stamp(odom.header, now - 1.0 if fault == "lagging_odometry" else
               now - 100.0 if fault == "old_stamps" else
               now + 100.0 if fault == "future_odometry" else now)
        odom.pose.pose.position.x, odom.pose.pose.position.y = 0.0, 0.0
        set_yaw(odom.pose.pose.orientation, 0.0)
        if fault == "zero_quaternion":
            q = odom.pose.pose.orientation
            q.x = q.y = q.z = q.w = 0.0
        elif fault == "inf_quaternion":
            odom.pose.pose.orientation.w = math.inf
        if fault == "odometry_wrong_frame":
            odom.header.frame_id = "odom"  # the node runs in "map"
        if fault not in ("odometry_stops", "flood_without_odometry"):
            self.odom.publish(odom)
        people = PoseArray()
        _stamp(people.header, now + 100.0 if fault == "future_detections" else
               now - 100.0 if fault == "old_stamps" else now)
        if fault == "detections_wrong_frame":
            people.header.frame_id = "base_link"
        p = Pose()
        p.position.x, p.position.y = 2.0, 0.5
        people.poses.append(p)
        if fault == "nan_detections":
            bad = Pose()
            bad.position.x, bad.position.y = math.nan, 1.0
            people.poses.append(bad)
        if self.scan is not None and fault != "scan_stops":
            scan = self._scan_type()
            _stamp(scan.header, now - 100.0 if fault == "old_scan" else now)
            scan.header.frame_id = "base_scan"
            scan.angle_min, scan.range_min, scan.range_max = 0.0, 0.0, 25.0
            scan.angle_increment = 0.0 if fault == "malformed_scan" else 2 * math.pi / 360
            scan.ranges = [4.0] * 360
            self.scan.publish(scan)
        # a flood: 50 detection messages per 0.1 s (bounded: the test runs 2 s)
        for _ in range(50 if fault == "flood_without_odometry" else 1):
            self.people.publish(people)

    def run(self, seconds, fault=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.publish(fault)
            tick = time.monotonic() + 0.1
            while time.monotonic() < tick:
                rclpy.spin_once(self.node, timeout_sec=0.01)

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown()


FAULTS = ["lagging_odometry", "future_detections", "future_odometry", "old_stamps",
          "zero_quaternion", "inf_quaternion", "odometry_stops", "nan_detections",
          "odometry_wrong_frame", "detections_wrong_frame", "flood_without_odometry"]


SCAN_FAULTS = ["scan_stops", "malformed_scan", "old_scan"]
"""Faults of the LiDAR scan when it is the point cloud (``--point-cloud scan``)."""


@pytest.mark.parametrize("fault", FAULTS + SCAN_FAULTS)
def test_node_publishes_zero_within_the_watchdog_period(tmp_path, fault):
    scan = fault in SCAN_FAULTS
    domain = (40 + 3 * SCAN_FAULTS.index(fault) + os.getpid() % 3 if scan
              else 60 + FAULTS.index(fault) + os.getpid() % 20)
    # odometry that stops arriving under a frozen simulated clock: its stamps stay
    # current on that clock, so only the arrival-time rule can notice
    sim = fault == "odometry_stops"
    node = _start_node(tmp_path, domain, *(["-p", "use_sim_time:=true"] if sim else []),
                       cli_args=["--point-cloud", "scan"] if scan else [])
    feeder = Feeder(domain, sim_time=1000.0 if sim else None, scan=scan)
    try:
        # wait until the node drives on good input (its first commands)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any(v or w for _, v, w in feeder.cmds):
            feeder.run(0.5)
        assert any(v or w for _, v, w in feeder.cmds), "the node never drove on good input"
        fault_start = time.monotonic()
        feeder.run(2.0, fault)
    finally:
        feeder.close()
        node.terminate()
        out, _ = node.communicate(timeout=30)
    after = [(t - fault_start, v, w) for t, v, w in feeder.cmds if t > fault_start]
    # zero within stale_timeout + one watchdog period (+ scheduling slack), and it stays zero
    settled = [c for c in after if c[0] > STALE + 0.1 + 0.3]
    assert settled, f"no command after the fault ({fault}): {out[-1500:]}"
    assert all(v == 0.0 and w == 0.0 for _, v, w in settled), (fault, settled[:5], out[-1500:])
    assert "stopping" in out or "rejected" in out, out[-1500:]  # it said why


def _fails_at_start(tmp_path, *ros_args, policy=None):
    node = _start_node(tmp_path, 59, *ros_args, policy=policy)
    out, _ = node.communicate(timeout=60)
    return node.returncode, out


def test_node_refuses_what_it_cannot_run(tmp_path):
    from heightnav.config import load_scenario
    from heightnav.core.checkpoint import save_checkpoint
    from heightnav.policies import make, sensor_overrides

    scenario = load_scenario("train", sensor_overrides("dsrnn"))
    net = make("dsrnn", scenario=scenario)
    dsrnn = save_checkpoint({"config": {"policy": "dsrnn", "policy_kwargs": {}},
                             "scenario": scenario.to_dict(), "model": net.state_dict()},
                            tmp_path / "dsrnn.pt")
    code, out = _fails_at_start(tmp_path, policy=dsrnn)
    assert code == 2 and "obstacle_vertices" in out and "Traceback" not in out, out
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(np.random.default_rng(0).bytes(2000))
    code, out = _fails_at_start(tmp_path, policy=bad)
    assert code == 2 and "not a valid ONNX file" in out and "Traceback" not in out, out
    code, out = _fails_at_start(tmp_path, "-p", "watchdog_rate:=0.0")
    assert code == 2 and "watchdog_rate" in out and "Traceback" not in out, out
    code, out = _fails_at_start(tmp_path, policy=tmp_path / "missing.onnx")
    assert code == 2 and "missing.onnx" in out and "Traceback" not in out, out
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(CKPT.read_bytes()[:5000])
    code, out = _fails_at_start(tmp_path, policy=truncated)
    assert code == 2 and "truncated.pt" in out and "Traceback" not in out, out


def test_a_stopped_node_leaves_zero_velocity_and_a_restart_drives_again(tmp_path):
    """SIGTERM while driving: the node's last cmd_vel is zero (the base must not keep
    the last command) and it says so; a node started again on the same inputs (a
    restart mid-episode) drives again from fresh input."""
    import signal

    domain = 57
    feeder = Feeder(domain)
    node = _start_node(tmp_path, domain)
    try:
        for attempt in range(2):
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not any(v or w for _, v, w in feeder.cmds):
                feeder.run(0.5)
            assert any(v or w for _, v, w in feeder.cmds), f"no driving (run {attempt})"
            node.send_signal(signal.SIGTERM)
            out, _ = node.communicate(timeout=30)
            feeder.run(0.5)  # collect what it published last
            assert node.returncode == 0 and "Traceback" not in out, out[-1500:]
            assert "zero velocity published" in out, out[-1500:]
            _, v, w = feeder.cmds[-1]
            assert v == 0.0 and w == 0.0, feeder.cmds[-5:]
            if attempt == 0:
                feeder.cmds.clear()
                node = _start_node(tmp_path, domain)
    finally:
        feeder.close()
        if node.poll() is None:
            node.kill()
            node.communicate()


def test_integer_parameters_are_accepted(tmp_path):
    domain = 58
    node = _start_node(tmp_path, domain, "-p", "watchdog_rate:=20")  # an int, not 20.0
    feeder = Feeder(domain)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not feeder.cmds:
            feeder.run(0.5)
        feeder.run(1.0)
    finally:
        feeder.close()
        node.terminate()
        out, _ = node.communicate(timeout=30)
    assert "Traceback" not in out and feeder.cmds, out[-1500:]
