"""The discrete action space, in one home: the rule that the simulator's dynamics, the
planners' action choice and the deploy integrator share. "The robot integrates actions
exactly as the simulator does" is the sim-to-real contract; it holds because every side
calls these functions.

Action a in [0, 9) changes the commanded velocities by (dv, dw) = (a // 3 - 1, a % 3 - 1)
steps of (delta_speed, delta_rotation), then clips them to +-(max_speed, max_rotation); a
robot without reverse (``robot.reverse: false``) clips v to [0, max_speed] instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_ACTIONS = 9


@njit(cache=True, inline="always")
def action_deltas(action):
    """Action index -> (dv sign, dw sign), each in {-1, 0, 1}."""
    return action // 3 - 1, action % 3 - 1


@njit(cache=True, inline="always")
def apply_action(v, w, action, delta_speed, delta_rotation, max_speed, max_rotation,
                 forward_only=False):
    """The commanded (v, w) after ``action``: one step of each delta, clipped (v to
    [0, max_speed] when ``forward_only``)."""
    dv, dw = action_deltas(action)
    lowest = 0.0 if forward_only else -max_speed
    return (min(max_speed, max(lowest, v + dv * delta_speed)),
            min(max_rotation, max(-max_rotation, w + dw * delta_rotation)))


@njit(cache=True)
def nearest_actions(v_des, w_des, v, w, delta_speed, delta_rotation, max_speed,
                    max_rotation, tie_tolerance=1e-12):
    """Per env, the action whose next commanded (v, w) is closest to (v_des, w_des):
    squared distance with each axis normalized by its limit; costs within
    ``tie_tolerance`` of the best so far count as ties, which go to the lower index
    (planners: rounding noise must not decide; exact recovery of a command: 0).
    The first four arguments are (B,) arrays, the rest scalars. A robot without reverse
    needs no argument here: its clipped "slow down" at v = 0 equals "keep" and wins the
    tie by its lower index, and elsewhere clipping never changes which v is nearest, so
    the robot executes the same command either way."""
    out = np.empty(v.shape[0], np.int64)
    for b in range(v.shape[0]):
        best, best_cost = 0, 1e300
        for a in range(N_ACTIONS):
            nv, nw = apply_action(v[b], w[b], a, delta_speed, delta_rotation, max_speed,
                                  max_rotation)
            cost = ((nv - v_des[b]) / max_speed) ** 2 + ((nw - w_des[b]) / max_rotation) ** 2
            if cost < best_cost - tie_tolerance:
                best, best_cost = a, cost
        out[b] = best
    return out


def nearest_action(v_des: float, w_des: float, v: float, w: float, robot,
                   tie_tolerance: float = 0.0) -> int:
    """:func:`nearest_actions` for one robot (``robot``: a world's ``RobotLimits``); by default
    exact: a command some action produces is recovered as that action."""
    return int(nearest_actions(np.array([v_des], float), np.array([w_des], float),
                               np.array([v], float), np.array([w], float), robot.delta_speed,
                               robot.delta_rotation, robot.max_speed, robot.max_rotation,
                               tie_tolerance)[0])
