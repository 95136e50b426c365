"""ROS 2 nodes: the policy node that drives a robot, and a simulator bridge for tests.

Policy node (``heightnav ros run --policy CKPT --map map.yaml``) subscribes to
``odom`` (nav_msgs/Odometry, pose in the map frame), ``people`` (geometry_msgs/PoseArray,
detections in the map frame) and ``goal`` (geometry_msgs/PoseStamped), and publishes
geometry_msgs/Twist on ``cmd_vel``. Each new detections message triggers one policy step
(detectors publish at the control rate, 10 Hz); a watchdog timer enforces the safety
rules: stale odometry or detections -> zero velocity and a warning; goal reached -> stop;
no goal -> stand still. Malformed messages (NaN, wrong frame) are rejected with a log
line. The chosen acceleration action is integrated exactly as in the simulator
(v += dv, w += dw, clipped). Topic names, frame, limits and timeouts are parameters.

Bridge (``heightnav ros bridge --scenario S --seed N``) runs heightnav's simulator for
one episode and publishes its state as those topics; it applies each cmd_vel as the
action that produces it and steps (lock-step, so a run is reproducible), then writes the
episode record.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

try:  # the [ros] extra
    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Pose, PoseArray, PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("heightnav's ROS 2 nodes need the [ros] extra: "
                      "pip install 'heightnav[ros]'") from err

from .controller import Controller, cmd_to_action, world_of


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
                 arena_half: float | None = None, name: str = "heightnav_policy") -> None:
        super().__init__(name)
        p = self.declare_parameter
        self.frame = p("frame_id", "map").value
        self.stale_s = float(p("stale_timeout", 0.5).value)
        self.watchdog_hz = float(p("watchdog_rate", 10.0).value)
        topics = {k: p(f"{k}_topic", k).value for k in ("odom", "people", "goal", "cmd_vel")}
        if rects is None:
            from ..sim.maps import clean_occupancy, load_map, occupancy_to_rects, resolve_map_file

            if map_yaml is None:
                raise ValueError("the policy node needs a map (--map) or a world (--world)")
            grid = load_map(resolve_map_file(map_yaml))  # a path, or a shipped map's name
            min_cells = int(p("map_min_blob_cells", 3).value)  # specks dropped (0: none)
            occupied = clean_occupancy(grid.occupied, min_cells) if min_cells else grid.occupied
            rects = occupancy_to_rects(grid, occupied)
        self.ctrl = Controller(policy, rects, arena_half)
        self.goal_radius = float(p("goal_radius", self.ctrl.goal_radius).value)
        self.odom: tuple[float, float, float, float] | None = None  # x, y, yaw, stamp
        self.people_stamp: float | None = None
        self.goal: tuple[float, float] | None = None
        self.reached = False
        self.latencies: list[float] = []
        self.odom_stamp = -math.inf
        self.pending: tuple[np.ndarray, float, float] | None = None
        # detections newer than the pose by more than this wait for the next pose
        self.sync_tolerance = float(p("sync_tolerance", 0.02).value)
        self.cmd_pub = self.create_publisher(Twist, topics["cmd_vel"], 10)
        self.create_subscription(Odometry, topics["odom"], self.on_odom, 10)
        self.create_subscription(PoseArray, topics["people"], self.on_people, 10)
        self.create_subscription(PoseStamped, topics["goal"], self.on_goal, 10)
        self.create_timer(1.0 / self.watchdog_hz, self.watchdog)
        self._last_warn = 0.0

    # -- inputs ----------------------------------------------------------------------
    def _frame_ok(self, header, what: str) -> bool:
        if header.frame_id and header.frame_id != self.frame:
            self.get_logger().warning(f"{what}: frame {header.frame_id!r} != {self.frame!r}, "
                                      "rejected")
            return False
        return True

    def on_odom(self, msg: Odometry) -> None:
        pos = msg.pose.pose.position
        yaw = yaw_of(msg.pose.pose.orientation)
        if not _finite(pos.x, pos.y, yaw):
            self.get_logger().warning("odometry with NaN/inf rejected")
            return
        if self._frame_ok(msg.header, "odometry"):
            self.odom = (pos.x, pos.y, yaw, time.monotonic())
            self.odom_stamp = _stamp(msg.header)
            if self.pending is not None and self.odom_stamp >= self.pending[1]:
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
            self.get_logger().warning("detections with NaN/inf dropped")
            people = people[np.all(np.isfinite(people), axis=1)]
        self.people_stamp = time.monotonic()
        stamp = _stamp(msg.header)
        if self.odom is not None and self.odom_stamp < stamp - self.sync_tolerance:
            self.pending = (people, stamp, time.perf_counter())  # wait for the matching pose
            return
        self._act(people, stamp, time.perf_counter())

    def _act(self, people: np.ndarray, stamp: float, received: float) -> None:
        self.pending = None
        self.step(people, stamp)
        self.latencies.append(time.perf_counter() - received)

    # -- control -----------------------------------------------------------------------
    def _publish(self, v: float, w: float) -> None:
        msg = Twist()
        msg.linear.x, msg.angular.z = float(v), float(w)
        self.cmd_pub.publish(msg)

    def _stop(self, why: str | None) -> None:
        self.ctrl.integrator.stop()
        self._publish(0.0, 0.0)
        now = time.monotonic()
        if why and now - self._last_warn > 2.0:
            self.get_logger().warning(why)
            self._last_warn = now

    def _stale(self) -> str | None:
        now = time.monotonic()
        if self.odom is None or now - self.odom[3] > self.stale_s:
            return "odometry stale or missing: stopping"
        if self.people_stamp is None or now - self.people_stamp > self.stale_s:
            return "detections stale or missing: stopping"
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
        self._publish(*self.ctrl.step((x, y, yaw), self.goal, people, stamp))

    def watchdog(self) -> None:
        if self.goal is None or self.reached:
            return self._publish(0.0, 0.0)
        why = self._stale()
        if why:
            self._stop(why)


class SimBridge(Node):
    """One simulator episode exposed as ROS topics, stepped by cmd_vel (lock-step)."""

    def __init__(self, scenario: Any, seed: int, result_path: str | None = None,
                 world_path: str | None = None, name: str = "heightnav_sim_bridge") -> None:
        super().__init__(name)
        from ..sim.env import BatchedNavEnv

        self.frame = self.declare_parameter("frame_id", "map").value
        self.env = BatchedNavEnv(scenario, 1, autoreset=False)
        self.env.reset(seeds=[seed])
        if world_path:  # the static map, for the policy node
            Path(world_path).write_text(json.dumps(world_of(self.env)))
        self.result_path = result_path
        self.record: dict[str, Any] | None = None
        self.started = False
        self.odom_pub = self.create_publisher(Odometry, "odom", 10)
        self.people_pub = self.create_publisher(PoseArray, "people", 10)
        self.goal_pub = self.create_publisher(PoseStamped, "goal", 10)
        self.create_subscription(Twist, "cmd_vel", self.on_cmd, 10)
        self.sim_time = 0.0
        self.create_timer(0.5, self.republish_goal)
        self.publish_state()

    def republish_goal(self) -> None:
        # until the policy answers, keep offering the goal and the state (discovery)
        if self.record is None and self.env.state.step[0] == 0:
            self.publish_state()

    def publish_state(self) -> None:
        s, h = self.env.state, self.env.max_humans
        sec = int(self.sim_time)
        stamp = Time(sec=sec, nanosec=int(round((self.sim_time - sec) * 1e9)))
        goal = PoseStamped()
        goal.header.frame_id, goal.header.stamp = self.frame, stamp
        goal.pose.position.x, goal.pose.position.y = map(float, s.goal[0, h])
        self.goal_pub.publish(goal)
        odom = Odometry()
        odom.header.frame_id, odom.header.stamp = self.frame, stamp
        odom.pose.pose.position.x, odom.pose.pose.position.y = map(float, s.pos[0, h])
        set_yaw(odom.pose.pose.orientation, float(s.theta[0]))
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = float(s.v[0]), float(s.w[0])
        self.odom_pub.publish(odom)
        people = PoseArray()
        people.header.frame_id, people.header.stamp = self.frame, stamp
        for i in np.flatnonzero(self.env.detected[0]):
            pose = Pose()
            pose.position.x, pose.position.y = map(float, s.pos[0, i])
            people.poses.append(pose)
        self.people_pub.publish(people)

    def on_cmd(self, msg: Twist) -> None:
        if self.record is not None:
            return
        s, cfg = self.env.state, self.env.cfg
        if msg.linear.x == 0.0 and msg.angular.z == 0.0 and self.env.state.step[0] == 0 \
                and s.v[0] == 0.0 and s.w[0] == 0.0 and not self.started:
            return  # the watchdog's stand-still before the policy's first command
        self.started = True
        action = cmd_to_action(msg.linear.x, msg.angular.z, s.v[0], s.w[0], cfg)
        _, _, term, trunc, info = self.env.step(np.array([action]))
        self.sim_time += cfg.world.time_step
        if term[0] or trunc[0]:
            self.record = info["episodes"][0]
            if self.result_path:
                Path(self.result_path).write_text(json.dumps(self.record, default=float))
            return
        self.publish_state()


def spin_until(node: Node, done, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if done():
            return True
    return False
