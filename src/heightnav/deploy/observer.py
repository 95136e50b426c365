"""Observations on a real robot, built by the simulator's own observation kernel.

On the robot the inputs are a localized pose on a pre-built map, the velocity command
being executed, a goal and people detections (positions, e.g. DR-SPAAM's PoseArray).
:class:`DeployObserver` writes them into a one-env simulator state whose obstacles are
the map's rectangles (:mod:`heightnav.maps.layout`) and runs ``sim.sensors.observe`` on
it: the same raycaster ("artificial point cloud" from the map at the pose), the same
frames, sorting, padding and mask as in training. The detector has already decided who
is visible, so occlusion is off; the policy's field of view and range limits still
apply. Human velocities come from finite differences of tracked detections
(nearest-neighbour association) or are given, or set to zero.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..config import DriftConfig, MapConfig, ReplayConfig, ScenarioConfig
from ..sim.geometry import ray_table
from ..sim.placement import build_static
from ..sim.sensors import observe
from ..sim.state import allocate_state
from ..sim.world import World, build_world, compile_world


class HumanTracker:
    """Velocities of detected people by finite differences between consecutive frames.

    Each detection is matched to the nearest previous one within ``gate`` metres (one to
    one, closest pairs first); matched people get (p - p_prev) / dt, smoothed with an
    exponential average of weight ``smoothing``; new people get zero velocity.
    """

    def __init__(self, gate: float = 0.6, smoothing: float = 0.5) -> None:
        self.gate, self.smoothing = float(gate), float(smoothing)
        self._pos = np.zeros((0, 2))
        self._vel = np.zeros((0, 2))
        self._stamp: float | None = None

    def update(self, positions: np.ndarray, stamp: float) -> np.ndarray:
        positions = np.asarray(positions, np.float64).reshape(-1, 2)
        vel = np.zeros_like(positions)
        if self._stamp is not None and len(self._pos) and len(positions):
            dt = stamp - self._stamp
            if dt > 1e-6:
                d = np.linalg.norm(positions[:, None] - self._pos[None], axis=2)
                used_new, used_old = set(), set()
                for flat in np.argsort(d, axis=None):
                    i, j = divmod(int(flat), d.shape[1])
                    if d[i, j] > self.gate:
                        break
                    if i in used_new or j in used_old:
                        continue
                    used_new.add(i)
                    used_old.add(j)
                    raw = (positions[i] - self._pos[j]) / dt
                    vel[i] = self.smoothing * raw + (1 - self.smoothing) * self._vel[j]
        self._pos, self._vel, self._stamp = positions.copy(), vel.copy(), float(stamp)
        return vel


class DeployObserver:
    def __init__(self, scenario: ScenarioConfig | World, rects: np.ndarray,
                 max_humans: int | None = None,
                 arena_half: float | None = None, velocities: str = "finite_difference") -> None:
        """
        Args:
            scenario: the policy's scenario (sensor model: rays, range, FoV, padding).
            rects: (K, 5) map obstacles ``(cx, cy, half_w, half_h, angle)``.
            max_humans: padded human set size (default: the scenario's).
            arena_half: square arena walls at +-arena_half (the simulator's); default far
                away (a real map's walls are in ``rects``).
            velocities: 'finite_difference' (tracked), 'given' or 'zero'.
        """
        if velocities not in ("finite_difference", "given", "zero"):
            raise ValueError(f"velocities={velocities!r}: finite_difference, given or zero")
        rects = np.asarray(rects, np.float64).reshape(-1, 5)
        world = build_world(scenario)
        scenario = world.cfg
        m = int(max_humans or world.max_humans)
        half = float(arena_half) if arena_half is not None else 1e4
        cfg = dataclasses.replace(
            scenario,
            world=dataclasses.replace(scenario.world, arena_size=2 * half),
            humans=dataclasses.replace(scenario.humans, count_min=0, count_max=m, static_min=0,
                                       static_max=0, replay=ReplayConfig()),
            obstacles=dataclasses.replace(scenario.obstacles, count_min=0,
                                          count_max=max(1, len(rects))),
            # the map's rays at the pose (a live scan, where the policy reads one, is the
            # controller's); the map is the robot's world here, so nothing drifts
            drift=DriftConfig(),
            sensors=dataclasses.replace(scenario.sensors, occlusion=False, max_humans=m,
                                        point_cloud_source="map",
                                        position_noise_std=0.0, velocity_noise_std=0.0),
            map=MapConfig(),  # the map's obstacles are ``rects``, in the map frame
            # a real robot's pose is as old as it is: no simulated observation delay
            robot=dataclasses.replace(scenario.robot, observation_delay_steps=0),
        )
        self.cfg = cfg
        self.max_humans = m
        self.velocities = velocities
        # the sensors' own world (no map file, a far arena, the tracked people): built
        # here from a config derived from a validated one, so not validated again
        self.world = compile_world(cfg)
        self.params = self.world.params
        self.state = allocate_state(self.world, 1)
        s = self.state
        for arr, count in ((s.rects, s.n_rects), (s.map_rects, s.n_map_rects)):
            arr[0, :len(rects)] = rects  # the map is the robot's world here
            count[0] = len(rects)
        build_static(s, self.params, 0)
        self.table = ray_table(cfg.sensors.num_rays)
        self.tracker = HumanTracker()
        n_r = cfg.sensors.num_rays
        self._buf = {"robot": np.zeros((1, 7), np.float32),
                     "point_cloud": np.zeros((1, n_r), np.float32),
                     "humans": np.zeros((1, m, 4), np.float32),
                     "human_mask": np.zeros((1, m), np.bool_)}
        self._detected = np.zeros((1, m), np.bool_)

    def observation(self, pose: tuple[float, float, float], v: float, w: float,
                    goal: tuple[float, float], people: np.ndarray, stamp: float,
                    people_velocities: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The policy's observation dict (batch of one) for a robot at ``pose``
        ``(x, y, yaw)`` driving (v, w), heading to ``goal``, with ``people`` (K, 2)
        detected in the map frame at time ``stamp`` (s)."""
        x, y, yaw = (float(c) for c in pose)
        people = np.asarray(people, np.float64).reshape(-1, 2)
        for name, value in (("pose", (x, y, yaw)), ("goal", goal), ("v", (v, w))):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} {value!r} is not finite")
        people = people[np.all(np.isfinite(people), axis=1)]
        if self.velocities == "given":
            if people_velocities is None:
                raise ValueError("velocities='given' needs people_velocities")
            vel = np.asarray(people_velocities, np.float64).reshape(-1, 2)
        elif self.velocities == "finite_difference":
            vel = self.tracker.update(people, stamp)
        else:
            vel = np.zeros_like(people)
        # nearest first, at most max_humans (the kernel sorts and pads them again)
        order = np.argsort(np.hypot(people[:, 0] - x, people[:, 1] - y))[: self.max_humans]
        s = self.state
        h = s.pos.shape[1] - 1
        s.active[0, :h] = False
        k = len(order)
        s.pos[0, :k] = people[order]
        s.vel[0, :k] = vel[order]
        s.active[0, :k] = True
        s.pos[0, h] = (x, y)
        s.theta[0] = math.atan2(math.sin(yaw), math.cos(yaw))
        s.v[0], s.w[0] = float(v), float(w)
        s.goal[0, h] = goal
        empty2 = np.zeros((1, 0, 2), np.float32)
        observe(s, self.params, self.table, np.ones(1, np.bool_), self._buf["robot"],
                self._buf["point_cloud"], self._buf["humans"], self._buf["human_mask"],
                self._detected, np.zeros((1, 0), np.float32), False, empty2,
                np.zeros((1, 0), np.bool_), np.zeros((1, 0, 4), np.float32),
                np.zeros((1, 0), np.bool_), np.zeros((1, 0, 8), np.float32),
                np.zeros((1, 0), np.bool_), np.zeros((1, 0, 0), np.float32), 0.25)
        return {k2: v2.copy() for k2, v2 in self._buf.items()}
