"""Recorded people in the simulator (``humans.replay``): the kernels' side.

The scenario's :class:`~heightnav.crowds.table.ReplayTable` ``R`` is shared by every
env and never written. At reset an env draws a recording, a start row and the robot's
start and goal; at every step its humans are the table's slots at row
``S.replay_row[b] + S.step[b]``: a slot's human is active while the table has a person
in it (inside the arena), with the recorded position and velocity. Replayed humans are
never computed by ORCA or the social force model and react to nobody.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..config import replay_window
from .jit import leaf
from .rng import randint, uniform_range
from .state import FALLBACK_NAMES

PATH_ACROSS, PATH_ALONG, PATH_ANY = range(3)  # indices into config.REPLAY_PATHS
FB_ROBOT = FALLBACK_NAMES.index("robot_placement_failed")


class ReplayArrays(NamedTuple):
    """What the kernels read: a :class:`~heightnav.crowds.table.ReplayTable`'s arrays and
    each recording's range of episode start rows."""

    xy: np.ndarray
    vel: np.ndarray
    present: np.ndarray
    rows: np.ndarray
    flow: np.ndarray
    starts: np.ndarray  # (R, 2) int64: first and last table row an episode may start at


def replay_arrays(table, cfg) -> ReplayArrays:
    """The kernels' view of a scenario's table; the start rows keep every episode inside
    ``humans.replay.window`` (:func:`heightnav.config.replay_window`, the one rule)."""
    starts = np.zeros((len(table.rows), 2), np.int64)
    for k, (first, n_rows) in enumerate(table.rows):
        lo, hi = replay_window(int(n_rows), cfg.humans.replay.window, cfg.world.max_steps)
        starts[k] = first + lo, first + hi
    return ReplayArrays(table.xy, table.vel, table.present, table.rows, table.flow, starts)


@leaf
def replay_people(S, P, R, b):
    """Env b's humans at its current row of the table."""
    row = S.replay_row[b] + S.step[b]
    for i in range(R.present.shape[1]):
        here = R.present[row, i] and S.replay_keep[b, i]
        S.active[b, i] = here
        if here:
            S.pos[b, i, 0] = R.xy[row, i, 0]
            S.pos[b, i, 1] = R.xy[row, i, 1]
            S.vel[b, i, 0] = R.vel[row, i, 0]
            S.vel[b, i, 1] = R.vel[row, i, 1]
        else:
            S.vel[b, i, 0] = 0.0
            S.vel[b, i, 1] = 0.0


@leaf
def _start_is_free(P, R, keep, row0, x, y):
    """Nobody (of the kept slots) within the start clearance of (x, y) from row0 for the
    free steps."""
    near = P.human_radius + P.robot_radius + P.replay_clearance
    for k in range(P.replay_free_steps + 1):
        row = row0 + k
        for i in range(R.present.shape[1]):
            if not (R.present[row, i] and keep[i]):
                continue
            if (R.xy[row, i, 0] - x) ** 2 + (R.xy[row, i, 1] - y) ** 2 < near * near:
                return False
    return True


@leaf
def place_robot_replay(S, P, R, b):
    """Draw env b's recording, start row, robot start and goal and heading; then place
    its humans. A draw whose start somebody walks through early is redrawn."""
    rng = S.rng
    H = S.pos.shape[1] - 1
    lim = P.half - P.robot_radius - 0.05
    sx = sy = gx = gy = 0.0
    row0 = 0
    placed = False
    keep = S.replay_keep[b]
    for i in range(H):
        # no draw at 1: the episodes of a full recording stay those of before
        keep[i] = P.replay_keep >= 1.0 or uniform_range(rng, b, 0.0, 1.0) < P.replay_keep
    for _t in range(P.robot_tries):
        scene = randint(rng, b, 0, R.rows.shape[0] - 1)
        row0 = randint(rng, b, R.starts[scene, 0], R.starts[scene, 1])
        fx = R.flow[scene, 0]
        fy = R.flow[scene, 1]
        if P.replay_path == PATH_ANY:
            ang = uniform_range(rng, b, -math.pi, math.pi)
        else:
            if P.replay_path == PATH_ACROSS:
                ang = math.atan2(fx, -fy)  # perpendicular to the flow
            else:
                ang = math.atan2(fy, fx)
            ang += math.pi * randint(rng, b, 0, 1)  # either way along that axis
        dist = uniform_range(rng, b, P.goal_dist_min, P.goal_dist_max)
        offset = uniform_range(rng, b, -P.replay_offset, P.replay_offset)
        dx = math.cos(ang)
        dy = math.sin(ang)
        mx = -dy * offset
        my = dx * offset
        sx = mx - 0.5 * dist * dx
        sy = my - 0.5 * dist * dy
        gx = mx + 0.5 * dist * dx
        gy = my + 0.5 * dist * dy
        if max(abs(sx), abs(sy), abs(gx), abs(gy)) > lim:
            continue
        if _start_is_free(P, R, keep, row0, sx, sy):
            placed = True
            break
    if not placed:
        S.fallbacks[b, FB_ROBOT] += 1  # the last draw, counted
    S.replay_row[b] = row0
    S.pos[b, H, 0] = sx
    S.pos[b, H, 1] = sy
    S.goal[b, H, 0] = gx
    S.goal[b, H, 1] = gy
    S.theta[b] = uniform_range(rng, b, -math.pi, math.pi)
    for i in range(H):
        S.radius[b, i] = P.human_radius + P.safety_margin
        S.ignore[b, i, H] = True  # recorded people do not see the robot
    replay_people(S, P, R, b)  # S.step[b] is 0 here: row0
