"""Hand-made worlds for closed-loop tests (one env, a chosen map, start, goal, human)."""

import math

import numpy as np

from heightnav.policies import sensor_overrides
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.placement import build_static
from heightnav.sim.state import SO_D0, SO_HEAD0, SO_THETA

# the ideal robot: executed motion = the command, success at the robot radius; worlds
# that check exact geometry use it (test_fidelity.py checks the TurtleBot wheels)
IDEAL_ROBOT = {"robot.kinematics": "unicycle", "robot.wheel_noise_std": 0.0,
               "robot.start_delay_steps": 0, "robot.command_delay_steps": 0,
               "reward.goal_radius": 0.0}


def custom_world(name, rects, start, goal, theta, human=None, static_human=False,
                 max_steps=400, ideal_robot=True):
    """One env with a hand-made map, robot start/goal and at most one human."""
    count = 1 if human is not None else 0
    overrides = {"humans.count_min": count, "humans.count_max": count, "humans.static_max": 0,
                 "humans.static_added": False,
                 "sensors.max_humans": 1, "obstacles.count_min": 0, "obstacles.count_max": 4,
                 "world.max_steps": max_steps, **sensor_overrides(name),
                 **(IDEAL_ROBOT if ideal_robot else {})}
    env = BatchedNavEnv("train", 1, overrides=overrides, autoreset=False)
    # (not policies.spec.resolve: the world is edited by hand below, and the planner is
    # bound to it after that by the caller)
    env.reset(seed=0)
    s = env.state
    if rects:
        s.rects[0, :len(rects)] = rects
    s.n_rects[0] = len(rects)
    build_static(s, env.params, 0)
    h = s.pos.shape[1] - 1
    s.pos[0, h], s.goal[0, h], s.theta[0] = start, goal, theta
    s.v[0], s.w[0] = 0.0, 0.0
    s.prev_goal_dist[0] = math.dist(start, goal)
    s.social[0] = 0.0
    err = math.atan2(goal[1] - start[1], goal[0] - start[0]) - theta
    s.social[0, SO_HEAD0] = abs(math.atan2(math.sin(err), math.cos(err)))
    s.social[0, SO_THETA], s.social[0, SO_D0] = theta, math.dist(start, goal)
    if human is not None:
        (hx, hy), (gx, gy) = human
        s.pos[0, 0], s.goal[0, 0] = (hx, hy), (gx, gy)
        s.max_speed[0, 0] = 0.0 if static_human else 0.5
        s.compute[0, 0] = not static_human
        s.reactive[0, 0], s.ignore[0, 0, h] = False, True  # it does not see the robot
    env._observe(np.ones(1, bool))
    return env
