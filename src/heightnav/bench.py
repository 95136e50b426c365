"""``heightnav bench``: throughput measurements (printed, never asserted in tests)."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

ALL_SENSORS = {
    "sensors.lidar_with_humans": True,
    "sensors.obstacle_circles": True,
    "sensors.obstacle_edges": True,
    "sensors.occupancy_grid": True,
}


def time_sim(scenario: str, batch: int, env_steps: int, seed: int = 0,
             all_sensors: bool = True) -> float:
    """Env-steps per second of BatchedNavEnv at batch size ``batch`` (random actions,
    autoreset included; the first steps, which compile or load kernels, are not timed)."""
    from .sim.env import BatchedNavEnv

    env = BatchedNavEnv(scenario, num_envs=batch, overrides=ALL_SENSORS if all_sensors else None)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n_batch_steps = max(20, env_steps // batch)
    actions = rng.integers(0, 9, size=(n_batch_steps + 10, batch))
    for k in range(10):
        env.step(actions[k])
    t0 = time.perf_counter()
    for k in range(n_batch_steps):
        env.step(actions[10 + k])
    return n_batch_steps * batch / (time.perf_counter() - t0)


def _reference_module():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "reference_style.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location("heightnav_reference_style", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def bench_sim(scenario: str, batch_sizes: list[int], env_steps: int, reference: bool = True,
              reference_steps: int = 300) -> dict[str, float]:
    from .sim.env import BatchedNavEnv

    print(f"heightnav bench sim: scenario {scenario!r}, all sensors on, random actions, "
          "one process, numba kernels single-threaded")
    results: dict[str, float] = {}
    for b in batch_sizes:
        sps = time_sim(scenario, b, env_steps)
        results[f"B={b}"] = sps
        print(f"  B={b:<4d} {sps:12,.0f} env-steps/s   ({1e6 / sps:7.1f} us per env-step)")
        sys.stdout.flush()
    if reference:
        mod = _reference_module()
        missing = [m for m in ("pyrvo", "pybullet") if importlib.util.find_spec(m) is None]
        if mod is None or missing:
            print("  reference-style stepping skipped: needs the repository's benchmarks/ "
                  f"and {', '.join(missing) or 'nothing else'} installed")
            return results
        env = BatchedNavEnv(scenario, num_envs=1)
        sec = mod.ReferenceStyleEnv(env).run(reference_steps)
        ref_sps = 1.0 / sec
        results["reference_style"] = ref_sps
        print(f"  reference-style (one pyrvo simulator per human + 2 PyBullet rayTestBatch): "
              f"{ref_sps:,.0f} env-steps/s ({sec * 1e3:.2f} ms per env-step)")
        for b in batch_sizes:
            print(f"  ratio B={b}: {results[f'B={b}'] / ref_sps:,.0f}x")
    return results
