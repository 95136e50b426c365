"""The simulator side of deployment: what tests and the ROS bridge need to drive the
robot-side :class:`~heightnav.deploy.controller.Controller` in heightnav's simulator
(the static map of an episode, a command back to the action that produced it, one
seeded episode run in process). Never imported by the robot side.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..sim.actions import nearest_action
from .controller import Controller
from .scan_filter import Scan


def world_of(env: Any, b: int = 0) -> dict[str, Any]:
    """The robot's static map of env b as JSON-able data (rectangles + arena), for the
    node."""
    s = env.state
    return {"rects": s.map_rects[b, :s.n_map_rects[b]].tolist(),
            "arena_half": env.world.arena_half}


def cmd_to_action(v_cmd: float, w_cmd: float, v: float, w: float, robot: Any) -> int:
    """The action whose result (the simulator's clipped accumulation from (v, w)) is
    closest to the commanded (v_cmd, w_cmd), for ``robot`` (a world's ``RobotLimits``):
    exact for commands the policy produced."""
    return nearest_action(v_cmd, w_cmd, v, w, robot)


BRIDGE_SENSORS = {"sensors.lidar_with_humans": True}
"""What the simulator side adds to a scenario: its LiDAR scan (the true world with the
people in it), published as ``scan``; the episode is unchanged by it."""


def sim_scan(env: Any, obs: dict[str, np.ndarray]) -> Scan:
    """Env 0's LiDAR scan as a ``sensor_msgs/LaserScan`` carries it (float32 geometry and
    ranges; beam k at heading + k 2 pi / R, taken at the robot's centre)."""
    s = env.cfg.sensors
    f32 = np.float32
    return Scan(np.asarray(obs["lidar"][0], f32), 0.0, float(f32(2 * math.pi / s.num_rays)),
                0.0, float(f32(s.ray_range)))


def run_in_process(policy: str, scenario: Any, seed: int,
                   point_cloud: str | None = None) -> dict[str, Any]:
    """One seeded episode driven by a :class:`Controller` exactly as the ROS node drives
    the bridge (detected people only, finite-difference velocities; with a
    ``point_cloud`` other than the map's, the bridge's scan), without ROS."""
    from ..sim.env import BatchedNavEnv

    env = BatchedNavEnv(scenario, 1, overrides=BRIDGE_SENSORS, autoreset=False)
    obs, _ = env.reset(seeds=[seed])
    world = world_of(env)
    ctrl = Controller(policy, np.array(world["rects"]), world["arena_half"],
                      point_cloud=point_cloud)
    s, h, cfg = env.state, env.max_humans, env.cfg
    t = 0.0
    while True:
        pose = (float(s.pos[0, h, 0]), float(s.pos[0, h, 1]), float(s.theta[0]))
        goal = (float(s.goal[0, h, 0]), float(s.goal[0, h, 1]))
        people = s.pos[0, :h][env.detected[0]]
        sec = int(t)  # the stamp as a ROS message carries it (ns resolution)
        v, w = ctrl.step(pose, goal, people, sec + round((t - sec) * 1e9) * 1e-9,
                         sim_scan(env, obs))
        obs, _, term, trunc, info = env.step(np.array([cmd_to_action(v, w, s.v[0], s.w[0],
                                                                     env.world.robot)]))
        t += cfg.world.time_step
        if term[0] or trunc[0]:
            return info["episodes"][0]
