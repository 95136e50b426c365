"""Ship a finished training run as a named model: weights-only checkpoint, model card,
curves.

``heightnav sweep OUT --ship TRIAL --as NAME`` (or :func:`ship_run` on any run folder)
writes ``MODELS/NAME/``:

- ``README.md``, the model card: network and size, the training settings and command,
  steps, wall time, the end-of-training rates and, when the run has been evaluated
  (``eval.json`` in the run folder, as the sweep writes it), the test table;
- ``learning_curve.png`` and ``run/`` (config, scenario, ``progress.csv``, ``eval.csv``,
  the test records gzipped), enough to re-plot and to compare runs;

and the weights-only copy of the run's final checkpoint (``MODELS/NAME/NAME.npz``, or
``--weights PATH``, e.g. the package's ``src/heightnav/models/NAME.npz`` so that
``--policy NAME`` finds it). The final checkpoint, not a selected one: the sweep
evaluates every trial that way, so every row of its table follows one rule.
"""

from __future__ import annotations

import csv
import gzip
import json
import math
import re
import shutil
import sys
from pathlib import Path
from typing import Any

import yaml

from .modelfile import SUFFIX

RUN_FILES = ("config.yaml", "scenario.yaml", "progress.csv", "eval.csv")
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")


class ShipError(ValueError):
    """A run that cannot be shipped (unfinished, missing files, bad name)."""


def ship_run(run_dir: str | Path, name: str, models_dir: str | Path = "models",
             weights: str | Path | None = None, command: str | None = None,
             title: str | None = None, overwrite: bool = False) -> Path:
    """Write the model folder of the finished run ``run_dir`` as ``name``; returns it.
    ``command`` is the card's training command (default: ``heightnav train`` with the
    run's config). An existing card or weights file is refused unless ``overwrite``."""
    from .core.checkpoint import load_checkpoint, write_model_file
    from .eval.plots import plot_learning_curve

    run_dir = Path(run_dir)
    if not NAME_PATTERN.fullmatch(name):
        raise ShipError(f"model name {name!r}: lower-case letters, digits and _ only, "
                        "starting with a letter (it becomes --policy NAME)")
    latest = run_dir / "checkpoints" / "latest.pt"
    if not latest.exists():
        raise ShipError(f"{run_dir}: no checkpoints/latest.pt (not a training run folder)")
    ckpt = load_checkpoint(latest)
    cfg, counters = ckpt["config"], ckpt.get("counters", {})
    steps, total = int(counters.get("global_step", 0)), int(cfg.get("total_steps", 0))
    if steps < total:
        raise ShipError(f"{run_dir}: unfinished ({steps:,} of {total:,} env steps); "
                        "resume it first")
    missing = [f for f in RUN_FILES[:3] if not (run_dir / f).exists()]
    if missing:
        raise ShipError(f"{run_dir}: missing {', '.join(missing)}")

    dest = Path(models_dir) / name
    weights_path = Path(weights) if weights is not None else dest / f"{name}{SUFFIX}"
    taken = [str(p) for p in (dest / "README.md", weights_path) if p.exists()]
    if taken and not overwrite:
        raise ShipError(f"{', '.join(taken)} exist(s): a shipped model is never replaced "
                        "silently (--force replaces it)")
    (dest / "run").mkdir(parents=True, exist_ok=True)
    weights_path.parent.mkdir(parents=True, exist_ok=True)
    write_model_file(latest, weights_path)
    for f in RUN_FILES:
        if (run_dir / f).exists():
            shutil.copy2(run_dir / f, dest / "run" / f)
    test = None
    if (run_dir / "eval.json").exists():
        raw = (run_dir / "eval.json").read_bytes()
        (dest / "run" / "eval.json.gz").write_bytes(gzip.compress(raw, mtime=0))
        test = json.loads(raw)
    plot_learning_curve(run_dir / "progress.csv", dest / "learning_curve.png", label=name)
    card = model_card(name, ckpt, _last_row(run_dir / "progress.csv"), test, weights_path,
                      command or _train_command(cfg), title)
    (dest / "README.md").write_text(card)
    from .modelfile import SHIPPED_DIR

    if weights_path.resolve().parent == SHIPPED_DIR.resolve():
        # the store lists what ships: a file it does not list is not a --policy name yet
        print(f"{weights_path}: run `python dev/manifest.py` to add {name!r} to the model "
              "store's manifest (--policy NAME reads it)", file=sys.stderr)
    return dest


def _last_row(progress: Path) -> dict[str, str]:
    with open(progress, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ShipError(f"{progress}: no rows")
    return rows[-1]


def _train_command(cfg: dict[str, Any]) -> str:
    sets = [f"policy={cfg['policy']}", f"seed={cfg['seed']}",
            f"total_steps={cfg['total_steps']}"]
    if cfg.get("policy_kwargs"):
        # without them the command would train the network's defaults, another model
        flow = yaml.safe_dump(cfg["policy_kwargs"], default_flow_style=True).strip()
        sets.append(f"'policy_kwargs={flow}'")
    return (f"`heightnav train --config run/config.yaml` (in this folder; the same as "
            f"`--set {' '.join(sets)}` on its base config)")


def _fmt(value: Any, digits: int = 3) -> str:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return "-"
    return "-" if math.isnan(number) else f"{number:.{digits}f}"


def precision_summary(runtime: dict[str, Any]) -> str:
    """The precision a run trained in, per span of updates (a resumed run can change it
    on another machine): "bf16 off throughout", "bf16 on for updates 1-1806, off from
    update 1807". A checkpoint without the history says what it was last saved in."""
    history = runtime.get("precision_history")
    word = {True: "on", False: "off", None: "not recorded"}
    if not history:
        return f"bf16 {word[bool(runtime.get('bf16'))]} when last saved"
    if len(history) == 1 and history[0][1] is not None:
        return f"bf16 {word[history[0][1]]} throughout"
    spans = []
    for k, (first, bf16) in enumerate(history):
        if k + 1 < len(history):
            spans.append(f"{word[bf16]} for updates {first}-{history[k + 1][0] - 1}")
        else:
            spans.append(f"{word[bf16]} from update {first}")
    return "bf16 " + ", ".join(spans)


def shown_path(path: Path) -> str:
    """A path as the card prints it: relative to the working folder when inside it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def model_card(name: str, ckpt: dict[str, Any], last: dict[str, str],
               test: dict[str, Any] | None, weights: Path, command: str,
               title: str | None = None) -> str:
    """The Markdown card of a shipped model (see the module docstring)."""
    from .modelfile import SHIPPED_DIR
    from .policies.spec import network_from_checkpoint

    cfg, counters, runtime = ckpt["config"], ckpt.get("counters", {}), ckpt.get("runtime", {})
    net, _scenario = network_from_checkpoint(ckpt)
    params = sum(p.numel() for p in net.parameters())
    kwargs = cfg.get("policy_kwargs") or {}
    sizes = (", ".join(f"{k}={v}" for k, v in kwargs.items()) if kwargs
             else "its defaults (`heightnav.policies.make`; the network's docstring says "
                  "where they differ from the authors' code)")
    ppo = cfg.get("ppo", {})
    steps = int(counters.get("global_step", 0))
    wall = float(counters.get("wall_time", float("nan")))
    size_mb = weights.stat().st_size / 1e6
    workers = len(counters.get("worker_next_seeds", [])) or cfg.get("workers")
    in_package = weights.resolve().parent == SHIPPED_DIR.resolve()
    policy_arg = name if in_package else shown_path(weights)
    heading = title or f"{name}: {cfg['policy']} trained on `{cfg['scenario']}`"
    lines = [
        f"# {heading}",
        "",
        f"- Weights: `{shown_path(weights)}` ({size_mb:.1f} MB, a model file: weights, no "
        f"optimizer): the run's final checkpoint, update {counters.get('update', '?')} "
        f"({steps:,} env steps). No "
        "checkpoint selection: every trial of a sweep is shipped and tested this way.",
        f"- Network: `{cfg['policy']}` with {sizes}; {params:,} parameters.",
        f"- Training: scenario `{cfg['scenario']}`, seed {cfg['seed']}, "
        f"{cfg['total_steps']:,} env steps of {cfg['num_envs']} envs x "
        f"{cfg['rollout_steps']} steps; PPO epochs {ppo.get('epochs')}, minibatches "
        f"{ppo.get('num_minibatches')}, learning rate "
        f"{ppo.get('learning_rate')}{' annealed to 0' if ppo.get('anneal_lr') else ''}, "
        f"entropy {ppo.get('entropy_coef')}, clip {ppo.get('clip_coef')}; "
        f"{workers} trainer process(es), {precision_summary(runtime)}, device "
        f"{runtime.get('device', 'cpu')}.",
        f"- Wall time: {wall:,.0f} s of training ({steps / wall:,.0f} env-steps/s on "
        "average, resumes included).",
        f"- At the end of training (the last logged window of episodes): success "
        f"{_fmt(last.get('success_rate'))}, collision {_fmt(last.get('collision_rate'))}, "
        f"timeout {_fmt(last.get('timeout_rate'))}.",
        f"- `run/`: the config and scenario as run, `progress.csv` (the learning curve), "
        f"`eval.csv` (periodic validation){', `eval.json.gz` (the test records)' if test else ''}"
        "; `learning_curve.png`.",
        f"- Train it again: {command}.",
        "",
    ]
    if test:
        per = test.get("episodes_per_scenario", "?")
        lines += [f"## Test: {per} episodes per setting (test seeds, disjoint from training "
                  "and validation)", "",
                  "| setting | success (95% CI) | collision | human | robot at fault | "
                  "hit by a person | obstacle/wall | timeout | nav time (s) | path (m) | "
                  "reverse fraction |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for scen, s in test["scenarios"].items():
            lo, hi = s.get("success_rate_ci95", (float("nan"),) * 2)
            other = float(s.get("obstacle_collision_rate", 0)) + \
                float(s.get("wall_collision_rate", 0))
            lines.append(
                f"| {scen} | {_fmt(s['success_rate'])} ({_fmt(lo)}-{_fmt(hi)}) | "
                f"{_fmt(s['collision_rate'])} | {_fmt(s.get('human_collision_rate'))} | "
                f"{_fmt(s.get('at_fault_collision_rate'))} | "
                f"{_fmt(s.get('hit_collision_rate'))} | {_fmt(other)} | "
                f"{_fmt(s['timeout_rate'])} | {_fmt(s.get('nav_time'), 2)} | "
                f"{_fmt(s.get('path_length'), 2)} | {_fmt(s.get('reverse_fraction'))} |")
        lines += ["", f"Reproduce: `heightnav eval --policy {policy_arg} --scenario "
                  f"{','.join(test['scenarios'])} --episodes {per}`.", ""]
    return "\n".join(lines)
