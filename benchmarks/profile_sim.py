"""Where a simulator step spends its time: us per env-step for the full step, the
observation kernel and the ORCA kernel (with and without obstacles or agents).

    python benchmarks/profile_sim.py [--batch 64] [--scenario train] [--all-sensors]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from heightnav.bench import ALL_SENSORS
from heightnav.sim.env import BatchedNavEnv
from heightnav.sim.orca import orca_batch


def _per_env_us(fn, reps: int, batch: int) -> float:
    fn()  # warm (compile or load from cache)
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps / batch * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--scenario", default="train")
    ap.add_argument("--all-sensors", action="store_true")
    ap.add_argument("--reps", type=int, default=300)
    args = ap.parse_args()
    b = args.batch
    env = BatchedNavEnv(args.scenario, num_envs=b,
                        overrides=ALL_SENSORS if args.all_sensors else None)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 9, (args.reps + 1, b))
    it = iter(actions)
    s, p = env.state, env.params
    mask = np.ones(b, np.bool_)
    new_vel = np.zeros_like(s.vel)

    def orca(n_verts=None, max_neighbors=p.max_neighbors):
        orca_batch(s.pos, s.vel, s.pref, s.radius, s.max_speed, s.active, s.compute, s.ignore,
                   s.verts, s.nxt, s.prv, s.vdir, s.convex,
                   s.n_verts if n_verts is None else n_verts, p.time_step, p.neighbor_dist,
                   max_neighbors, p.time_horizon, p.time_horizon_obst, new_vel)

    print(f"B={b} scenario={args.scenario} all_sensors={args.all_sensors} (us per env-step)")
    print(f"  full step            {_per_env_us(lambda: env.step(next(it)), args.reps, b):7.2f}")
    print(f"  observation          {_per_env_us(lambda: env._observe(mask), args.reps, b):7.2f}")
    print(f"  ORCA                 {_per_env_us(orca, args.reps, b):7.2f}")
    zero = np.zeros_like(s.n_verts)
    print(f"  ORCA, no obstacles   {_per_env_us(lambda: orca(zero), args.reps, b):7.2f}")
    print(f"  ORCA, no agents      {_per_env_us(lambda: orca(None, 0), args.reps, b):7.2f}")
    print(f"  dynamic humans/env   {s.compute[:, :-1].sum() / b:7.2f}")


if __name__ == "__main__":
    main()
