"""Reference-style stepping, for ``heightnav bench sim``'s speed comparison only (never
used at runtime; pybullet and pyrvo are imported only when it runs).

It reproduces how the authors' code spends its time per environment step: one
fresh RVO2 simulator per dynamic human (so that each human can see or ignore the
robot), holding every obstacle and every other agent, and two PyBullet
``rayTestBatch`` lidar casts (static obstacles only, then with humans). The world
layout comes from heightnav's own world generation, so both sides simulate the same
scenes. Needs ``pyrvo`` and ``pybullet`` (``pip install 'heightnav[bench]' pyrvo``).
"""

from __future__ import annotations

import math
import time

import numpy as np


class ReferenceStyleEnv:
    def __init__(self, env) -> None:
        import pybullet
        import pyrvo  # noqa: F401

        self.env = env
        self.p = pybullet
        self.client = pybullet.connect(pybullet.DIRECT)
        self.n_rays = env.cfg.sensors.num_rays
        self.ray_range = env.cfg.sensors.ray_range

    def _build_scene(self) -> None:
        p, c, s, cfg = self.p, self.client, self.env.state, self.env.cfg
        p.resetSimulation(physicsClientId=c)
        half = cfg.world.arena_size / 2
        self.static_ids = []
        for k in range(int(s.n_rects[0])):
            cx, cy, hw, hh, ang = s.rects[0, k]
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hw, hh, 1.0],
                                           physicsClientId=c)
            self.static_ids.append(p.createMultiBody(
                0, shape, basePosition=[cx, cy, 1.0],
                baseOrientation=p.getQuaternionFromEuler([0, 0, ang]), physicsClientId=c))
        for cx, cy, hw, hh in [(half + 0.05, 0, 0.05, half), (-half - 0.05, 0, 0.05, half),
                               (0, half + 0.05, half, 0.05), (0, -half - 0.05, half, 0.05)]:
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hw, hh, 1.0],
                                           physicsClientId=c)
            self.static_ids.append(p.createMultiBody(0, shape, basePosition=[cx, cy, 1.0],
                                                     physicsClientId=c))
        self.human_ids = []
        hr = cfg.humans.radius
        for i in range(self.env.max_humans):
            shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=hr, height=2.0,
                                           physicsClientId=c)
            self.human_ids.append(p.createMultiBody(0, shape, basePosition=[50 + i, 50, 1.0],
                                                    physicsClientId=c))
        self.polygons = []
        for k in range(int(s.n_rects[0])):
            self.polygons.append([tuple(v) for v in s.verts[0, 4 * k:4 * k + 4]])
        self.polygons.append([(-half, -half), (-half, half), (half, half), (half, -half)])

    def _lidar(self, with_humans: bool) -> np.ndarray:
        p, c, s = self.p, self.client, self.env.state
        H = self.env.max_humans
        rx, ry = s.pos[0, H]
        for i, hid in enumerate(self.human_ids):
            pos = [s.pos[0, i, 0], s.pos[0, i, 1], 1.0] if (with_humans and s.active[0, i]) \
                else [50 + i, 50, 1.0]
            p.resetBasePositionAndOrientation(hid, pos, [0, 0, 0, 1], physicsClientId=c)
        ang = s.theta[0] + np.arange(self.n_rays) * (2 * math.pi / self.n_rays)
        start = [[rx, ry, 0.5]] * self.n_rays
        end = [[rx + self.ray_range * math.cos(a), ry + self.ray_range * math.sin(a), 0.5]
               for a in ang]
        hits = p.rayTestBatch(start, end, physicsClientId=c)
        return np.array([h[2] * self.ray_range for h in hits])

    def _crowd_step(self) -> np.ndarray:
        import pyrvo

        s, cfg = self.env.state, self.env.cfg
        h = cfg.humans
        H = self.env.max_humans
        new_vel = s.vel[0].copy()
        for i in range(H):
            if not s.compute[0, i]:
                continue
            sim = pyrvo.RVOSimulator()
            sim.set_time_step(cfg.world.time_step)
            for poly in self.polygons:
                sim.add_obstacle(poly)
            sim.process_obstacles()
            order = [i] + [j for j in range(H + 1) if j != i and s.active[0, j]
                           and not s.ignore[0, i, j]]
            for j in order:
                sim.add_agent(tuple(s.pos[0, j]), h.neighbor_dist, h.max_neighbors,
                              h.time_horizon, h.time_horizon_obst, float(s.radius[0, j]),
                              float(s.max_speed[0, j]), tuple(s.vel[0, j]))
            goal = s.goal[0, i] - s.pos[0, i]
            dist = float(np.hypot(*goal))
            pref = goal / dist * min(float(s.max_speed[0, i]), dist / cfg.world.time_step) \
                if dist > 1e-9 else np.zeros(2)
            sim.set_agent_pref_velocity(0, tuple(pref))
            sim.do_step()
            new_vel[i] = sim.get_agent_velocity(0).to_tuple()
        return new_vel

    def run(self, n_steps: int, seed: int = 0) -> float:
        """Seconds per environment step over ``n_steps`` (episodes reset as needed)."""
        env = self.env
        env.autoreset = False
        rng = np.random.default_rng(seed)
        env.reset(seeds=[seed])
        self._build_scene()
        next_seed = seed + 1
        elapsed = 0.0
        for _ in range(n_steps):
            t0 = time.perf_counter()
            self._crowd_step()
            self._lidar(False)
            self._lidar(True)
            elapsed += time.perf_counter() - t0
            # the motion itself is stepped by heightnav (not timed: both sides share it)
            _, _, term, trunc, _ = env.step(rng.integers(0, 9, 1))
            if term[0] or trunc[0]:
                env.reset(seeds=[next_seed])
                next_seed += 1
                self._build_scene()
        return elapsed / n_steps
