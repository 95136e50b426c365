"""The ROS 2 policy node that drives a robot (the simulator bridge of the tests is
:mod:`heightnav.deploy.sim_bridge`).

Policy node (``heightnav ros run --policy CKPT --map map.yaml``) subscribes to
``odom`` (nav_msgs/Odometry, pose in the map frame), ``people`` (geometry_msgs/PoseArray,
detections in the map frame) and ``goal`` (geometry_msgs/PoseStamped), and publishes
geometry_msgs/Twist on ``cmd_vel``. Each new detections message triggers one policy step
(detectors publish at the control rate, 10 Hz); a message stamped no later than the one
last acted on is not acted on again. The chosen acceleration action is
integrated exactly as in the simulator (v += dv, w += dw, clipped); ``cmd_vel`` carries
what the policy's robot model executes of it (TurtleBot wheel limits), and
``cmd_vel_commanded`` the integrator's (v, w).

Safety: the node publishes zero velocity, and logs why (rate-limited), whenever it cannot
act on fresh, consistent input: odometry or detections that stopped arriving, or whose
stamps are older than ``stale_timeout`` against the node clock (or that far in its
future), detections no pose matches within ``stale_timeout``, or no control step for that
long for any reason (a steady-clock watchdog). Goal reached -> stop; no goal -> stand
still. Malformed messages (NaN/inf, a non-unit quaternion, a wrong frame) are rejected
with a log line. Parameters are checked at start, and a policy file the node cannot run
is refused at start, naming what is missing. Topic names, frame, limits and timeouts are
parameters.

Point cloud (``--point-cloud``, parameter ``point_cloud``): ``map`` casts the policy's rays
on the map at the pose (the paper); ``scan`` uses the live ``scan`` (sensor_msgs/LaserScan,
taken at the base, ``laser_x/y/yaw`` its offset) with the returns on the detected people
removed (``deploy.scan_filter.ScanPointCloud``); ``fused`` the two by the simulator's rule.
Default: what the policy was trained with. With a scan, a stale, missing or malformed scan
stops the robot like the other inputs, and detections wait for the scan of their time.

"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

try:  # the [ros] extra
    import rclpy
    from geometry_msgs.msg import PoseArray, PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("heightnav's ROS 2 nodes need the [ros] extra: "
                      "pip install 'heightnav[ros]'") from err

from .controller import POINT_CLOUDS, Controller
from .scan_filter import Scan, scan_problem


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def set_yaw(q, yaw: float) -> None:
    q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class PolicyNode(Node):
    def __init__(self, policy: str, map_yaml: str | None = None, rects: np.ndarray | None = None,
                 arena_half: float | None = None, name: str = "heightnav_policy",
                 point_cloud: str | None = None) -> None:
        super().__init__(name)
        self.frame = str(self._param("frame_id", "map", str))
        self.stale_s = self._param("stale_timeout", 0.5, float, lambda v: 0 < v < 3600,
                                   "must be a number of seconds in (0, 3600)")
        self.watchdog_hz = self._param("watchdog_rate", 10.0, float, lambda v: 0 < v <= 1000,
                                       "must be a rate in Hz in (0, 1000]")
        # detections newer than the pose by more than this wait for the next pose
        self.sync_tolerance = self._param("sync_tolerance", 0.02, float, lambda v: 0 <= v < 10,
                                          "must be seconds in [0, 10)")
        topics = {k: str(self._param(f"{k}_topic", k, str)) for k in
                  ("odom", "people", "goal", "cmd_vel", "scan")}
        source = str(self._param("point_cloud", point_cloud or "", str,
                                 lambda v: v in ("", *POINT_CLOUDS),
                                 f"must be one of {', '.join(POINT_CLOUDS)}"))
        laser = tuple(self._param(f"laser_{k}", 0.0, float) for k in ("x", "y", "yaw"))
        topics["commanded"] = str(self._param("commanded_topic", "cmd_vel_commanded", str))
        min_cells = int(self._param("map_min_blob_cells", 3, int, lambda v: v >= 0,
                                    "must be >= 0"))
        if rects is None:
            from ..maps.io import clean_occupancy, load_map, occupancy_to_rects, resolve_map_file

            if map_yaml is None:
                raise ValueError("the policy node needs a map (--map) or a world (--world)")
            grid = load_map(resolve_map_file(map_yaml))  # a path, or a shipped map's name
            occupied = clean_occupancy(grid.occupied, min_cells) if min_cells else grid.occupied
            rects = occupancy_to_rects(grid, occupied)
        # refuses at start a policy file it cannot run (missing inputs, corrupt file)
        self.ctrl = Controller(policy, rects, arena_half, point_cloud=source or None,
                               laser_offset=laser)
        self.uses_scan = self.ctrl.point_cloud != "map"
        self.scan: Scan | None = None
        self.scan_arrival: float | None = None  # monotonic
        self.scan_stamp = -math.inf
        self.goal_radius = self._param("goal_radius", float(self.ctrl.goal_radius), float,
                                       lambda v: 0 < v < 100, "must be metres in (0, 100)")
        self.odom: tuple[float, float, float, float] | None = None  # x, y, yaw, arrival
        self.people_stamp: float | None = None  # arrival (monotonic)
        self.people_header_stamp = -math.inf  # the detections' own stamp (ROS time)
        # the stamp of the detections the policy last acted on: one action per instant (a
        # repeated message, e.g. a simulator re-offering its first state, must not step
        # the policy's memory and the action integrator twice)
        self.acted_stamp = -math.inf
        self.goal: tuple[float, float] | None = None
        self.reached = False
        self.latencies: list[float] = []
        self.odom_stamp = -math.inf
        self.pending: tuple[np.ndarray, float, float] | None = None
        self.last_command = -math.inf  # monotonic time of the last policy command
        self.cmd_pub = self.create_publisher(Twist, topics["cmd_vel"], 10)
        self.commanded_pub = self.create_publisher(Twist, topics["commanded"], 10)
        self.create_subscription(Odometry, topics["odom"], self.on_odom, 10)
        self.create_subscription(PoseArray, topics["people"], self.on_people, 10)
        self.create_subscription(PoseStamped, topics["goal"], self.on_goal, 10)
        if self.uses_scan:
            self.create_subscription(LaserScan, topics["scan"], self.on_scan, 10)
        # the watchdog runs on the steady clock: it keeps firing when a simulated clock
        # (use_sim_time) stops
        self.create_timer(1.0 / self.watchdog_hz, self.watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._last_warn = 0.0
        self.last_stop_reason: str | None = None

    def _param(self, name: str, default: Any, kind: type, ok=None, why: str = ""):
        """A parameter of any ROS type, converted to ``kind`` and checked at start."""
        value = self.declare_parameter(
            name, default, ParameterDescriptor(dynamic_typing=True)).value
        try:
            if kind is float and isinstance(value, bool):
                raise TypeError
            value = kind(value)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {name}={value!r}: expected {kind.__name__}") from None
        if kind is float and not math.isfinite(value):
            raise ValueError(f"parameter {name}={value!r}: must be finite")
        if ok is not None and not ok(value):
            raise ValueError(f"parameter {name}={value!r}: {why}")
        return value

    def _now(self) -> float:
        """The node clock (ROS time; simulated time with use_sim_time), in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ----------------------------------------------------------------------
    def _frame_ok(self, header, what: str) -> bool:
        if header.frame_id and header.frame_id != self.frame:
            self.get_logger().warning(f"{what}: frame {header.frame_id!r} != {self.frame!r}, "
                                      "rejected")
            return False
        return True

    def on_odom(self, msg: Odometry) -> None:
        pos = msg.pose.pose.position
        q = msg.pose.pose.orientation
        if not _finite(pos.x, pos.y, q.x, q.y, q.z, q.w):
            self.get_logger().warning("odometry with NaN/inf rejected")
            return
        norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if abs(norm - 1.0) > 0.01:
            self.get_logger().warning(f"odometry with a non-unit quaternion (norm {norm:.3g}) "
                                      "rejected")
            return
        if self._frame_ok(msg.header, "odometry"):
            self.odom = (pos.x, pos.y, yaw_of(q), time.monotonic())
            self.odom_stamp = _stamp(msg.header)
            self._act_if_ready()

    def on_scan(self, msg: LaserScan) -> None:
        """The latest scan (its own sensor frame: any frame id is taken)."""
        scan = Scan(np.asarray(msg.ranges, np.float32), msg.angle_min, msg.angle_increment,
                    msg.range_min, msg.range_max)
        why = scan_problem(scan)
        if why:
            self._warn(f"scan rejected: {why}")
            return
        self.scan, self.scan_arrival = scan, time.monotonic()
        self.scan_stamp = _stamp(msg.header)
        self._act_if_ready()

    def _inputs_lag(self, stamp: float) -> bool:
        """The pose (and the scan, if read) are older than detections stamped ``stamp``."""
        late = self.odom_stamp < stamp - self.sync_tolerance
        return late or (self.uses_scan and self.scan_stamp < stamp - self.sync_tolerance)

    def _act_if_ready(self) -> None:
        if self.pending is not None and not self._inputs_lag(self.pending[1]):
            self._act(*self.pending)

    def on_goal(self, msg: PoseStamped) -> None:
        g = msg.pose.position
        if not _finite(g.x, g.y):
            self.get_logger().warning("goal with NaN/inf rejected")
            return
        if self._frame_ok(msg.header, "goal") and self.goal != (g.x, g.y):
            self.goal, self.reached = (g.x, g.y), False
            self.ctrl.reset()

    def on_people(self, msg: PoseArray) -> None:
        if not self._frame_ok(msg.header, "detections"):
            return
        people = np.array([[q.position.x, q.position.y] for q in msg.poses]).reshape(-1, 2)
        if not np.all(np.isfinite(people)):
            # a detector that reports NaN is broken: dropping the bad rows would drive as
            # if those people were not there, so the whole message is refused and the
            # detections go stale (the watchdog stops the robot)
            self._warn(f"detections with NaN/inf ({int((~np.isfinite(people)).any(1).sum())}"
                       f" of {len(people)}) rejected")
            return
        self.people_stamp = time.monotonic()
        stamp = _stamp(msg.header)
        self.people_header_stamp = stamp
        if self.odom is not None and self._inputs_lag(stamp):
            # wait for the matching pose (and scan), at most stale_timeout (the watchdog)
            self.pending = (people, stamp, time.perf_counter())
            return
        self._act(people, stamp, time.perf_counter())

    def _act(self, people: np.ndarray, stamp: float, received: float) -> None:
        self.pending = None
        self.step(people, stamp)
        self.latencies.append(time.perf_counter() - received)

    # -- control -----------------------------------------------------------------------
    def _publish(self, v: float, w: float) -> None:
        """cmd_vel gets what the robot model executes of the command (the TurtleBot
        wheel limits of the policy's scenario); the commanded topic the command itself."""
        ev, ew = self.ctrl.executed(v, w)
        msg = Twist()
        msg.linear.x, msg.angular.z = float(ev), float(ew)
        self.cmd_pub.publish(msg)
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = float(v), float(w)
        self.commanded_pub.publish(cmd)

    def _warn(self, why: str) -> None:
        """A warning, at most one every 2 s (a flood of bad input logs once)."""
        now = time.monotonic()
        if now - self._last_warn > 2.0:
            self.get_logger().warning(why)
            self._last_warn = now

    def _stop(self, why: str | None) -> None:
        self.ctrl.integrator.stop()
        self._publish(0.0, 0.0)
        self.last_stop_reason = why
        if why:
            self._warn(why)

    def halt(self, why: str) -> None:
        """Zero velocity now, before the node goes away (a shutdown, a restart): the base
        must not keep executing the last command."""
        self.goal = None
        self.ctrl.integrator.stop()
        for _ in range(3):  # on a lossy link one of them arrives
            self._publish(0.0, 0.0)
        self.get_logger().info(f"{why}: zero velocity published")

    def _stale(self) -> str | None:
        """Why the inputs cannot be acted on now (None: fresh and consistent)."""
        now = time.monotonic()
        if self.odom is None or now - self.odom[3] > self.stale_s:
            return "odometry stale or missing: stopping"
        if self.people_stamp is None or now - self.people_stamp > self.stale_s:
            return "detections stale or missing: stopping"
        stamps = [("odometry", self.odom_stamp), ("detections", self.people_header_stamp)]
        if self.uses_scan:
            if self.scan_arrival is None or now - self.scan_arrival > self.stale_s:
                return "scan stale or missing: stopping"
            stamps.append(("scan", self.scan_stamp))
        clock = self._now()
        for what, stamp in stamps:
            if clock - stamp > self.stale_s:
                return (f"{what} stamped {clock - stamp:.3f} s before the node clock "
                        f"(> stale_timeout {self.stale_s} s): stopping")
            if stamp - clock > self.stale_s:
                return (f"{what} stamped {stamp - clock:.3f} s in the future of the node "
                        "clock: stopping")
        if self.pending is not None and time.perf_counter() - self.pending[2] > self.stale_s:
            return (f"no pose{' and scan' if self.uses_scan else ''} match the detections "
                    f"stamped {self.pending[1]:.3f} (latest pose {self.odom_stamp:.3f}"
                    + (f", scan {self.scan_stamp:.3f}" if self.uses_scan else "")
                    + f") within {self.stale_s} s: stopping")
        return None

    def step(self, people: np.ndarray, stamp: float) -> None:
        if self.goal is None:
            return self._stop(None)  # no goal: stand still
        why = self._stale()
        if why:
            return self._stop(why)
        x, y, yaw, _ = self.odom
        if math.hypot(self.goal[0] - x, self.goal[1] - y) <= self.goal_radius:
            if not self.reached:
                self.get_logger().info("goal reached")
            self.reached = True
            return self._stop(None)
        if stamp <= self.acted_stamp:
            return  # these detections were acted on already
        self._publish(*self.ctrl.step((x, y, yaw), self.goal, people, stamp, self.scan))
        self.acted_stamp = stamp
        self.last_command = time.monotonic()
        self.last_stop_reason = None

    def watchdog(self) -> None:
        if self.goal is None or self.reached:
            return self._publish(0.0, 0.0)
        why = self._stale()
        if why is None and time.monotonic() - self.last_command > self.stale_s:
            why = f"no control step for over {self.stale_s} s: stopping"
        if why:
            self._stop(why)


def spin_until(node: Node, done, timeout_s: float) -> bool:
    """Spin until ``done()`` or the timeout. A shutdown of the context (SIGTERM, Ctrl-C)
    raises ``ExternalShutdownException`` however it falls between two spins: rclpy
    reports one that lands between them as a failed timer creation instead."""
    from rclpy.executors import ExternalShutdownException

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not rclpy.ok(context=node.context):
            raise ExternalShutdownException()
        try:
            rclpy.spin_once(node, timeout_sec=0.05)
        except ExternalShutdownException:
            raise
        except Exception:
            if not rclpy.ok(context=node.context):
                raise ExternalShutdownException() from None
            raise
        if done():
            return True
    return False
