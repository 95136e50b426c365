"""One simulation step for B environments: robot kinematics, ORCA crowd, collisions,
reward and termination - all on the state *after* the action (no one-step lag).

Order within a step (every env independently):

1. the action changes the commanded (v, w); the robot model gives the executed motion
   over the step (``_robot_motion``: command delay, start delay, then the ideal
   unicycle, the wheel-limited differential drive with wheel noise, or the bicycle);
2. dynamic humans get preferred velocities towards their goals and ORCA computes
   their new velocities against the state at time t (the robot is an agent moving
   with its new velocity, visible to reactive humans only);
3. robot and humans move together by one time step;
4. collisions, d_min, the reward terms and the outcome are computed on this new
   state; episode statistics are accumulated;
5. humans at their goal or stuck get new goals.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .actions import apply_action
from .geometry import obstacle_distance, wall_distance
from .jit import leaf
from .orca import orca_batch
from .placement import random_human_goal, record_pose
from .replay import replay_people
from .rng import normal
from .sensors import within_detection
from .social_force import social_force_batch
from .state import (
    COLLISION_HUMAN,
    COLLISION_OBSTACLE,
    COLLISION_WALL,
    INTRUSION_DIST,
    PERSONAL_SPACE_DIST,
    RUNNING,
    SO_AX,
    SO_AY,
    SO_CONTACT_HUMAN,
    SO_CONTACT_ROBOT,
    SO_INTRUSION,
    SO_JERK,
    SO_JERK_N,
    SO_PERSONAL,
    SO_REVERSE,
    SO_ROT,
    SO_THETA,
    SO_UX,
    SO_UY,
    SUCCESS,
    TIMEOUT,
)

# reward_terms columns (state.REWARD_TERMS)
R_GOAL, R_COLLISION, R_DISCOMFORT, R_PROGRESS, R_SPIN, R_TIME, R_REVERSE = range(7)


@leaf
def contact_speeds(px, py, hvx, hvy, rx, ry, vx, vy):
    """At a collision with the person at (px, py) moving at (hvx, hvy): how fast the
    robot (at rx, ry, velocity vx, vy) moved toward them and they toward the robot,
    along the line between the centres (m/s). The metrics tell a robot that drove into
    somebody from one that was hit."""
    dx = px - rx
    dy = py - ry
    n = math.sqrt(dx * dx + dy * dy)
    if n < 1e-12:
        return 0.0, 0.0
    ux, uy = dx / n, dy / n
    return vx * ux + vy * uy, -(hvx * ux + hvy * uy)


@njit(cache=True, inline="always")
def _social_step(acc, d_human, ux, uy, theta, step, dt):
    """Accumulate the social and smoothness metrics of one step (State.social row)."""
    if d_human < INTRUSION_DIST:
        acc[SO_INTRUSION] += 1.0
    if d_human < PERSONAL_SPACE_DIST:
        acc[SO_PERSONAL] += 1.0
    turn = theta - acc[SO_THETA]
    acc[SO_ROT] += abs(math.atan2(math.sin(turn), math.cos(turn)))
    acc[SO_THETA] = theta
    ax = (ux - acc[SO_UX]) / dt
    ay = (uy - acc[SO_UY]) / dt
    if step >= 2:  # jerk needs two accelerations (the robot starts at rest)
        acc[SO_JERK] += math.sqrt((ax - acc[SO_AX]) ** 2 + (ay - acc[SO_AY]) ** 2) / dt
        acc[SO_JERK_N] += 1.0
    acc[SO_UX], acc[SO_UY] = ux, uy
    acc[SO_AX], acc[SO_AY] = ax, ay



@njit(cache=True, inline="always")
def wheel_limited(v, w, wheel_radius, track_width, wheel_speed_max):
    """The (v, w) a differential drive executes for the command (v, w) when each wheel's
    speed is clipped to +-wheel_speed_max rad/s (0: no limit). The one home of the wheel
    rule: the simulator's motion and the deploy controller both call it."""
    if wheel_speed_max <= 0.0:
        return v, w
    half = 0.5 * track_width
    left = (v - w * half) / wheel_radius
    right = (v + w * half) / wheel_radius
    left = min(wheel_speed_max, max(-wheel_speed_max, left))
    right = min(wheel_speed_max, max(-wheel_speed_max, right))
    return 0.5 * wheel_radius * (left + right), wheel_radius * (right - left) / track_width


@leaf
def _robot_motion(S, P, b, action):
    """Update the commanded (v, w) and return the executed (v, w) over this step."""
    S.v[b], S.w[b] = apply_action(S.v[b], S.w[b], action, P.delta_speed, P.delta_rotation,
                                  P.max_speed, P.max_rotation, P.forward_only)
    v = S.v[b]
    w = S.w[b]
    hist = S.cmd_hist[b]
    d = hist.shape[0]
    if d > 1:
        # commands take effect command_delay steps later (ring of the last D+1)
        slot = S.step[b] % d
        hist[slot, 0] = v
        hist[slot, 1] = w
        old = (S.step[b] + 1) % d  # written d-1 steps ago (0 before the first writes)
        v = hist[old, 0]
        w = hist[old, 1]
    if S.step[b] < P.start_delay:
        return 0.0, 0.0
    if P.bicycle:
        # a car-like robot realises w through a steering angle
        if abs(v) < 1e-6:
            return v, 0.0
        steer = math.atan(w * P.wheelbase / v)
        steer = min(P.max_steering, max(-P.max_steering, steer))
        return v, v * math.tan(steer) / P.wheelbase
    if P.diff_drive:
        v, w = wheel_limited(v, w, P.wheel_radius, P.track_width, P.wheel_speed_max)
    if P.wheel_noise > 0.0:
        # noise on each wheel's speed (rad/s), after the clip as on the reference robot
        rim = P.wheel_radius * P.wheel_noise
        left_noise = rim * normal(S.rng, b)
        right_noise = rim * normal(S.rng, b)
        v = v + 0.5 * (left_noise + right_noise)
        w = w + (right_noise - left_noise) / P.track_width
    return v, w


@njit(cache=True)
def step_dynamics(S, P, L, R, actions, new_vel, rewards, terminated, truncated):
    """Advance every env by one step; ``actions`` (B,) int in [0, 9); ``L`` the map
    layout (new human goals come from its regions), ``R`` the replay table (recorded
    people)."""
    robot_move = np.zeros((S.pos.shape[0], 2))
    _move_robot(S, P, actions, robot_move)
    orca_batch(S.pos, S.vel, S.pref, S.radius, S.max_speed, S.active, S.compute, S.ignore,
               S.verts, S.nxt, S.prv, S.vdir, S.convex, S.n_verts, P.time_step,
               P.neighbor_dist, P.max_neighbors, P.time_horizon, P.time_horizon_obst, new_vel)
    if P.sf_fraction > 0.0:
        social_force_batch(S, P, new_vel)
    _advance(S, P, L, R, robot_move, new_vel, rewards, terminated, truncated)


@leaf
def _move_robot(S, P, actions, robot_move):
    """Phases 1-2 of a step: robot commands and motion, humans' preferred velocities."""
    n_env = S.pos.shape[0]
    H = S.pos.shape[1] - 1
    dt = P.time_step
    # 1. robot commands and its velocity as an agent
    for b in range(n_env):
        v_eff, w_eff = _robot_motion(S, P, b, actions[b])
        th = S.theta[b]
        if abs(w_eff) > 1e-9:  # exact arc of a unicycle
            th1 = th + w_eff * dt
            dx = v_eff / w_eff * (math.sin(th1) - math.sin(th))
            dy = -v_eff / w_eff * (math.cos(th1) - math.cos(th))
        else:
            th1 = th
            dx = v_eff * dt * math.cos(th)
            dy = v_eff * dt * math.sin(th)
        S.theta[b] = math.atan2(math.sin(th1), math.cos(th1))
        S.exec_vw[b, 0] = v_eff
        S.exec_vw[b, 1] = w_eff
        robot_move[b, 0] = dx
        robot_move[b, 1] = dy
        S.vel[b, H, 0] = dx / dt
        S.vel[b, H, 1] = dy / dt

        # 2. preferred velocities of dynamic humans
        for i in range(H):
            if not S.compute[b, i]:
                continue
            gx = S.goal[b, i, 0] - S.pos[b, i, 0]
            gy = S.goal[b, i, 1] - S.pos[b, i, 1]
            dist = math.sqrt(gx * gx + gy * gy)
            speed = min(S.max_speed[b, i], dist / dt)
            if dist > 1e-9:
                S.pref[b, i, 0] = gx / dist * speed
                S.pref[b, i, 1] = gy / dist * speed
            else:
                S.pref[b, i, 0] = 0.0
                S.pref[b, i, 1] = 0.0



@leaf
def _freeze_unseen_humans(S, P, b, new_vel):
    """Dynamic humans close to the robot and outside its detection field of view or range
    stand still this step (``humans.freeze_unseen_within``). Called before anybody moves:
    the robot's position is that of time t, its heading is rolled back to time t."""
    H = S.pos.shape[1] - 1
    rx = S.pos[b, H, 0]
    ry = S.pos[b, H, 1]
    th = S.theta[b] - S.exec_vw[b, 1] * P.time_step
    for i in range(H):
        if not S.compute[b, i]:
            continue
        seen, d = within_detection(P, S.pos[b, i, 0] - rx, S.pos[b, i, 1] - ry, th)
        if d - P.human_radius - P.robot_radius >= P.freeze_unseen:
            continue
        if not seen:
            new_vel[b, i, 0] = 0.0
            new_vel[b, i, 1] = 0.0


@leaf
def _advance(S, P, L, R, robot_move, new_vel, rewards, terminated, truncated):
    """Phases 3-5 of a step: move everybody, collisions, reward, humans' goals."""
    n_env = S.pos.shape[0]
    H = S.pos.shape[1] - 1
    dt = P.time_step
    hr = P.human_radius
    rr = P.robot_radius
    for b in range(n_env):
        # 3. move everybody
        if P.freeze_unseen > 0.0:
            _freeze_unseen_humans(S, P, b, new_vel)
        for i in range(H):
            if S.compute[b, i]:
                S.vel[b, i, 0] = new_vel[b, i, 0]
                S.vel[b, i, 1] = new_vel[b, i, 1]
                S.pos[b, i, 0] += new_vel[b, i, 0] * dt
                S.pos[b, i, 1] += new_vel[b, i, 1] * dt
        S.pos[b, H, 0] += robot_move[b, 0]
        S.pos[b, H, 1] += robot_move[b, 1]
        S.step[b] += 1
        if P.replay:  # recorded people are where the recording has them now
            replay_people(S, P, R, b)
        record_pose(S, b)
        S.path_length[b] += math.sqrt(robot_move[b, 0] ** 2 + robot_move[b, 1] ** 2)

        # 4. collisions and reward on the new state
        rx = S.pos[b, H, 0]
        ry = S.pos[b, H, 1]
        d_human = np.inf
        nearest = -1  # the human of d_human (the deepest contact on a collision)
        for i in range(H):
            if S.active[b, i]:
                d = math.sqrt((S.pos[b, i, 0] - rx) ** 2 + (S.pos[b, i, 1] - ry) ** 2) - hr - rr
                if d < d_human:
                    d_human, nearest = d, i
        d_obst = obstacle_distance(rx, ry, S.rects[b], S.n_rects[b]) - rr
        d_wall = wall_distance(rx, ry, P.half) - rr
        gx = S.goal[b, H, 0] - rx
        gy = S.goal[b, H, 1] - ry
        d_goal = math.sqrt(gx * gx + gy * gy)

        S.min_human_dist[b] = min(S.min_human_dist[b], d_human)
        if d_human < P.discomfort_dist:
            S.near_human_steps[b] += 1
        _social_step(S.social[b], d_human, robot_move[b, 0] / dt, robot_move[b, 1] / dt,
                     S.theta[b], S.step[b], dt)

        terms = S.reward_terms[b]
        terms[:] = 0.0
        if P.reference_reward:
            d_min = d_human  # the reference penalizes closeness to humans only
        else:
            d_min = min(d_human, d_obst, d_wall)
        outcome = RUNNING
        if d_goal <= P.goal_radius:
            outcome = SUCCESS
            terms[R_GOAL] = P.goal_reward
        elif d_human <= 0.0 or d_obst <= 0.0 or d_wall <= 0.0:
            if d_human <= 0.0:
                outcome = COLLISION_HUMAN
                robot_speed, human_speed = contact_speeds(
                    S.pos[b, nearest, 0], S.pos[b, nearest, 1], S.vel[b, nearest, 0],
                    S.vel[b, nearest, 1], rx, ry, robot_move[b, 0] / dt,
                    robot_move[b, 1] / dt)
                S.social[b, SO_CONTACT_ROBOT] = robot_speed
                S.social[b, SO_CONTACT_HUMAN] = human_speed
            elif d_obst <= 0.0:
                outcome = COLLISION_OBSTACLE
            else:
                outcome = COLLISION_WALL
            terms[R_COLLISION] = P.collision_penalty
        elif d_min < P.discomfort_dist:
            terms[R_DISCOMFORT] = d_min - P.discomfort_dist
        else:
            progress = S.prev_goal_dist[b] - d_goal
            if P.reference_reward:
                terms[R_PROGRESS] = min(0.1, max(-0.1, 2.0 * progress))
            else:
                terms[R_PROGRESS] = P.potential_scale * progress
        terms[R_SPIN] = -P.spin_scale * S.w[b] * S.w[b]
        if P.spin_in_place > 0.0 and abs(S.v[b]) < 1e-9 and abs(S.w[b]) > 1e-9:
            terms[R_SPIN] = -P.spin_in_place  # turning on the spot (skid-steer robots)
        terms[R_TIME] = -P.time_penalty
        if S.v[b] < 0.0:
            terms[R_REVERSE] = P.reverse_scale * S.v[b]
            S.social[b, SO_REVERSE] += 1.0
        S.prev_goal_dist[b] = d_goal
        if outcome == RUNNING and S.step[b] >= P.max_steps:
            outcome = TIMEOUT
        S.outcome[b] = outcome
        total = 0.0
        for k in range(terms.shape[0]):
            total += terms[k]
        rewards[b] = total
        S.episode_return[b] += total
        terminated[b] = outcome != RUNNING and outcome != TIMEOUT
        truncated[b] = outcome == TIMEOUT

        # 5. humans: new goal on arrival or when stuck
        window = S.speed_hist.shape[2]
        slot = (S.step[b] - 1) % window
        check = S.step[b] >= window and S.step[b] % P.stuck_interval == 0
        for i in range(H):
            if not S.compute[b, i]:
                continue
            speed = math.sqrt(S.vel[b, i, 0] ** 2 + S.vel[b, i, 1] ** 2)
            S.speed_hist[b, i, slot] = speed
            gx = S.goal[b, i, 0] - S.pos[b, i, 0]
            gy = S.goal[b, i, 1] - S.pos[b, i, 1]
            if gx * gx + gy * gy < P.goal_tolerance * P.goal_tolerance:
                random_human_goal(S, P, L, b, i)
            elif check:
                mean = 0.0
                for k in range(window):
                    mean += S.speed_hist[b, i, k]
                if mean / window < P.stuck_speed:
                    random_human_goal(S, P, L, b, i)
                    S.speed_hist[b, i, :] = P.stuck_speed  # give the new goal a window
