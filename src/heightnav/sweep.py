"""``heightnav sweep``: a grid of training runs, resumable, evaluated and reported.

A spec (YAML) names a base training config, a grid and, optionally, the evaluation::

    base: height.yaml              # relative to the spec file (or absolute)
    grid:
      policy: [height, homogat]
      seed: [0, 1, 2]
      set:                         # any TrainConfig field, a list of values each
        ppo.learning_rate: [3e-4]
    eval: {scenarios: all, episodes: 500}
    retries: 2                     # a crashed trial is resumed this many times
    init: {height: a.pt}           # optional: each trial starts from these weights
                                   # (``train --init``; one path for all, or per policy)

``OUT/sweep.yaml`` keeps the spec and ``OUT/base.yaml`` a copy of its base, so ``heightnav
sweep OUT`` goes on from the folder alone, wherever it is moved. Each trial is an ordinary
run folder ``OUT/<trial>/`` (``heightnav train --resume``, ``eval --checkpoints`` and
``plot-curve`` work on it). The sweep is idempotent: run the
same command again and finished trials are skipped, unfinished ones resume from their
last checkpoint. A trial that crashes is resumed from its checkpoint up to ``retries``
times, then marked failed with its error; the other trials go on. Ctrl-C stops every
trial with a checkpoint. Each trial is evaluated on test seeds (disjoint from training)
as soon as it finishes; when every trial has finished, ``OUT/report/`` gets the table of
the whole grid.

The ``local`` backend runs trials as subprocesses, ``--max-parallel`` at a time, each
pinned to its own ``--cpus-per-run`` cores (its trainer's workers and threads follow
from the cores it may use, so parallel trials do not fight over cores). The ``ray``
backend (``heightnav[ray]``) runs the same subprocesses in Ray actors of ``num_cpus =
--cpus-per-run`` on a cluster (``--address``) or on a local Ray instance.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

STATE_FILE = "sweep_trial.json"
SPEC_COPY = "sweep.yaml"
BASE_COPY = "base.yaml"


class SweepError(ValueError):
    """A sweep spec or folder that cannot be used."""


@dataclass
class Trial:
    name: str
    overrides: list[str]
    folder: Path
    state: dict[str, Any] = field(default_factory=dict)
    init: Path | None = None
    """The checkpoint whose weights a fresh run starts from (the spec's ``init``)."""

    def load_state(self) -> dict[str, Any]:
        path = self.folder / STATE_FILE
        self.state = json.loads(path.read_text()) if path.exists() else {
            "state": "pending", "attempts": 0, "error": None}
        return self.state

    def save_state(self, **changes: Any) -> None:
        self.state.update(changes)
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = self.folder / f".{STATE_FILE}.tmp"
        tmp.write_text(json.dumps(self.state, indent=1))
        os.replace(tmp, self.folder / STATE_FILE)

    def progress(self) -> tuple[int, int]:
        """(updates done, updates in the schedule) from the trial's last checkpoint."""
        from .core.checkpoint import CheckpointError, load_checkpoint

        latest = self.folder / "checkpoints" / "latest.pt"
        if not latest.exists():
            return 0, -1
        try:
            ckpt = load_checkpoint(latest)
        except CheckpointError:
            return 0, -1
        cfg = ckpt["config"]
        total = math.ceil(cfg["total_steps"] / (cfg["num_envs"] * cfg["rollout_steps"]))
        return int(ckpt["counters"]["update"]), total

    def finished(self) -> bool:
        done, total = self.progress()
        return total > 0 and done >= total


def load_spec(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"sweep spec {str(path)!r}: no such file")
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise SweepError(f"sweep spec {str(path)!r}: invalid YAML: {err}") from None
    if not isinstance(spec, dict):
        raise SweepError(f"sweep spec {str(path)!r}: expected a mapping")
    unknown = set(spec) - {"base", "grid", "eval", "retries", "init"}
    if unknown:
        raise SweepError(f"sweep spec {str(path)!r}: unknown keys {sorted(unknown)} "
                         "(base, grid, eval, retries, init)")
    base = spec.get("base")
    if base is not None:
        base_path = Path(base) if Path(base).is_absolute() else path.parent / base
        if not base_path.is_file():
            raise SweepError(f"sweep spec {str(path)!r}: base {base!r} does not exist")
        spec["base"] = str(base_path.resolve())
    grid = spec.get("grid") or {}
    if not isinstance(grid, dict):
        raise SweepError(f"sweep spec {str(path)!r}: grid must be a mapping")
    for key, values in [(k, v) for k, v in grid.items() if k != "set"] + \
            list((grid.get("set") or {}).items()):
        if not isinstance(values, list) or not values:
            raise SweepError(f"sweep spec {str(path)!r}: grid {key!r} must be a non-empty "
                             f"list, got {values!r}")
    retries = spec.setdefault("retries", 2)
    if not isinstance(retries, int) or isinstance(retries, bool) or retries < 0:
        raise SweepError(f"sweep spec {str(path)!r}: retries={retries!r} must be an int >= 0")
    ev = spec.get("eval")
    if ev is not None and (not isinstance(ev, dict) or set(ev) - {"scenarios", "episodes"}):
        raise SweepError(f"sweep spec {str(path)!r}: eval takes scenarios and episodes")
    if "init" in spec:
        spec["init"] = _resolve_init(spec["init"], path)
    return spec


def _resolve_init(init: Any, spec_path: Path) -> str | dict[str, str]:
    """The spec's ``init`` (a checkpoint path, or policy -> path) with each path resolved
    against the spec's folder and checked to exist."""
    def one(value: Any, what: str) -> str:
        if not isinstance(value, str) or not value:
            raise SweepError(f"sweep spec {str(spec_path)!r}: {what} must be a checkpoint "
                             f"path, got {value!r}")
        p = Path(value) if Path(value).is_absolute() else spec_path.parent / value
        if not p.is_file():
            raise SweepError(f"sweep spec {str(spec_path)!r}: {what} {value!r} does not exist")
        return str(p.resolve())

    if isinstance(init, dict):
        if not init:
            raise SweepError(f"sweep spec {str(spec_path)!r}: init is an empty mapping")
        return {str(k): one(v, f"init of {k}") for k, v in init.items()}
    return one(init, "init")


def _init_copies(init: str | dict[str, str]) -> dict[str, str]:
    """Each init checkpoint's file name in the sweep folder -> its path."""
    if isinstance(init, dict):
        return {f"init_{policy}.pt": src for policy, src in init.items()}
    return {"init.pt": init}


def trials(spec: dict[str, Any], out: Path) -> list[Trial]:
    """The grid's trials in a stable order, each with its ``--set`` overrides; every one is
    checked against the training schema now (a typo fails before any run starts).

    Trials run in the grid's order, the first axis varying slowest: list ``seed`` before
    ``policy`` to train seed 0 of every method before any second seed (a table with one
    seed per row is then complete early in a long sweep). The order does not change the
    names: policy, seed, then the other axes that vary, as listed."""
    from .rl.config import load_train_config

    grid = dict(spec.get("grid") or {})
    extra = dict(grid.pop("set", None) or {})
    axes = [(k, v) for k, v in grid.items()] + [(k, v) for k, v in extra.items()]
    out_trials = []
    for combo in itertools.product(*[values for _, values in axes]) if axes else [()]:
        pairs = list(zip([k for k, _ in axes], combo, strict=True))
        overrides = [f"{k}={_yaml_value(v)}" for k, v in pairs]
        # the name shows the axes that vary (and always the policy and the seed): policy,
        # seed, then the others in grid order (sorted is stable), whatever the run order
        named = sorted(((k, v) for (k, v), (_, values) in zip(pairs, axes, strict=True)
                        if len(values) > 1 or k in ("policy", "seed")),
                       key=lambda kv: {"policy": 0, "seed": 1}.get(kv[0], 2))
        name = "-".join(_name_part(k, v) for k, v in named) or "run"
        try:
            policy = load_train_config(spec.get("base"), overrides).policy
        except Exception as err:  # the config module's own errors name the field
            raise SweepError(f"trial {name}: {err}") from None
        init = spec.get("init")
        if isinstance(init, dict):
            if policy not in init:
                raise SweepError(f"trial {name}: init names no checkpoint for its policy "
                                 f"{policy!r} (it has {', '.join(init)})")
            init = init[policy]
        out_trials.append(Trial(name, overrides, out / name,
                                init=Path(init) if init else None))
    names = [t.name for t in out_trials]
    if len(set(names)) != len(names):
        raise SweepError("two trials would share a folder name: make the grid values distinct")
    return out_trials


def _yaml_value(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v)


def _name_part(key: str, value: Any) -> str:
    if isinstance(value, dict):  # policy_kwargs and the like: key=value pairs, no braces
        text = ",".join(f"{k}={v}" for k, v in value.items()) or "defaults"
    else:
        text = str(value)
    text = text.replace("/", "_").replace(" ", "")
    if key == "policy":
        return text
    if key == "seed":
        return f"seed{text}"
    return f"{key}={text}"


class LocalBackend:
    """Trials as subprocesses on this machine, each pinned to its own cores."""

    def __init__(self, max_parallel: int, cpus_per_run: int | None) -> None:
        self.max_parallel = max(1, int(max_parallel))
        cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        if cpus_per_run is None and cores:
            cpus_per_run = max(1, len(cores) // self.max_parallel)
        self.cpus_per_run = cpus_per_run  # None without affinity support: no pinning
        self.cores = cores
        self.free_slots = list(range(self.max_parallel))

    def close(self) -> None:
        pass

    def start(self, trial: Trial, cmd: list[str], slot: int) -> subprocess.Popen:
        cpus = None
        if self.cores and self.cpus_per_run:
            first = (slot * self.cpus_per_run) % len(self.cores)
            cpus = {self.cores[(first + i) % len(self.cores)] for i in range(self.cpus_per_run)}

        def pin() -> None:  # in the child, before exec: its workers inherit the cores
            if cpus:
                os.sched_setaffinity(0, cpus)

        log = open(trial.folder / "train.log", "a")
        log.write(f"\n# {time.strftime('%Y-%m-%d %H:%M:%S')} {' '.join(cmd)}\n")
        log.flush()
        # its own session: a terminal's Ctrl-C reaches the sweep only, which passes it
        # on exactly once (a trainer takes a second signal as "abort now")
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, preexec_fn=pin,
                                start_new_session=True)


class RayBackend:
    """Trials on a Ray cluster: one actor per trial (``num_cpus`` = ``--cpus-per-run``)
    runs the same ``heightnav train`` subprocess as the local backend, on whichever node
    Ray picks; the run folders must be on storage every node sees. Without ``--address``
    a local Ray instance is started (and stopped at the end)."""

    def __init__(self, max_parallel: int, cpus_per_run: int | None,
                 address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise SweepError("--backend ray needs Ray: pip install 'heightnav[ray]'") from None
        self.ray = ray
        self.started = not ray.is_initialized()
        if self.started:
            ray.init(address=address, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        self.cpus_per_run = max(1, int(cpus_per_run or 1))
        self.max_parallel = max(1, int(max_parallel))
        self.free_slots = list(range(self.max_parallel))
        self.actor_class = ray.remote(num_cpus=self.cpus_per_run, max_concurrency=2)(
            _TrialProcess)

    def start(self, trial: Trial, cmd: list[str], slot: int) -> _RayHandle:
        actor = self.actor_class.remote()
        return _RayHandle(self.ray, actor, actor.run.remote(cmd, str(trial.folder / "train.log"),
                                                           self.cpus_per_run))

    def close(self) -> None:
        if self.started and self.ray.is_initialized():
            self.ray.shutdown()


class _TrialProcess:
    """A Ray actor holding one trial's subprocess (a second method call can signal it)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def run(self, cmd: list[str], log_path: str, cpus: int) -> int:
        env = {**os.environ, "HEIGHTNAV_CPUS": str(cpus)}  # the trainer's core budget
        with open(log_path, "a") as log:
            log.write(f"\n# {time.strftime('%Y-%m-%d %H:%M:%S')} (ray) {' '.join(cmd)}\n")
            log.flush()
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                         start_new_session=True)
            return self.proc.wait()

    def signal(self, signum: int) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signum)


class _RayHandle:
    """``poll`` / ``send_signal`` of a Popen, for a trial running in a Ray actor."""

    def __init__(self, ray, actor, ref) -> None:
        self.ray, self.actor, self.ref = ray, actor, ref
        self.code: int | None = None

    def poll(self) -> int | None:
        if self.code is None:
            ready, _ = self.ray.wait([self.ref], timeout=0)
            if ready:
                try:
                    self.code = int(self.ray.get(self.ref))
                except self.ray.exceptions.RayError as err:  # the node or actor died
                    self.code = -1
                    print(f"  ray: trial actor failed: {type(err).__name__}", flush=True)
                self.ray.kill(self.actor)
        return self.code

    def send_signal(self, signum: int) -> None:
        self.actor.signal.remote(signum)


def _train_cmd(spec: dict[str, Any], trial: Trial) -> list[str]:
    base = [sys.executable, "-m", "heightnav.cli", "train", "--no-progress"]
    if (trial.folder / "checkpoints" / "latest.pt").exists():
        return [*base, "--resume", str(trial.folder)]
    cmd = [*base, "--out", str(trial.folder)]
    if spec.get("base"):
        cmd += ["--config", spec["base"]]
    if trial.init is not None:
        cmd += ["--init", str(trial.init)]
    return [*cmd, "--set", *trial.overrides] if trial.overrides else cmd


def _last_lines(path: Path, n: int = 3) -> str:
    if not path.exists():
        return ""
    lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    return " | ".join(lines[-n:])


def run_sweep(spec_path: str | Path | None, out: str | Path, max_parallel: int = 1,
              cpus_per_run: int | None = None, backend: str = "local",
              address: str | None = None, only: list[str] | None = None) -> int:
    """Train every unfinished trial, then evaluate and report. Returns the exit code:
    0 all done, 1 some trial failed, 128 + signal when stopped by a signal. ``only``
    (glob patterns of trial names) runs just those trials, in the grid's order."""
    out = Path(out)
    spec = _spec_for(spec_path, out)
    todo = select_trials(trials(spec, out), only)
    if backend == "ray":
        runner: LocalBackend | RayBackend = RayBackend(max_parallel, cpus_per_run, address)
    elif backend == "local":
        runner = LocalBackend(max_parallel, cpus_per_run)
    else:
        raise SweepError(f"--backend {backend!r}: local or ray")
    try:
        return _drive(spec, todo, out, runner)
    finally:
        runner.close()


def select_trials(grid: list[Trial], only: list[str] | None) -> list[Trial]:
    """The trials whose names match one of the glob patterns ``only`` (all without),
    in the grid's order; a pattern that matches no trial is an error (a typo would
    otherwise run nothing and say nothing)."""
    if not only:
        return grid
    from fnmatch import fnmatchcase

    unmatched = [p for p in only if not any(fnmatchcase(t.name, p) for t in grid)]
    if unmatched:
        raise SweepError(f"--only {','.join(unmatched)}: no such trial; the trials are "
                         f"{', '.join(t.name for t in grid)}")
    return [t for t in grid if any(fnmatchcase(t.name, p) for p in only)]


def _drive(spec: dict[str, Any], todo: list[Trial], out: Path, runner) -> int:
    stop: list[int] = []

    def handler(signum, frame):
        if not stop:
            print(f"\nsignal {signum}: every trial finishes its update and checkpoints")
            for proc, _t, _s in running:
                if proc.poll() is None:
                    proc.send_signal(signum)
        stop.append(signum)

    running: list[tuple[subprocess.Popen, Trial, int]] = []
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    queue = []
    for t in todo:
        t.load_state()
        if t.finished():
            if t.state["state"] != "finished":
                t.save_state(state="finished", error=None)
            print(f"  {t.name}: finished, skipped")
            if spec.get("eval"):
                evaluate_trial(spec, t)  # one that finished untested (an older sweep)
        elif t.state["state"] == "failed" and t.state["attempts"] > spec["retries"]:
            print(f"  {t.name}: failed earlier ({t.state['error']}); delete its "
                  f"{STATE_FILE} to try again")
        else:
            queue.append(t)
    try:
        while (queue and not stop) or running:
            while queue and runner.free_slots and not stop:
                t = queue.pop(0)
                slot = runner.free_slots.pop(0)
                t.folder.mkdir(parents=True, exist_ok=True)
                t.save_state(state="running", attempts=t.state["attempts"] + 1)
                print(f"  {t.name}: {'resuming' if t.progress()[0] else 'starting'} "
                      f"(attempt {t.state['attempts']})", flush=True)
                running.append((runner.start(t, _train_cmd(spec, t), slot), t, slot))
            time.sleep(0.5)
            for item in list(running):
                proc, t, slot = item
                code = proc.poll()
                if code is None:
                    continue
                running.remove(item)
                runner.free_slots.append(slot)
                if t.finished():
                    t.save_state(state="finished", error=None)
                    print(f"  {t.name}: finished", flush=True)
                    if spec.get("eval") and not stop:
                        # tested as soon as it is trained: a long sweep stopped later
                        # still has every finished trial's record
                        evaluate_trial(spec, t)
                elif stop or code in (128 + signal.SIGINT, 128 + signal.SIGTERM):
                    # a stop asked for is not a crash: it leaves the trial its retries
                    # (else every session's resume would use one up)
                    t.save_state(state="stopped", attempts=t.state["attempts"] - 1)
                elif t.state["attempts"] > spec["retries"]:
                    why = _last_lines(t.folder / "train.log")
                    t.save_state(state="failed", error=f"exit {code}: {why}")
                    print(f"  {t.name}: FAILED (exit {code}), giving up: {why}", flush=True)
                else:
                    print(f"  {t.name}: exit {code}, resuming from its checkpoint", flush=True)
                    t.save_state(state="pending", error=f"exit {code}")
                    queue.append(t)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if stop:
        return 128 + stop[0]
    failed = [t for t in todo if t.load_state()["state"] == "failed"]
    finished = [t for t in todo if t.finished()]
    if spec.get("eval") and len(finished) == len(todo):
        evaluate_and_report(spec, finished, out)
    return 1 if failed else 0


def _spec_for(spec_path: str | Path | None, out: Path) -> dict[str, Any]:
    """The spec given (copied into OUT), or the one stored in OUT; a different spec for
    an existing sweep folder is refused (its trials would mix)."""
    stored = out / SPEC_COPY
    if spec_path is None:
        if not stored.exists():
            raise SweepError(f"{out}: not a sweep folder (no {SPEC_COPY}); give a spec")
        return load_spec(stored)
    spec = load_spec(spec_path)
    if stored.exists():
        if _same_sweep(load_spec(stored)) != _same_sweep(spec):
            raise SweepError(f"{out} holds another sweep ({stored}): use a new --out, or "
                             "run it with its own spec")
    else:
        out.mkdir(parents=True, exist_ok=True)
        kept = dict(spec)
        if spec.get("base"):
            # a copy of the base beside the spec: the folder moves to another checkout or
            # machine (and later trials train with the settings the first ones had)
            shutil.copyfile(spec["base"], out / BASE_COPY)
            kept["base"] = BASE_COPY
        if spec.get("init"):  # the starting weights too
            for name, src in _init_copies(spec["init"]).items():
                shutil.copyfile(src, out / name)
            kept["init"] = {k: f"init_{k}.pt" for k in spec["init"]} \
                if isinstance(spec["init"], dict) else "init.pt"
        stored.write_text(yaml.safe_dump(kept, sort_keys=False))
    return load_spec(stored)


def _same_sweep(spec: dict[str, Any]) -> dict[str, Any]:
    """A spec with its base replaced by the base's settings, for comparing two specs
    whose bases are different files (the one given and the sweep folder's copy)."""
    import hashlib

    same = dict(spec)
    if spec.get("base"):
        same["base"] = yaml.safe_load(Path(spec["base"]).read_text())
    if spec.get("init"):  # the weights, wherever they are stored
        digest = lambda p: hashlib.sha256(Path(p).read_bytes()).hexdigest()  # noqa: E731
        init = spec["init"]
        same["init"] = {k: digest(v) for k, v in init.items()} \
            if isinstance(init, dict) else digest(init)
    return same


def evaluate_trial(spec: dict[str, Any], t: Trial) -> Path:
    """The finished trial's final policy on the test seeds of ``spec['eval']``, written
    to its ``eval.json`` (kept when it or ``eval.json.gz`` exists); returns the path."""
    from .eval.evaluate import evaluate, write_results

    path = t.folder / "eval.json"
    if (t.folder / "eval.json.gz").exists() and not path.exists():
        return t.folder / "eval.json.gz"  # a stored sweep keeps its records gzipped
    if path.exists():
        return path
    ev = spec["eval"]
    scenarios = ev.get("scenarios", "train")
    episodes = int(ev.get("episodes", 500))
    print(f"  {t.name}: evaluating ({scenarios}, {episodes} episodes)", flush=True)
    results = evaluate(str(t.folder / "checkpoints" / "latest.pt"), scenarios, episodes,
                       progress=False)
    results["name"] = t.name
    write_results(results, str(path), None)
    return path


def evaluate_and_report(spec: dict[str, Any], done: list[Trial], out: Path) -> None:
    """Each trial's final policy on the test seeds (skipped when its eval.json or
    eval.json.gz exists), then OUT/report/ for the whole grid: the table, every trial's
    learning curve and each network's mean over its seeds."""
    from .eval.report import report

    paths = [evaluate_trial(spec, t) for t in done]
    print(report(paths, out / "report"), end="")
    from .eval.plots import plot_learning_curves

    folders = [t.folder for t in done]
    print(plot_learning_curves(folders, out / "report" / "learning_curves.png"))
    print(plot_learning_curves(folders, out / "report" / "learning_curves_mean.png",
                               mean_over_seeds=True))


def ship_trial(out: str | Path, trial_name: str, name: str, models_dir: str | Path = "models",
               weights: str | Path | None = None, overwrite: bool = False) -> Path:
    """``heightnav sweep OUT --ship TRIAL --as NAME``: the finished trial as a shipped
    model (:func:`heightnav.ship.ship_run`), its card naming the sweep and the trial."""
    from .ship import ShipError, ship_run, shown_path

    out = Path(out)
    spec = _spec_for(None, out)
    found = {t.name: t for t in trials(spec, out)}
    if trial_name not in found:
        raise SweepError(f"{out}: no trial {trial_name!r}; the trials are "
                         f"{', '.join(found)}")
    trial = found[trial_name]
    if not trial.finished():
        done, total = trial.progress()
        raise ShipError(f"trial {trial_name!r} is not finished ({done}/{total} updates); "
                        f"continue it with: heightnav sweep {out}")
    # the trial's own config (copied into the card's run/), not the sweep's base: the
    # card must not name a file of a sweep folder that may not travel with it
    sets = f": `--set {' '.join(trial.overrides)}` on the sweep's base" if trial.overrides else ""
    command = (f"`heightnav train --config run/config.yaml` (in this folder, the trial's "
               f"settings as run{sets}), or the whole sweep: `heightnav sweep "
               f"{shown_path(out)}`")
    title = f"{name}: {trial_name} of the sweep `{out.name}`"
    return ship_run(trial.folder, name, models_dir, weights, command=command, title=title,
                    overwrite=overwrite)


PACKED_FILES = ("config.yaml", "scenario.yaml", "progress.csv", "eval.csv", STATE_FILE)


def pack_sweep(out: str | Path, dest: str | Path) -> list[str]:
    """``heightnav sweep OUT --pack DEST``: the sweep with only what going on needs, small
    enough to commit or copy to another machine: the spec and base, and per trial its
    config, scenario, curves, state, test records gzipped and ``checkpoints/latest.pt``
    (weights only for a finished trial, the full resumable checkpoint otherwise; the
    numbered checkpoints are left out). ``heightnav sweep DEST`` then goes on from there.
    Each trial folder of DEST is replaced whole; other files in DEST (a README) are kept.
    Stop the sweep first: a trial still training would be packed at its last checkpoint.
    Returns one line per trial packed."""
    import gzip

    from .core.checkpoint import strip_checkpoint

    out, dest = Path(out), Path(dest)
    spec = _spec_for(None, out)
    if dest.resolve() == out.resolve():
        raise SweepError(f"--pack {dest}: the sweep folder itself")
    stored = dest / SPEC_COPY
    if dest.exists() and any(dest.iterdir()) and not stored.exists():
        raise SweepError(f"--pack {dest}: a folder that is not a packed sweep; give a new "
                         "or empty one")
    if stored.exists() and _same_sweep(load_spec(stored)) != _same_sweep(spec):
        raise SweepError(f"--pack {dest}: it holds another sweep ({stored})")
    dest.mkdir(parents=True, exist_ok=True)
    inits = list(_init_copies(spec["init"])) if spec.get("init") else []
    for name in (SPEC_COPY, BASE_COPY, *inits):
        if (out / name).exists():
            shutil.copyfile(out / name, dest / name)
    lines = []
    for t in trials(spec, out):
        if not t.folder.is_dir():
            continue
        tmp = dest / f".{t.name}.packing"
        shutil.rmtree(tmp, ignore_errors=True)
        (tmp / "checkpoints").mkdir(parents=True)
        for name in PACKED_FILES:
            if (t.folder / name).exists():
                shutil.copyfile(t.folder / name, tmp / name)
        records = t.folder / "eval.json"
        if records.exists():  # as ship.py stores them: mtime 0, the same bytes each time
            (tmp / "eval.json.gz").write_bytes(gzip.compress(records.read_bytes(), mtime=0))
        elif (t.folder / "eval.json.gz").exists():
            shutil.copyfile(t.folder / "eval.json.gz", tmp / "eval.json.gz")
        latest = t.folder / "checkpoints" / "latest.pt"
        done, total = t.progress()
        if t.finished():
            strip_checkpoint(latest, tmp / "checkpoints" / "latest.pt")
            what = "finished, weights only"
        elif latest.exists():
            shutil.copyfile(latest, tmp / "checkpoints" / "latest.pt")
            what = f"at update {done} of {total}, resumable"
        else:
            what = "not started"
        evaluated = ", evaluated" if (tmp / "eval.json.gz").exists() else ""
        final = dest / t.name
        if final.exists():
            old = dest / f".{t.name}.old"
            shutil.rmtree(old, ignore_errors=True)
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old)
        else:
            os.replace(tmp, final)
        size = sum(f.stat().st_size for f in final.rglob("*") if f.is_file())
        lines.append(f"{t.name}: {what}{evaluated} ({size / 1e6:.1f} MB)")
    return lines


def status(out: str | Path) -> str:
    """The table of ``heightnav sweep OUT --status``."""
    import csv

    out = Path(out)
    spec = _spec_for(None, out)
    rows = [("trial", "updates", "steps", "fps", "success", "state")]
    for t in trials(spec, out):
        t.load_state()
        done, total = t.progress()
        steps = fps = succ = "-"
        prog = t.folder / "progress.csv"
        if prog.exists():
            with open(prog, newline="") as f:
                logged = list(csv.DictReader(f))
            last = logged[-1] if logged else None
            if last:
                steps = last["timesteps"]
                fps = f"{float(last['fps']):,.0f}"
                succ = f"{float(last['success_rate']):.2f}"
        state = "finished" if t.finished() else t.state["state"]
        rows.append((t.name, f"{done}/{total if total > 0 else '?'}", steps, fps, succ, state))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True))
                     for r in rows) + "\n"
