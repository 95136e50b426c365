"""The robot-side control step, free of ROS: pose + detections + goal -> (v, w).

:class:`Controller` is what the ROS 2 policy node runs on each detections message; the
same object drives :func:`run_in_process`, the reference a closed-loop ROS run is compared
with.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .observer import DeployObserver


class ActionIntegrator:
    """The simulator's action semantics on the robot: v, w accumulate dv, dw, clipped."""

    def __init__(self, cfg) -> None:
        r = cfg.robot
        self.dv, self.dw, self.v_max, self.w_max = (r.delta_speed, r.delta_rotation,
                                                    r.max_speed, r.max_rotation)
        self.v = self.w = 0.0

    def apply(self, action: int) -> tuple[float, float]:
        self.v = min(self.v_max, max(-self.v_max, self.v + (action // 3 - 1) * self.dv))
        self.w = min(self.w_max, max(-self.w_max, self.w + (action % 3 - 1) * self.dw))
        return self.v, self.w

    def stop(self) -> None:
        self.v = self.w = 0.0


GRAPH_SUFFIXES = (".onnx", ".ts", ".torchscript")


def load_runtime(policy: str):
    """(act(obs, state, start) -> (action, state), initial state, scenario) for a
    policy file: an exported graph (.onnx via onnxruntime, .ts TorchScript), or a
    checkpoint (the NumPy runtime for HEIGHT networks, torch for the others)."""
    from ..policies.height import HeightNet
    from ..rl.checkpoint import load_policy

    if str(policy).endswith(GRAPH_SUFFIXES):
        from .graph import GraphPolicy

        graph = GraphPolicy(policy)

        def act_graph(obs, state, start):
            a, s = graph.act(obs, state, np.array([start]))
            return int(a[0]), s
        return act_graph, graph.initial_state(1), graph.scenario
    net, scenario = load_policy(policy)
    if isinstance(net, HeightNet):
        import tempfile

        from .export import NumpyHeightPolicy, export_height

        with tempfile.TemporaryDirectory() as tmp:
            runtime = NumpyHeightPolicy.load(export_height(net, f"{tmp}/p.npz"))

        def act(obs, state, start):
            a, s = runtime.act(obs, state, np.array([start]))
            return int(a[0]), s
        return act, runtime.initial_state(1), scenario
    import torch

    def act_torch(obs, state, start):
        o = {k: torch.from_numpy(obs[k]) for k in net.obs_keys}
        a, _, _, s = net.act(o, state, torch.tensor([start]), deterministic=True)
        return int(a[0]), s
    return act_torch, net.initial_state(1), scenario


class Controller:
    def __init__(self, policy: str, rects: np.ndarray, arena_half: float | None = None,
                 velocities: str = "finite_difference") -> None:
        self.act, self.state0, self.scenario = load_runtime(policy)
        self.observer = DeployObserver(self.scenario, rects, arena_half=arena_half,
                                       velocities=velocities)
        self.integrator = ActionIntegrator(self.scenario)
        self.goal_radius = self.scenario.goal_radius
        self.reset()

    def reset(self) -> None:
        """New goal: fresh recurrent state, robot command zeroed."""
        self.rnn_state = self.state0.copy()
        self.start = True
        self.integrator.stop()

    def goal_reached(self, pose, goal) -> bool:
        return math.hypot(goal[0] - pose[0], goal[1] - pose[1]) <= self.goal_radius

    def step(self, pose: tuple[float, float, float], goal: tuple[float, float],
             people: np.ndarray, stamp: float) -> tuple[float, float]:
        obs = self.observer.observation(pose, self.integrator.v, self.integrator.w, goal,
                                        people, stamp)
        action, self.rnn_state = self.act(obs, self.rnn_state, self.start)
        self.start = False
        return self.integrator.apply(action)


def world_of(env: Any, b: int = 0) -> dict[str, Any]:
    """The static map of env b as JSON-able data (rectangles + arena), for the node."""
    s = env.state
    return {"rects": s.rects[b, :s.n_rects[b]].tolist(),
            "arena_half": env.cfg.world.arena_size / 2}


def cmd_to_action(v_cmd: float, w_cmd: float, v: float, w: float, cfg) -> int:
    """The action whose result (the simulator's clipped accumulation from (v, w)) is
    closest to the commanded (v_cmd, w_cmd): exact for commands the policy produced."""
    r = cfg.robot
    best, best_err = 4, math.inf
    for a in range(9):
        nv = min(r.max_speed, max(-r.max_speed, v + (a // 3 - 1) * r.delta_speed))
        nw = min(r.max_rotation, max(-r.max_rotation, w + (a % 3 - 1) * r.delta_rotation))
        err = abs(nv - v_cmd) / r.max_speed + abs(nw - w_cmd) / r.max_rotation
        if err < best_err:
            best, best_err = a, err
    return best


def run_in_process(policy: str, scenario: Any, seed: int) -> dict[str, Any]:
    """One seeded episode driven by a :class:`Controller` exactly as the ROS node drives
    the bridge (detected people only, finite-difference velocities), without ROS."""
    from ..sim.env import BatchedNavEnv

    env = BatchedNavEnv(scenario, 1, autoreset=False)
    env.reset(seeds=[seed])
    world = world_of(env)
    ctrl = Controller(policy, np.array(world["rects"]), world["arena_half"])
    s, h, cfg = env.state, env.max_humans, env.cfg
    t = 0.0
    while True:
        pose = (float(s.pos[0, h, 0]), float(s.pos[0, h, 1]), float(s.theta[0]))
        goal = (float(s.goal[0, h, 0]), float(s.goal[0, h, 1]))
        people = s.pos[0, :h][env.detected[0]]
        sec = int(t)  # the stamp as a ROS message carries it (ns resolution)
        v, w = ctrl.step(pose, goal, people, sec + round((t - sec) * 1e9) * 1e-9)
        _, _, term, trunc, info = env.step(np.array([cmd_to_action(v, w, s.v[0], s.w[0],
                                                                   cfg)]))
        t += cfg.world.time_step
        if term[0] or trunc[0]:
            return info["episodes"][0]
