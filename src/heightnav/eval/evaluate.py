"""``heightnav eval``: a policy or checkpoint on held-out test seeds, per scenario.

Test seeds are ``TEST_SEED_BASE + seed_offset + k`` (k < episodes): disjoint from every
training run's seeds and from the validation seeds used during training (see
:mod:`heightnav.config`). Greedy actions for networks.
"""

from __future__ import annotations

import contextlib
import csv
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..config import scenario_names
from ..core.metrics import SEVERE_FALLBACKS, summarize
from ..extras import has_torch, is_torch_module, require_torch
from ..policies.episodes import run_episodes
from ..seeds import TEST_SEED_BASE, VALIDATION_SEED_BASE

# scenarios of the paper's Table II
TABLE_SCENARIOS = ("train", "less_crowded", "more_crowded", "less_constrained",
                   "more_constrained")
# the generalization table (issue 18): the paper's crowd, other human models, faster
# people, and recorded crowds (the ETH/UCY scenes; univ3 is kept out for training)
GENERALIZATION_SCENARIOS = ("train", "social_force_crowd", "fast_crowd", "replay_eth",
                            "replay_hotel", "replay_univ", "replay_zara1", "replay_zara2")
SCENARIO_GROUPS = {"all": TABLE_SCENARIOS, "generalization": GENERALIZATION_SCENARIOS}
EVAL_THREADS = 1
"""torch threads for evaluation: a batch of ~50 small networks gains little from more,
and with every core busy (a training beside it) OpenMP's waiting threads made 2 threads
40x slower than 1 on the 2-core dev machine (100 episodes: 3.5 s against 141 s)."""


@contextlib.contextmanager
def eval_threads(threads: int | None) -> Iterator[None]:
    """The block on ``threads`` torch threads (where torch is installed) and as many
    BLAS threads (the NumPy runtime's matrix products); None leaves both alone. With the
    cores busy, BLAS's own threads made a batch-50 HEIGHT step on the NumPy runtime 25x
    slower (140 ms against 5.5 ms; ``benchmarks/numpy_runtime.py``)."""
    if threads is None:
        yield
        return
    if int(threads) < 1:
        raise ValueError(f"threads={threads!r}: must be >= 1")
    from threadpoolctl import threadpool_limits

    with contextlib.ExitStack() as stack:
        if has_torch():
            from ..rl.hardware import torch_threads

            stack.enter_context(torch_threads(threads))
        stack.enter_context(threadpool_limits(limits=int(threads), user_api="blas"))
        yield


def _device(spec: str):
    """The torch device of ``spec``, or None without torch (where only the CPU exists)."""
    if has_torch():
        from ..rl.hardware import resolve_device

        return resolve_device(spec)
    if spec.strip().lower() not in ("auto", "cpu"):
        require_torch(f"device {spec!r}")
    return None


def scenario_list(text: str) -> list[str]:
    """Scenarios named by ``text``: a group ('all': Table II's five, 'generalization'),
    one scenario (a name or YAML path) or several, comma-separated."""
    if text in SCENARIO_GROUPS:
        return list(SCENARIO_GROUPS[text])
    names = [part.strip() for part in text.split(",")]
    if not all(names):
        raise ValueError(f"--scenario {text!r}: an empty name in the list")
    return names


def _build(policy: str, scenario: Any, runtime: str = "auto", overrides: Any = None):
    """(policy object, scenario config, label) for a registered name or a checkpoint
    (:func:`heightnav.policies.spec.resolve`)."""
    from ..policies.spec import resolve

    try:
        r = resolve(policy, scenario, overrides=overrides, runtime=runtime)
    except FileNotFoundError as err:
        raise FileNotFoundError(f"--policy {err}") from None
    return r.policy, r.scenario, r.label


# test seeds stay in [TEST_SEED_BASE, TEST_SEED_BASE + MAX_TEST_SEEDS): never a training
# or validation seed (heightnav.config)
MAX_TEST_SEEDS = 10**12


FALLBACK_LIMIT = 0.01
"""Largest share of a scenario's test episodes that may start from a severe placement
fallback (:data:`~heightnav.core.metrics.SEVERE_FALLBACKS`) before eval refuses to run
it without ``allow_fallbacks``: beyond it the numbers describe another world."""


def check_placements(cfg: Any, seeds: np.ndarray, allow: bool = False) -> dict[str, int]:
    """Generate the worlds of ``seeds`` (resets only, no step) and count the episodes
    whose generation fell back; more than :data:`FALLBACK_LIMIT` of them with a severe
    fallback is refused unless ``allow``. Returns fallback name -> episodes."""
    from ..sim.env import BatchedNavEnv
    from ..sim.state import FALLBACK_NAMES

    batch = int(min(len(seeds), 256))
    env = BatchedNavEnv(cfg, batch, autoreset=False)
    taken = np.zeros(len(FALLBACK_NAMES), np.int64)
    severe = 0
    cols = [FALLBACK_NAMES.index(k) for k in SEVERE_FALLBACKS]
    for start in range(0, len(seeds), batch):
        chunk = np.asarray(seeds[start:start + batch], np.int64)
        padded = np.concatenate([chunk, chunk[-1] + 1 + np.arange(batch - len(chunk))])
        env.reset(seeds=padded)
        fb = env.state.fallbacks[:len(chunk)] > 0
        taken += fb.sum(axis=0)
        severe += int(fb[:, cols].any(axis=1).sum())
    counts = {name: int(n) for name, n in zip(FALLBACK_NAMES, taken, strict=True) if n}
    if severe > FALLBACK_LIMIT * len(seeds) and not allow:
        kinds = ", ".join(f"{k} in {counts[k]}" for k in SEVERE_FALLBACKS if k in counts)
        raise ValueError(
            f"scenario {cfg.name!r}: {severe} of {len(seeds)} test episodes could not be "
            f"generated as written ({kinds}): its start/goal regions, obstacles or crowd "
            "do not fit the arena, so success would describe another world. Fix the "
            f"scenario, or pass --allow-fallbacks to evaluate it anyway (limit: "
            f"{FALLBACK_LIMIT:.0%} of the episodes)")
    return counts


def evaluate(policy: str, scenarios: list[str] | str = "train", episodes: int = 500,
             seed_offset: int = 0, num_envs: int = 50, progress: bool = True,
             on_scenario=None, device: str = "cpu",
             threads: int | None = EVAL_THREADS, allow_fallbacks: bool = False,
             runtime: str = "auto", overrides: list[str] | None = None,
             split: str = "test") -> dict[str, Any]:
    """Metrics per scenario plus per-episode records; ``on_scenario(results)`` is called
    after each finished scenario (e.g. to write partial results). ``device`` (cpu, cuda,
    auto) is where a network runs; planners and the simulator run on the CPU.
    ``threads``: torch threads while it runs (:data:`EVAL_THREADS`;
    None keeps torch's setting). Every scenario's worlds are generated first and one
    whose test episodes often fall back to a default placement is refused
    (:func:`check_placements`) unless ``allow_fallbacks``. ``runtime``: how a trained
    network runs (``policies.spec.RUNTIMES``: torch where installed, else NumPy).
    ``overrides``: scenario settings applied to every scenario (``"drift.moved_fraction=
    0.3"``), recorded in the results. ``split``: ``test`` seeds (the numbers to report)
    or ``validation`` seeds (those training validates on: for choosing), recorded too."""
    with eval_threads(threads):
        return _evaluate(policy, scenarios, episodes, seed_offset, num_envs, progress,
                         on_scenario, device, allow_fallbacks, runtime, overrides or [],
                         split)


SPLIT_BASES = {"test": TEST_SEED_BASE, "validation": VALIDATION_SEED_BASE}


def _evaluate(policy, scenarios, episodes, seed_offset, num_envs, progress, on_scenario,
              device, allow_fallbacks=False, runtime="auto", overrides=(),
              split="test") -> dict[str, Any]:
    dev = _device(device)
    if isinstance(scenarios, str):
        scenarios = scenario_list(scenarios)
    if episodes < 1:
        raise ValueError(f"--episodes {episodes}: must be >= 1")
    if seed_offset < 0 or seed_offset + episodes > MAX_TEST_SEEDS:
        raise ValueError(f"--seed-offset {seed_offset}: test seeds must stay in "
                         f"[0, {MAX_TEST_SEEDS}) past TEST_SEED_BASE, away from training "
                         "and validation seeds")
    if split not in SPLIT_BASES:
        raise ValueError(f"split {split!r}: one of {', '.join(SPLIT_BASES)}")
    seeds = SPLIT_BASES[split] + int(seed_offset) + np.arange(episodes)
    results: dict[str, Any] = {"policy": policy, "episodes_per_scenario": episodes,
                               "seed_offset": seed_offset, "scenarios": {}}
    if overrides:
        results["overrides"] = list(overrides)
    if split != "test":
        results["split"] = split
    for name in scenarios:
        if name not in scenario_names() and not Path(name).exists():
            raise FileNotFoundError(f"scenario {name!r}: not shipped and no such file")
    built = {}
    for name in scenarios:  # every scenario's worlds checked before any episode runs
        built[name] = _build(policy, name, runtime, list(overrides) or None)
        check_placements(built[name][1], seeds, allow_fallbacks)
    for name in scenarios:
        pol, cfg, label = built.pop(name)
        if dev is not None and is_torch_module(pol):
            pol = pol.to(dev)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=episodes, desc=f"{name}", unit="ep", leave=False)
        tick = bar.update if bar is not None else None
        records = run_episodes(pol, cfg, seeds, num_envs=num_envs,
                               on_episode=(lambda _record, tick=tick: tick(1)) if tick else None,
                               allow_interrupt=True)
        if bar is not None:
            bar.close()
        if len(records) < episodes:
            results["interrupted"] = True
        summary = summarize(records)
        summary["label"] = label
        summary["records"] = records
        results["scenarios"][name] = summary
        if on_scenario is not None:
            on_scenario(results)
        if results.get("interrupted"):
            break
    return results


def training_worlds(checkpoint: str | Path) -> list[tuple[Any, float]]:
    """(scenario, share of the envs) of each world a checkpoint's run trained in: its
    scenario, and those of its ``mix`` with the run's overrides and the network's
    sensors."""
    from ..core.checkpoint import load_checkpoint
    from ..policies import sensor_override_args
    from ..policies.spec import network_from_checkpoint
    from ..rl.config import load_train_config

    data = load_checkpoint(checkpoint)
    main = network_from_checkpoint(data, checkpoint)[1]
    cfg = load_train_config(data["config"])
    worlds = cfg.mix_worlds(sensor_override_args(cfg.policy))
    return [(main, 1.0 - sum(share for _, share in worlds)), *worlds]


def select_checkpoint(run_dir: str | Path, last: int = 5, metric: str = "success",
                      episodes: int = 200, scenario: Any = None, num_envs: int = 50,
                      progress: bool = True, threads: int | None = EVAL_THREADS
                      ) -> tuple[Path, list[dict[str, Any]]]:
    """The best of the last ``last`` numbered checkpoints of a run (the paper's
    protocol), judged on validation seeds (never the test seeds, so the reported test
    numbers stay unbiased) of ``scenario``, by default the run's own training worlds (a
    run with a ``mix``: the share-weighted mean over its worlds, as trained).
    ``metric``: success (highest success rate) or return. ``threads`` as in
    :func:`evaluate`."""
    with eval_threads(threads):
        return _select_checkpoint(run_dir, last, metric, episodes, scenario, num_envs,
                                  progress)


def _select_checkpoint(run_dir, last, metric, episodes, scenario, num_envs, progress
                       ) -> tuple[Path, list[dict[str, Any]]]:
    from ..seeds import VALIDATION_SEED_BASE

    folder = Path(run_dir)
    folder = folder / "checkpoints" if (folder / "checkpoints").is_dir() else folder
    candidates = sorted(folder.glob("update_*.pt"))[-last:]
    if not candidates:
        raise FileNotFoundError(f"--checkpoints {run_dir}: no update_*.pt checkpoints")
    if metric not in ("success", "return"):
        raise ValueError(f"--select {metric!r}: use 'success' or 'return'")
    key = "success_rate" if metric == "success" else "mean_return"
    seeds = VALIDATION_SEED_BASE + 500_000 + np.arange(episodes)
    scores = []
    worlds = training_worlds(candidates[-1]) if scenario is None else [(scenario, 1.0)]
    for path in candidates:
        row: dict[str, Any] = {"checkpoint": str(path), key: 0.0}
        for world, share in worlds:
            pol, cfg, _ = _build(str(path), world)
            summary = summarize(run_episodes(pol, cfg, seeds, num_envs=num_envs,
                                             shortest_paths=False))
            row[key] += share * summary[key]
            if len(worlds) > 1:
                row[f"{cfg.name}:{key}"] = summary[key]
        scores.append(row)
        if progress:
            each = "".join(f", {k.split(':')[0]} {v:.3f}" for k, v in row.items() if ":" in k)
            print(f"  {path.name}: {key} {row[key]:.3f}{each} on {episodes} validation "
                  "episodes" + (" per world" if len(worlds) > 1 else ""))
    best = max(range(len(scores)), key=lambda i: (scores[i][key], i))
    return candidates[best], scores


def write_results(results: dict[str, Any], json_path: str | None, csv_path: str | None) -> None:
    if json_path:
        # atomic: a reader (or a crash mid-write) never sees half a file
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(results, indent=1, default=float))
        tmp.replace(path)
    if csv_path:
        Path(csv_path).parent.mkdir(parents=True, exist_ok=True)
        with open(csv_path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["scenario", "seed", "outcome", "steps", "nav_time", "path_length",
                        "return", "min_human_dist"])
            for name, s in results["scenarios"].items():
                for r in s["records"]:
                    w.writerow([name, r["seed"], r["outcome"], r["steps"], r["nav_time"],
                                r["path_length"], r["return"], r["min_human_dist"]])


def format_summary(results: dict[str, Any]) -> str:
    lines = [f"{'scenario':18s} {'success':>8s} {'collision':>9s} {'human':>6s} {'fault':>6s} "
             f"{'hit':>6s} {'obst':>6s} {'wall':>6s} {'timeout':>8s} {'nav time':>9s} "
             f"{'path':>6s}"]
    for name, s in results["scenarios"].items():
        lines.append(
            f"{name:18s} {s['success_rate']:8.3f} {s['collision_rate']:9.3f} "
            f"{s['human_collision_rate']:6.3f} {s.get('at_fault_collision_rate', np.nan):6.3f} "
            f"{s.get('hit_collision_rate', np.nan):6.3f} {s['obstacle_collision_rate']:6.3f} "
            f"{s['wall_collision_rate']:6.3f} {s['timeout_rate']:8.3f} {s['nav_time']:9.2f} "
            f"{s['path_length']:6.2f}")
    for name, s in results["scenarios"].items():
        severe = {k: n for k, n in (s.get("fallback_episodes") or {}).items()
                  if k in SEVERE_FALLBACKS}
        if severe:
            lines.append(f"warning: {name}: episodes generated with a fallback placement: "
                         + ", ".join(f"{k} {n} of {s['episodes']}" for k, n in severe.items()))
    return "\n".join(lines)
