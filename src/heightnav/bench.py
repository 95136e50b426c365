"""``heightnav bench``: throughput measurements (printed, never asserted in tests)."""

from __future__ import annotations

import importlib.util
import sys
import time

import numpy as np

from .sim.actions import N_ACTIONS

ALL_SENSORS = {
    "sensors.lidar_with_humans": True,
    "sensors.obstacle_circles": True,
    "sensors.obstacle_edges": True,
    "sensors.obstacle_vertices": True,
    "sensors.occupancy_grid": True,
}


def time_sim(scenario: str, batch: int, env_steps: int, seed: int = 0,
             all_sensors: bool = True) -> float:
    """Env-steps per second of BatchedNavEnv at batch size ``batch`` (random actions,
    autoreset included). The first 100 batch steps are not timed: they load the compiled
    kernels and pass the start-up burst (every env starts an episode at once, and random
    actions end many within a few dozen steps), so the timing is the steady state of
    training, resets included."""
    from .sim.env import BatchedNavEnv

    env = BatchedNavEnv(scenario, num_envs=batch, overrides=ALL_SENSORS if all_sensors else None)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n_batch_steps = max(20, env_steps // batch)
    warmup = 100
    actions = rng.integers(0, N_ACTIONS, size=(n_batch_steps + warmup, batch))
    for k in range(warmup):
        env.step(actions[k])
    t0 = time.perf_counter()
    for k in range(n_batch_steps):
        env.step(actions[warmup + k])
    return n_batch_steps * batch / (time.perf_counter() - t0)


def _isolated(fn, *args):
    """``fn(*args)`` in a fresh process: a measurement must not inherit the allocator
    state of the previous one (after a B=1 loop, glibc returns the per-step observation
    copies of a large batch to the OS and faults them back in: B=64 measured 10% slower
    in the same process)."""
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def bench_sim(scenario: str, batch_sizes: list[int], env_steps: int, reference: bool = True,
              reference_steps: int = 300) -> dict[str, float]:
    from .sim.env import BatchedNavEnv

    print(f"heightnav bench sim: scenario {scenario!r}, all sensors on, random actions, "
          "each batch size in a fresh process, numba kernels single-threaded")
    results: dict[str, float] = {}
    for b in batch_sizes:
        sps = _isolated(time_sim, scenario, b, env_steps)
        results[f"B={b}"] = sps
        print(f"  B={b:<4d} {sps:12,.0f} env-steps/s   ({1e6 / sps:7.1f} us per env-step)")
        sys.stdout.flush()
    if reference:
        missing = [m for m in ("pyrvo", "pybullet") if importlib.util.find_spec(m) is None]
        if missing:
            print(f"  reference-style stepping skipped: needs {', '.join(missing)} "
                  "(pip install 'heightnav[bench]' pyrvo)")
            return results
        from . import bench_reference as mod

        env = BatchedNavEnv(scenario, num_envs=1)
        sec = mod.ReferenceStyleEnv(env).run(reference_steps)
        ref_sps = 1.0 / sec
        results["reference_style"] = ref_sps
        print(f"  reference-style (one pyrvo simulator per human + 2 PyBullet rayTestBatch): "
              f"{ref_sps:,.0f} env-steps/s ({sec * 1e3:.2f} ms per env-step)")
        for b in batch_sizes:
            print(f"  ratio B={b}: {results[f'B={b}'] / ref_sps:,.0f}x")
    return results


def policy_inputs(net, scenario: str, batch: int, seed: int = 0) -> dict:
    """A real batch of observations for ``net`` (every sensor on, and the A* waypoints /
    pure-pursuit sub-goal the planners make for the networks that read them)."""
    import torch

    from .policies.astar import PlannerObservations
    from .sim.env import BatchedNavEnv

    env = BatchedNavEnv(scenario, num_envs=batch, overrides={**ALL_SENSORS})
    obs, _ = PlannerObservations.for_policy(env, net).reset(seed=seed)
    return {k: torch.from_numpy(np.ascontiguousarray(obs[k])) for k in net.obs_keys}


def time_forward(net, obs: dict, repeats: int) -> float:
    """Median seconds of one recurrent step (no grad) over ``repeats`` calls."""
    import torch

    batch = next(iter(obs.values())).shape[0]
    state = net.initial_state(batch)
    start = torch.zeros(batch, dtype=torch.bool)
    times = []
    with torch.no_grad():
        for _ in range(5):
            net(obs, state, start)
        for _ in range(repeats):
            t0 = time.perf_counter()
            net(obs, state, start)
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_policy(scenario: str = "train", batch_sizes: list[int] | None = None,
                 names: list[str] | None = None, repeats: int = 200) -> dict[str, dict]:
    """Per network: parameters, batch-1 forward on one thread, batched forwards."""
    import torch

    from .policies import NETWORKS, make

    batch_sizes = batch_sizes or [1, 64, 256]
    threads = torch.get_num_threads()
    variants = [(n, n, {}) for n in (names or NETWORKS)]
    if names is None:
        variants.insert(1, ("height (configs/height.yaml)", "height", _tuned_kwargs()))
    print(f"heightnav bench policy: scenario {scenario!r}, median of {repeats} forwards "
          f"(one recurrent step, no grad); batch 1 on 1 thread, larger batches on {threads}")
    header = f"  {'network':30s} {'params':>9s}" + "".join(
        f" {'B=' + str(b) + ' ms':>11s}" for b in batch_sizes)
    print(header)
    results: dict[str, dict] = {}
    for label, name, kw in variants:
        torch.manual_seed(0)
        net = make(name, scenario=scenario, **kw).eval()
        row = {"params": net.num_parameters()}
        for b in batch_sizes:
            obs = policy_inputs(net, scenario, b)
            torch.set_num_threads(1 if b == 1 else threads)
            row[f"B={b}"] = time_forward(net, obs, repeats if b <= 64 else max(20, repeats // 5))
        torch.set_num_threads(threads)
        results[label] = row
        print(f"  {label:30s} {row['params']:9,d}" + "".join(
            f" {row[f'B={b}'] * 1e3:11.3f}" for b in batch_sizes))
        sys.stdout.flush()
    # the exported runtime (heightnav.policies.numpy_height) that a robot runs at batch 1
    import tempfile

    from .policies.numpy_height import NumpyHeightPolicy, export_height

    torch.set_num_threads(1)
    for label, kw in (("height", {}), ("height (configs/height.yaml)", _tuned_kwargs())):
        torch.manual_seed(0)
        net = make("height", scenario=scenario, **kw).eval()
        with tempfile.TemporaryDirectory() as tmp:
            pol = NumpyHeightPolicy.load(export_height(net, f"{tmp}/policy.npz"))
        obs = {k: v.numpy() for k, v in policy_inputs(net, scenario, 1).items()}
        state = pol.initial_state(1)
        for _ in range(20):
            pol.step(obs, state)
        times = []
        for _ in range(repeats * 2):
            t0 = time.perf_counter()
            pol.step(obs, state)
            times.append(time.perf_counter() - t0)
        ms = float(np.median(times)) * 1e3
        results[f"{label} exported"] = {"params": net.num_parameters(), "B=1": ms / 1e3}
        print(f"  {label + ' exported':30s} {net.num_parameters():9,d} {ms:11.3f}   "
              "(NumPy/numba runtime, actor only)")
    torch.set_num_threads(threads)
    print("  reference HEIGHT: ~479k parameters, 2.4 ms per step (paper Table VI, with a GPU)")
    return results


def bench_planners(scenario: str = "train", batch: int = 64, steps: int = 200,
                   names: list[str] | None = None) -> dict[str, float]:
    """Median planner cost per env-step (the planner call only) at batch ``batch``."""
    from .policies import PLANNERS
    from .policies.spec import resolve

    names = names or [n for n in PLANNERS if n != "goal_seeker"]
    print(f"heightnav bench planners: scenario {scenario!r}, B={batch}, median over {steps} "
          "batch steps of the planner call (simulator step not included)")
    results = {}
    for name in names:
        resolved = resolve(name, scenario, num_envs=batch, autoreset=True)
        env, planner = resolved.env, resolved.policy
        obs, _ = env.reset(seed=0)
        times = []
        for k in range(steps + 5):
            t0 = time.perf_counter()
            actions = planner(obs)
            if k >= 5:
                times.append(time.perf_counter() - t0)
            obs, *_ = env.step(actions)
        us = float(np.median(times)) / batch * 1e6
        results[name] = us
        print(f"  {name:14s} {us:9.1f} us per env-step")
        sys.stdout.flush()
    return results


def _tuned_train() -> dict:
    """configs/height.yaml (the shipped HEIGHT's run), from the package: it is there in
    an installed wheel too."""
    from .config import read_yaml_mapping
    from .rl.config import train_config_path

    return read_yaml_mapping(train_config_path("height"), "training config")


def _tuned_kwargs() -> dict:
    """The shipped HEIGHT's network sizes (half the paper's width)."""
    return dict(_tuned_train()["policy_kwargs"])


# what the trainer of 94a2075 and before did: one process, torch's threads, fp32
SINGLE_PROCESS = {"workers": 1, "bf16": "off", "torch_threads": 0}


def time_train(data: dict, updates: int, warmup: int = 2) -> dict[str, float]:
    """End-to-end env-steps/s of ``updates`` PPO updates after ``warmup`` ones, and the
    split of rank 0's time per env-step (simulator, rollout forwards, PPO update, rest).
    In a data-parallel run the ranks move in lock step, so rank 0's time is the run's."""
    import csv
    import tempfile

    import torch

    from .rl.config import load_train_config
    from .rl.trainer import Trainer

    cfg = load_train_config({**data, "eval_every": 0, "checkpoint_every": 10**6,
                             "total_steps": 10**9})
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, tmp, progress=False)
        parts = {"sim": 0.0, "forward": 0.0}
        marks: list[dict[str, float]] = []
        env_step, net_call, update_call = trainer.env.step, trainer.net.forward, trainer.ppo.update

        def timed_step(*a, **k):
            t0 = time.perf_counter()
            out = env_step(*a, **k)
            parts["sim"] += time.perf_counter() - t0
            return out

        def timed_forward(*a, **k):
            t0 = time.perf_counter()
            out = net_call(*a, **k)
            if not torch.is_grad_enabled():
                parts["forward"] += time.perf_counter() - t0
            return out

        def marked_update(*a, **k):
            marks.append(dict(parts))  # the rollout's parts, before the update
            return update_call(*a, **k)

        trainer.env.step, trainer.net.forward = timed_step, timed_forward
        trainer.ppo.update = marked_update
        trainer.train(max_updates=warmup + updates)
        rows = list(csv.DictReader(open(f"{tmp}/progress.csv")))[warmup:]
        workers, bf16, threads = trainer.workers, trainer.bf16, torch.get_num_threads()
    steps = updates * trainer.batch_steps
    roll = sum(float(r["rollout_s"]) for r in rows)
    upd = sum(float(r["update_s"]) for r in rows)
    sim = marks[-1]["sim"] - marks[warmup - 1]["sim"] if warmup else marks[-1]["sim"]
    fwd = marks[-1]["forward"] - marks[warmup - 1]["forward"] if warmup else \
        marks[-1]["forward"]
    # marks[-1] is taken before the last update, after its rollout: all measured rollouts.
    # Wall time per env-step of the run (the ranks work in parallel)
    total = roll + upd
    return {"fps": steps / total, "workers": workers, "bf16": bf16, "threads": threads,
            "sim_us": sim / steps * 1e6, "forward_us": fwd / steps * 1e6,
            "update_us": upd / steps * 1e6,
            "other_us": (roll - sim - fwd) / steps * 1e6}


def bench_train(config: str | None = None, updates: int = 8, sizes: tuple[str, ...] = (
        "tuned", "reference")) -> dict[str, dict[str, float]]:
    """``heightnav bench train``: the trainer as it runs by default (workers, bf16 and
    threads chosen on this machine) against the single-process fp32 trainer of earlier
    releases, measured in the same run, at the tuned and at the reference network sizes.
    Each measurement runs in a fresh process."""
    from .config import read_yaml_mapping
    from .rl.config import train_config_path

    base = _tuned_train() if config is None else \
        read_yaml_mapping(train_config_path(config), "training config")
    print(f"heightnav bench train: {config or 'configs/height.yaml settings'}; "
          f"{updates} updates of {base.get('num_envs', 64) * base.get('rollout_steps', 32)} "
          "env-steps after 2 warm-up updates; each in a fresh process")
    results: dict[str, dict[str, float]] = {}
    for size in sizes:
        data = dict(base)
        if size == "reference":
            data["policy_kwargs"] = {}  # the network's defaults are the paper's sizes
        for label, extra in (("single process fp32", SINGLE_PROCESS), ("default", {})):
            r = _isolated(time_train, {**data, **extra}, updates)
            results[f"{size} {label}"] = r
            print(f"  {size:9s} {label:20s} {r['fps']:9,.0f} env-steps/s  (workers {r['workers']},"
                  f" bf16 {'on' if r['bf16'] else 'off'}, {r['threads']} threads)  per env-step:"
                  f" sim {r['sim_us']:.1f} us, rollout forward {r['forward_us']:.1f}, update "
                  f"{r['update_us']:.1f}, rest {r['other_us']:.1f}")
            sys.stdout.flush()
        ratio = results[f"{size} default"]["fps"] / results[f"{size} single process fp32"]["fps"]
        results[f"{size} ratio"] = {"fps": ratio}
        print(f"  {size:9s} default / single process fp32: {ratio:.2f}x")
    return results
