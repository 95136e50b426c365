"""Time to quality: how long a training recipe takes to reach a validation success rate.

    python benchmarks/train_to_quality.py OUT --recipe height_2026-12 --recipe height \
        --seeds 0 1 [--eval-every-steps 1e6] [--eval-episodes 200] [--only-train NAME]

For each recipe (a shipped training config's name or a YAML path) and seed it trains a
run in ``OUT/<recipe>-seed<k>/`` (``heightnav train``; an existing folder is resumed, so
the benchmark goes on after an interruption) with greedy validation episodes on the
same fixed validation seeds at a fixed interval of env steps (never test seeds), then
reports per recipe:

  (a) env steps to first reach 0.80 and 0.85 validation success (the 2-point moving
      average of the evaluations), median over the seeds;
  (b) the same in wall seconds: those steps x the recipe's seconds per env step, measured
      side by side with every other recipe in this run (``--speed-rounds`` alternating
      rounds of ``heightnav.bench.time_train``, each in a fresh process), so that a busy
      machine slows every recipe alike and decides nothing;
  (c) the final validation success at the recipe's budget (its own ``total_steps``: the
      learning-rate schedule anneals over it, so it is part of the recipe and is never
      overridden here);
  (d) env steps per second.

Writes ``OUT/curves.csv`` (recipe, seed, env steps, estimated wall seconds, success),
``OUT/summary.md`` and ``OUT/success_vs_wall_time.png``. The learning runs use every
core (the trainer's own default); run nothing else beside them if their own wall time
matters to you. The estimate in (b) does not depend on it.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import subprocess
import sys
from pathlib import Path

THRESHOLDS = (0.80, 0.85)


def steps_to_reach(points: list[tuple[int, float]], threshold: float,
                   window: int = 2) -> int | None:
    """The env steps of the first evaluation at which the moving average of the last
    ``window`` success rates reaches ``threshold`` (None if it never does). ``points``:
    (env steps, success rate), in training order."""
    rates: list[float] = []
    for steps, rate in points:
        rates.append(rate)
        if len(rates) >= window and sum(rates[-window:]) / window >= threshold:
            return steps
    return None


def read_eval_curve(run: Path) -> list[tuple[int, float]]:
    """(env steps, greedy validation success) of a run's eval.csv."""
    path = run / "eval.csv"
    if not path.exists():
        return []
    with open(path) as f:
        return [(int(float(r["timesteps"])), float(r["success_rate"]))
                for r in csv.DictReader(f) if r.get("success_rate") not in (None, "")]


def _recipe_name(recipe: str) -> str:
    return Path(recipe).stem


def measure_speed(recipes: list[str], rounds: int, updates: int) -> dict[str, float]:
    """Env steps per second of each recipe's trainer, median of ``rounds`` alternating
    rounds (recipe A, B, A, B, ...), each a fresh process: side by side, one run."""
    from heightnav.bench import _isolated, time_train
    from heightnav.config import read_yaml_mapping
    from heightnav.rl.config import train_config_path

    data = {r: read_yaml_mapping(train_config_path(r), "training config") for r in recipes}
    fps: dict[str, list[float]] = {r: [] for r in recipes}
    for k in range(rounds):
        for r in recipes:
            fps[r].append(_isolated(time_train, data[r], updates)["fps"])
            print(f"  speed round {k + 1}/{rounds}: {_recipe_name(r)} {fps[r][-1]:,.0f} "
                  "env-steps/s", flush=True)
    return {r: statistics.median(v) for r, v in fps.items()}


def parse_fps(items: list[str], recipes: list[str], parser: argparse.ArgumentParser
              ) -> dict[str, float]:
    """``--fps RECIPE=N`` values by recipe (a recipe of this run, N > 0)."""
    out: dict[str, float] = {}
    for item in items:
        name, _, value = item.partition("=")
        match = [r for r in recipes if r == name or _recipe_name(r) == name]
        try:
            speed = float(value)
        except ValueError:
            speed = -1.0
        if not match or speed <= 0:
            parser.error(f"--fps {item}: expected RECIPE=STEPS_PER_S with RECIPE one of "
                         f"{', '.join(map(_recipe_name, recipes))} and a speed > 0")
        out[match[0]] = speed
    return out


def recipe_budget(recipe: str) -> int:
    """The recipe's own training budget (env steps): its learning-rate schedule's end."""
    from heightnav.rl.config import load_train_config

    return load_train_config(recipe).total_steps


def train_run(recipe: str, seed: int, out: Path, eval_every_steps: int,
              eval_episodes: int) -> Path:
    """Train (or resume) one run of the benchmark to the recipe's own budget; returns its
    folder."""
    from heightnav.rl.config import load_train_config

    run = out / f"{_recipe_name(recipe)}-seed{seed}"
    cfg = load_train_config(recipe, [f"seed={seed}"])
    batch = cfg.num_envs * cfg.rollout_steps
    every = max(1, round(eval_every_steps / batch))  # the same env-step interval
    base = [sys.executable, "-m", "heightnav.cli", "train", "--no-progress"]
    sets = [f"eval_every={every}", f"eval_episodes={eval_episodes}"]
    if (run / "checkpoints" / "latest.pt").exists():
        cmd = [*base, "--resume", str(run)]
    else:
        cmd = [*base, "--config", recipe, "--out", str(run), "--set", f"seed={seed}", *sets]
    print(f"  {run.name}: {' '.join(cmd[2:])}", flush=True)
    subprocess.run(cmd, check=True)
    return run


def summarize(curves: dict[str, dict[int, list[tuple[int, float]]]],
              fps: dict[str, float], budgets: dict[str, int]) -> str:
    """The summary table: per recipe, median over seeds of steps and wall seconds to each
    threshold, final success, env steps per second."""
    head = ["recipe", "seeds", "budget", *(f"steps to {t:.2f}" for t in THRESHOLDS),
            *(f"wall s to {t:.2f}" for t in THRESHOLDS), "final success", "env-steps/s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for recipe, by_seed in curves.items():
        cells = [_recipe_name(recipe), str(len(by_seed)), f"{budgets[recipe] / 1e6:.0f}M"]
        if not by_seed:
            lines.append("| " + " | ".join(cells + ["not run"] * (len(head) - 4)
                                           + [f"{fps[recipe]:,.0f}"]) + " |")
            continue
        reach = {t: [steps_to_reach(c, t) for c in by_seed.values()] for t in THRESHOLDS}
        for t in THRESHOLDS:
            got = reach[t]
            cells.append(_median_text(got, lambda s: f"{s / 1e6:.1f}M"))
        for t in THRESHOLDS:
            cells.append(_median_text([None if s is None else s / fps[recipe]
                                       for s in reach[t]], lambda s: f"{s:,.0f}"))
        finals = [c[-1][1] for c in by_seed.values() if c]
        cells.append(f"{statistics.median(finals):.3f}" if finals else "-")
        cells.append(f"{fps[recipe]:,.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + ("\n\nMedian over seeds; a seed that never reaches a "
                               "threshold within its recipe's budget counts as beyond it "
                               "(the median is then '>budget' when half or more do not).\n")


def _median_text(values: list[float | None], fmt) -> str:
    """Median with non-reaching seeds ordered last (infinite)."""
    ordered = sorted(math.inf if v is None else v for v in values)
    mid = statistics.median(ordered)
    return ">budget" if math.isinf(mid) else fmt(mid)


def plot(curves, fps, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, (recipe, by_seed) in enumerate(curves.items()):
        for j, (_seed, pts) in enumerate(sorted(by_seed.items())):
            if pts:
                ax.plot([s / fps[recipe] / 3600 for s, _ in pts], [r for _, r in pts],
                        color=f"C{k}", alpha=0.9, label=_recipe_name(recipe) if j == 0 else None)
    for t in THRESHOLDS:
        ax.axhline(t, color="grey", lw=0.7, ls="--")
    ax.set_xlabel("wall time (h, from the side-by-side speed)")
    ax.set_ylabel("greedy validation success")
    ax.set_ylim(-0.02, 1.02)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("out", type=Path, help="folder of the runs and the report")
    p.add_argument("--recipe", action="append", required=True,
                   help="a shipped training config's name or a YAML path (repeat)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--only-train", default=None, metavar="RUN",
                   help="train (or resume) only this run (e.g. height-seed0) and stop: "
                        "a long benchmark in parts, one run per call")
    p.add_argument("--eval-every-steps", type=float, default=1e6)
    p.add_argument("--eval-episodes", type=int, default=200,
                   help="validation episodes per evaluation (fixed validation seeds)")
    p.add_argument("--speed-rounds", type=int, default=3)
    p.add_argument("--speed-updates", type=int, default=8)
    p.add_argument("--skip-training", action="store_true",
                   help="report from the runs already in OUT")
    p.add_argument("--fps", action="append", default=[], metavar="RECIPE=STEPS_PER_S",
                   help="take this recipe's env-steps/s from an earlier side-by-side "
                        "measurement instead of measuring it now (say so with the result: "
                        "e.g. when this machine is busy)")
    args = p.parse_args(argv)
    if len(args.seeds) < 2 or args.eval_episodes < 200:
        p.error("a time-to-quality result needs >= 2 seeds and >= 200 validation episodes")
    args.out.mkdir(parents=True, exist_ok=True)
    budgets = {r: recipe_budget(r) for r in args.recipe}
    if args.only_train:
        runs = {f"{_recipe_name(r)}-seed{k}": (r, k) for r in args.recipe for k in args.seeds}
        if args.only_train not in runs:
            p.error(f"--only-train {args.only_train}: not one of {', '.join(runs)}")
        train_run(*runs[args.only_train], args.out, int(args.eval_every_steps),
                  args.eval_episodes)
        return 0
    given = parse_fps(args.fps, args.recipe, p)
    print("speed, side by side:", flush=True)
    fps = {**measure_speed([r for r in args.recipe if r not in given], args.speed_rounds,
                           args.speed_updates), **given}
    curves: dict[str, dict[int, list[tuple[int, float]]]] = {}
    for recipe in args.recipe:
        curves[recipe] = {}
        for seed in args.seeds:
            run = args.out / f"{_recipe_name(recipe)}-seed{seed}"
            if not args.skip_training:
                run = train_run(recipe, seed, args.out, int(args.eval_every_steps),
                                args.eval_episodes)
            if (run / "eval.csv").exists():  # --skip-training: the runs there are
                curves[recipe][seed] = read_eval_curve(run)
    with open(args.out / "curves.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["recipe", "seed", "timesteps", "wall_s_estimate", "success_rate"])
        for recipe, by_seed in curves.items():
            for seed, pts in by_seed.items():
                for steps, rate in pts:
                    w.writerow([_recipe_name(recipe), seed, steps,
                                f"{steps / fps[recipe]:.1f}", rate])
    table = summarize(curves, fps, budgets)
    (args.out / "summary.md").write_text(table)
    plot(curves, fps, args.out / "success_vs_wall_time.png")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
