"""The simulator as ROS topics, for closed-loop tests of the policy node.

``heightnav ros bridge --scenario S --seed N`` runs heightnav's simulator for one
episode and publishes its state as the topics the policy node reads (``odom``, ``people``,
``goal``, and the LiDAR's ``scan``: the true world with the people in it) and its time on
``/clock``; it applies each command as the action that produces
it and steps (lock-step, so a run is reproducible), then writes the episode record.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .harness import BRIDGE_SENSORS, cmd_to_action, sim_scan, world_of
from .ros_node import set_yaw

try:  # the [ros] extra (ros_node has already said so when it is missing)
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Pose, PoseArray, PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock as ClockMsg
    from sensor_msgs.msg import LaserScan
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("heightnav's ROS 2 bridge needs the [ros] extra: "
                      "pip install 'heightnav[ros]'") from err


class SimBridge(Node):
    """One simulator episode exposed as ROS topics, stepped by the node's commands
    (lock-step). It publishes the simulated time on /clock: run the policy node with
    ``use_sim_time:=true`` so that its stamp checks use that clock."""

    def __init__(self, scenario: Any, seed: int, result_path: str | None = None,
                 world_path: str | None = None, name: str = "heightnav_sim_bridge") -> None:
        super().__init__(name)
        from ..sim.env import BatchedNavEnv

        self.frame = self.declare_parameter("frame_id", "map").value
        self.env = BatchedNavEnv(scenario, 1, overrides=BRIDGE_SENSORS, autoreset=False)
        self.obs, _ = self.env.reset(seeds=[seed])
        if world_path:  # the static map, for the policy node
            Path(world_path).write_text(json.dumps(world_of(self.env)))
        self.result_path = result_path
        self.record: dict[str, Any] | None = None
        self.started = False
        self.odom_pub = self.create_publisher(Odometry, "odom", 10)
        self.people_pub = self.create_publisher(PoseArray, "people", 10)
        self.goal_pub = self.create_publisher(PoseStamped, "goal", 10)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.scan_pub = self.create_publisher(LaserScan, "scan", 10)
        # the simulator takes actions: it reads the node's command (the integrator's
        # v, w), not cmd_vel, which is the command after the wheel model
        self.create_subscription(Twist, "cmd_vel_commanded", self.on_cmd, 10)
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
        clock = ClockMsg()
        clock.clock = stamp
        self.clock_pub.publish(clock)
        goal = PoseStamped()
        goal.header.frame_id, goal.header.stamp = self.frame, stamp
        goal.pose.position.x, goal.pose.position.y = map(float, s.goal[0, h])
        self.goal_pub.publish(goal)
        odom = Odometry()
        odom.header.frame_id, odom.header.stamp = self.frame, stamp
        odom.pose.pose.position.x, odom.pose.pose.position.y = map(float, s.pos[0, h])
        set_yaw(odom.pose.pose.orientation, float(s.theta[0]))
        # measured velocity: what the robot model executed over the last step
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = map(float, s.exec_vw[0])
        self.odom_pub.publish(odom)
        people = PoseArray()
        people.header.frame_id, people.header.stamp = self.frame, stamp
        for i in np.flatnonzero(self.env.detected[0]):
            pose = Pose()
            pose.position.x, pose.position.y = map(float, s.pos[0, i])
            people.poses.append(pose)
        scan = sim_scan(self.env, self.obs)
        msg = LaserScan()
        msg.header.frame_id, msg.header.stamp = "base_scan", stamp
        msg.angle_min, msg.angle_increment = scan.angle_min, scan.angle_increment
        msg.angle_max = scan.angle_min + scan.angle_increment * (len(scan.ranges) - 1)
        msg.range_min, msg.range_max = scan.range_min, scan.range_max
        msg.ranges = scan.ranges.tolist()
        # before the detections: the node steps on each detections message, with the
        # scan it has by then
        self.scan_pub.publish(msg)
        self.people_pub.publish(people)

    def on_cmd(self, msg: Twist) -> None:
        if self.record is not None:
            return
        s = self.env.state
        if msg.linear.x == 0.0 and msg.angular.z == 0.0 and self.env.state.step[0] == 0 \
                and s.v[0] == 0.0 and s.w[0] == 0.0 and not self.started:
            return  # the watchdog's stand-still before the policy's first command
        self.started = True
        action = cmd_to_action(msg.linear.x, msg.angular.z, s.v[0], s.w[0], self.env.world.robot)
        self.obs, _, term, trunc, info = self.env.step(np.array([action]))
        self.sim_time += self.env.cfg.world.time_step
        if term[0] or trunc[0]:
            self.record = info["episodes"][0]
            if self.result_path:
                Path(self.result_path).write_text(json.dumps(self.record, default=float))
            return
        self.publish_state()
