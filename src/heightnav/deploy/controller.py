"""The robot-side control step, free of ROS: pose + detections + goal -> (v, w).

:class:`Controller` is what the ROS 2 policy node runs on each detections message; the
same object drives :func:`heightnav.deploy.harness.run_in_process`, the reference a
closed-loop ROS run is compared with. Nothing here imports the simulator's env: this
module is the robot side (the harness is the simulator side).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..sim.actions import N_ACTIONS, apply_action
from ..sim.dynamics import wheel_limited
from ..sim.sensors import fuse_point_clouds
from ..sim.world import RobotLimits, build_world
from .observer import DeployObserver
from .scan_filter import Scan, ScanPointCloud

POINT_CLOUDS = ("map", "scan", "fused")
"""Where the robot's point cloud comes from: rays cast on the map at the pose (the
paper), the live LiDAR scan with the detected people removed, or the two fused by the
simulator's 'fused' rule (``sim.sensors.fused_range``)."""


class ActionIntegrator:
    """The simulator's action semantics on the robot: v, w accumulate dv, dw, clipped."""

    def __init__(self, robot: RobotLimits) -> None:
        r = robot
        self.dv, self.dw, self.v_max, self.w_max = (r.delta_speed, r.delta_rotation,
                                                    r.max_speed, r.max_rotation)
        self.forward_only = not r.reverse
        self.v = self.w = 0.0

    def apply(self, action: int) -> tuple[float, float]:
        if not 0 <= int(action) < N_ACTIONS:
            raise ValueError(f"action {action}: must be in [0, {N_ACTIONS})")
        self.v, self.w = apply_action(self.v, self.w, int(action), self.dv, self.dw,
                                      self.v_max, self.w_max, self.forward_only)
        return self.v, self.w

    def stop(self) -> None:
        self.v = self.w = 0.0


# .ts / .torchscript reach GraphPolicy only to be refused with what to export instead
GRAPH_SUFFIXES = (".onnx", ".pt2", ".ts", ".torchscript")


class Runtime(NamedTuple):
    """A policy file's policy on the robot: batch 1, greedy."""

    policy: Any
    """The :class:`~heightnav.policies.protocol.Policy` (NumPy runtime, exported graph or
    torch network)."""
    scenario: Any
    subgoal_lookahead: float
    """> 0: the policy steers by an A* sub-goal this far ahead (see HeightNet)."""

    @property
    def obs_keys(self) -> tuple[str, ...]:
        return tuple(self.policy.obs_keys)

    @property
    def initial_state(self) -> Any:
        return self.policy.initial_state(1)

    def act(self, obs: dict, state: Any, episode_start: bool) -> tuple[int, Any]:
        """(greedy action, new state) for one observation."""
        actions, state = self.policy.act(obs, state, np.array([episode_start]))
        return int(np.asarray(actions).reshape(-1)[0]), state


def load_runtime(policy: str) -> Runtime:
    """The run-time form of a policy: an exported graph (.onnx via onnxruntime, .pt2
    torch.export), a model file or shipped model name (the NumPy runtime: no torch), or a
    training checkpoint (the NumPy runtime for HEIGHT networks, torch for the others)."""
    import heightnav.modelfile as modelfile

    from ..policies.protocol import as_policy

    if str(policy).endswith(GRAPH_SUFFIXES):
        from .graph import GraphPolicy

        graph = GraphPolicy(policy)  # meets the Policy protocol itself
        return Runtime(graph, graph.scenario, float(graph.subgoal_lookahead))
    if modelfile.shipped_model(str(policy)) or modelfile.is_model_file(policy):
        from ..policies.numpy_nets import load_numpy_network

        runtime, scenario = load_numpy_network(str(policy))
        return Runtime(as_policy(runtime), scenario,
                       float(getattr(runtime, "subgoal_lookahead", 0.0)))
    from ..extras import require_torch

    require_torch(f"policy {str(policy)!r} (a training checkpoint)")
    from ..policies.height import HeightNet
    from ..policies.spec import load_policy

    net, scenario = load_policy(policy)
    lookahead = float(getattr(net, "subgoal_lookahead", 0.0))
    if isinstance(net, HeightNet):  # batch 1: the NumPy runtime is 4x faster than torch
        from ..policies.numpy_height import NumpyHeightPolicy

        return Runtime(as_policy(NumpyHeightPolicy.from_network(net)), scenario, lookahead)
    return Runtime(as_policy(net), scenario, lookahead)


class SubgoalProvider:
    """A* on the map (humans ignored) once per goal, then the pure-pursuit point
    ``lookahead`` ahead of the robot along that path: the ``subgoal`` input, computed as
    :class:`~heightnav.policies.astar.AStarPurePursuit` computes it in the simulator.

    The grid covers the square ``+-arena_half`` when given (the simulator's frame), else
    the square around the map's rectangles (a real map's frame), 1 m beyond them."""

    def __init__(self, rects: np.ndarray, robot_radius: float, lookahead: float,
                 arena_half: float | None = None, resolution: float = 0.1) -> None:
        from ..policies.astar import GridPlanner

        rects = np.asarray(rects, np.float64).reshape(-1, 5).copy()
        if arena_half is not None:
            self.centre = np.zeros(2)
            half = float(arena_half)
        elif len(rects):
            ext = np.abs(rects[:, 2:4]).max(axis=1)[:, None] * np.sqrt(2)
            lo = (rects[:, :2] - ext).min(axis=0)
            hi = (rects[:, :2] + ext).max(axis=0)
            self.centre = (lo + hi) / 2
            half = float((hi - lo).max() / 2 + 1.0)
        else:
            self.centre, half = np.zeros(2), 50.0
        rects[:, :2] -= self.centre
        self.rects = rects
        self.lookahead = float(lookahead)
        self.grid = GridPlanner(half, robot_radius, resolution)
        self._cost = self.grid.cell_cost(rects, len(rects))
        self._key: tuple | None = None
        self._path = np.zeros((0, 2))

    def reset(self) -> None:
        self._key = None

    def subgoal(self, position: tuple[float, float], goal: tuple[float, float]) -> np.ndarray:
        from ..policies.astar import pure_pursuit_subgoal

        p = np.asarray(position, np.float64) - self.centre
        g = np.asarray(goal, np.float64) - self.centre
        key = (float(g[0]), float(g[1]))
        if self._key != key:  # a new goal: plan from here
            res = self.grid.plan(self.rects, len(self.rects), tuple(p), tuple(g), self._cost)
            self._path = res.points if res.found else np.stack([p, g])
            self._key = key
        return pure_pursuit_subgoal(self._path, p, self.lookahead) + self.centre


# what the robot side can build from a pose, the detections, the goal and the map
DEPLOY_INPUTS = ("robot", "point_cloud", "humans", "human_mask", "subgoal")


class Controller:
    def __init__(self, policy: str, rects: np.ndarray, arena_half: float | None = None,
                 velocities: str = "finite_difference", point_cloud: str | None = None,
                 laser_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """``point_cloud``: one of :data:`POINT_CLOUDS`; None: what the policy was trained
        with (its ``sensors.point_cloud_source``: map, lidar -> scan, fused)."""
        if point_cloud is not None and point_cloud not in POINT_CLOUDS:
            raise ValueError(f"point_cloud={point_cloud!r}: one of {', '.join(POINT_CLOUDS)}")
        runtime = load_runtime(policy)
        missing = [k for k in runtime.obs_keys if k not in DEPLOY_INPUTS]
        if missing:
            raise ValueError(f"{policy}: the policy reads {', '.join(missing)}, which the "
                             f"deploy controller cannot build (it builds "
                             f"{', '.join(DEPLOY_INPUTS)}): deploy a HEIGHT-family or HomoGAT "
                             "policy")
        self.act, self.state0 = runtime.act, runtime.initial_state
        self.world = build_world(runtime.scenario)
        """The policy's scenario compiled once (its sensors, robot limits)."""
        self.scenario = self.world.cfg
        r = self.scenario.robot
        # the simulator's wheel model (sim.dynamics.wheel_limited): what the robot executes
        self.wheels = ((r.wheel_radius, r.track_width, r.wheel_speed_max)
                       if r.kinematics == "diff_drive" else None)
        self.observer = DeployObserver(self.world, rects, arena_half=arena_half,
                                       velocities=velocities)
        self.subgoals = (SubgoalProvider(rects, self.world.robot.radius,
                                         runtime.subgoal_lookahead, arena_half)
                         if "subgoal" in runtime.obs_keys else None)
        self.integrator = ActionIntegrator(self.world.robot)
        self.goal_radius = self.world.robot.goal_radius
        s = self.scenario.sensors
        trained = {"map": "map", "lidar": "scan", "fused": "fused"}[s.point_cloud_source]
        self.point_cloud = point_cloud or trained
        self.scan_cloud = ScanPointCloud(s.num_rays, s.ray_range, self.scenario.humans.radius,
                                         laser_offset=laser_offset)
        self.reset()

    def reset(self) -> None:
        """New goal: fresh recurrent state, robot command zeroed."""
        state0 = self.state0
        self.rnn_state = state0.clone() if hasattr(state0, "clone") else state0.copy()
        self.start = True
        self.integrator.stop()
        if self.subgoals is not None:
            self.subgoals.reset()

    def goal_reached(self, pose, goal) -> bool:
        return math.hypot(goal[0] - pose[0], goal[1] - pose[1]) <= self.goal_radius

    def step(self, pose: tuple[float, float, float], goal: tuple[float, float],
             people: np.ndarray, stamp: float, scan: Scan | None = None) -> tuple[float, float]:
        """One policy step; ``scan`` (the latest LiDAR scan) is needed unless the point
        cloud is the map's."""
        obs = self.observer.observation(pose, self.integrator.v, self.integrator.w, goal,
                                        people, stamp)
        if self.point_cloud != "map":
            if scan is None:
                raise ValueError(f"point_cloud={self.point_cloud!r} needs a scan")
            live = self.scan_cloud.ranges(scan, pose, people)
            if self.point_cloud == "scan":
                obs["point_cloud"][0] = live
            else:
                s = self.scenario.sensors
                fuse_point_clouds(obs["point_cloud"][0].copy(), live, s.ray_range,
                                  s.fused_tolerance, obs["point_cloud"][0])
        if self.subgoals is not None:
            obs["subgoal"] = self.subgoals.subgoal(pose[:2], goal)[None].astype(np.float32)
        action, self.rnn_state = self.act(obs, self.rnn_state, self.start)
        self.start = False
        return self.integrator.apply(action)

    def executed(self, v: float, w: float) -> tuple[float, float]:
        """The motion the simulator's robot model makes of the commanded (v, w): with
        TurtleBot wheels each wheel's speed is clipped (sim.dynamics.wheel_limited), so
        publishing this makes any base drive what the policy was trained with."""
        if self.wheels is None:
            return v, w
        ev, ew = wheel_limited(v, w, *self.wheels)
        return float(ev), float(ew)
