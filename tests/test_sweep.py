"""heightnav sweep (local backend): a grid trained, evaluated and reported; idempotent;
a killed trial resumed from its checkpoint; a broken trial failed without stopping others."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import yaml
from test_rl import TINY

from heightnav.core.checkpoint import load_checkpoint
from heightnav.sweep import status


def _base(tmp_path, **kw):
    data = {"scenario_overrides": TINY, "num_envs": 16, "rollout_steps": 8,
            "total_steps": 3 * 128, "checkpoint_every": 1, "eval_every": 0, "bf16": "off",
            "workers": 1, "torch_threads": 1,
            "ppo": {"num_minibatches": 2, "epochs": 1}}
    data.update(kw)
    path = tmp_path / "base.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _spec(tmp_path, grid, **kw):
    spec = {"base": "base.yaml", "grid": grid, **kw}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _sweep(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "heightnav.cli", "sweep", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)


def test_a_grid_is_trained_evaluated_reported_and_a_rerun_does_no_work(tmp_path):
    _base(tmp_path)
    spec = _spec(tmp_path, {"policy": ["height", "homogat"], "seed": [0, 1]},
                 eval={"scenarios": "train", "episodes": 3})
    out = tmp_path / "sweep"
    proc = _sweep(str(spec), "--out", str(out), "--max-parallel", "2")
    log, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, log
    names = ["height-seed0", "height-seed1", "homogat-seed0", "homogat-seed1"]
    for name in names:
        ckpt = load_checkpoint(out / name)
        assert ckpt["counters"]["update"] == 3
        assert ckpt["config"]["policy"] == name.split("-")[0]
        assert ckpt["config"]["seed"] == int(name[-1])
        ev = json.loads((out / name / "eval.json").read_text())
        assert ev["name"] == name and ev["scenarios"]["train"]["episodes"] == 3
    table = (out / "report" / "table.md").read_text()
    assert all(f"| train | {n} |" in table for n in names)
    assert "finished" in status(out) and status(out).count("3/3") == 4
    assert (out / "report" / "learning_curves.png").stat().st_size > 0  # every trial's curve
    assert (out / "report" / "learning_curves_mean.png").stat().st_size > 0  # seeds' mean
    curves = subprocess.run([sys.executable, "-m", "heightnav.cli", "plot-curve",
                             str(out / names[0]), str(out / "nosuch"), "--out",
                             str(tmp_path / "c.png")], capture_output=True, text=True)
    assert curves.returncode == 2 and "nosuch" in curves.stderr
    # the same command again: nothing trains, nothing is evaluated again
    stamps = {n: (out / n / "checkpoints" / "latest.pt").stat().st_mtime_ns for n in names}
    evals = {n: (out / n / "eval.json").read_text() for n in names}
    proc = _sweep(str(out))  # the folder alone continues the stored sweep
    log, _ = proc.communicate(timeout=200)
    assert proc.returncode == 0, log
    assert log.count("finished, skipped") == 4 and "starting" not in log
    for n in names:
        assert (out / n / "checkpoints" / "latest.pt").stat().st_mtime_ns == stamps[n]
        assert (out / n / "eval.json").read_text() == evals[n]
    # a stored sweep keeps its test records gzipped: they count as evaluated
    import gzip

    raw = out / "homogat-seed0" / "eval.json"
    (raw.parent / "eval.json.gz").write_bytes(gzip.compress(raw.read_bytes()))
    raw.unlink()
    (out / "report" / "table.md").unlink()
    proc = _sweep(str(out))
    log, _ = proc.communicate(timeout=200)
    assert proc.returncode == 0 and "evaluating" not in log, log
    assert not raw.exists() and "| train | homogat-seed0 |" in \
        (out / "report" / "table.md").read_text()
    _ship_and_check(out, tmp_path / "models")


def _ship_and_check(out, models):
    """--ship: the weights-only copy is the evaluated policy (the same test episodes,
    the same outcomes), the card carries the trial's test table, bad requests are refused."""
    from heightnav.eval.evaluate import evaluate

    def ship(*args):
        return subprocess.run([sys.executable, "-m", "heightnav.cli", "sweep", str(out),
                               "--models", str(models), *args],
                              capture_output=True, text=True, timeout=120)

    done = ship("--ship", "homogat-seed1", "--as", "homogat_tiny")
    assert done.returncode == 0, done.stderr
    folder = models / "homogat_tiny"
    weights = folder / "homogat_tiny.npz"
    shipped, full = load_checkpoint(weights), load_checkpoint(out / "homogat-seed1")
    assert "optimizer" not in shipped and shipped["config"] == full["config"]
    assert all((shipped["model"][k] == v).all() for k, v in full["model"].items())
    ev = json.loads((out / "homogat-seed1" / "eval.json").read_text())
    again = evaluate(str(weights), "train", 3, progress=False)["scenarios"]["train"]
    assert [r["outcome"] for r in again["records"]] == \
        [r["outcome"] for r in ev["scenarios"]["train"]["records"]]
    card = (folder / "README.md").read_text()
    rate = ev["scenarios"]["train"]["success_rate"]
    assert "homogat-seed1" in card and f"| train | {rate:.3f} (" in card
    assert "Test: 3 episodes per setting" in card and "policy=homogat" in card
    # the card's train command names the copy in its own folder, never the sweep's base
    assert "`heightnav train --config run/config.yaml`" in card and "base.yaml" not in card
    from heightnav.rl.config import load_train_config
    assert load_train_config(folder / "run" / "config.yaml").policy == "homogat"
    for f in ("config.yaml", "scenario.yaml", "progress.csv", "eval.json.gz"):
        assert (folder / "run" / f).stat().st_size > 0
    assert (folder / "learning_curve.png").stat().st_size > 0
    wrong = ship("--ship", "nosuch-seed0", "--as", "x")
    assert wrong.returncode == 2 and "no trial 'nosuch-seed0'" in wrong.stderr
    assert "height-seed0" in wrong.stderr  # the trials it has are listed
    bad = ship("--ship", "height-seed0", "--as", "Bad-Name")
    assert bad.returncode == 2 and "model name 'Bad-Name'" in bad.stderr
    half = ship("--ship", "height-seed0")
    assert half.returncode == 2 and "--as NAME" in half.stderr
    # shipping over a model is refused (nothing changes), and done with --force
    before = weights.read_bytes()
    again = ship("--ship", "height-seed0", "--as", "homogat_tiny")
    assert again.returncode == 2 and "never replaced silently" in again.stderr
    assert weights.read_bytes() == before
    forced = ship("--ship", "height-seed0", "--as", "homogat_tiny", "--force")
    assert forced.returncode == 0, forced.stderr
    assert load_checkpoint(weights)["config"]["policy"] == "height"


def test_a_killed_trial_resumes_from_its_checkpoint_with_every_row_once(tmp_path):
    _base(tmp_path, total_steps=40 * 128)
    spec = _spec(tmp_path, {"seed": [0]})
    out = tmp_path / "sweep"
    proc = _sweep(str(spec), "--out", str(out))
    trial = out / "seed0"
    deadline = time.monotonic() + 200
    while True:
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()[0]
        latest = trial / "checkpoints" / "latest.pt"
        if latest.exists() and load_checkpoint(latest)["counters"]["update"] >= 3:
            break
        time.sleep(0.2)
    pids = subprocess.run(["pgrep", "-f", "--", f"--out {trial}"], capture_output=True,
                          text=True).stdout.split()
    assert pids
    for pid in pids:
        os.kill(int(pid), signal.SIGKILL)  # mid-run, rows after the checkpoint are lost
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    assert "resuming from its checkpoint" in log
    rows = list(csv.DictReader(open(trial / "progress.csv")))
    assert [int(r["update"]) for r in rows] == list(range(1, 41))  # none lost, none twice
    state = json.loads((trial / "sweep_trial.json").read_text())
    assert state["state"] == "finished" and state["attempts"] == 2


def test_a_trial_that_keeps_crashing_is_marked_failed_and_the_others_finish(tmp_path):
    _base(tmp_path, policy_kwargs={"human_embed_size": 64})
    # 3 heads do not divide 64: that trial's network cannot be built, every attempt
    spec = _spec(tmp_path, {"set": {"policy_kwargs.hh_heads": [4, 3]}}, retries=1,
                 eval={"scenarios": "train", "episodes": 2})
    out = tmp_path / "sweep"
    proc = _sweep(str(spec), "--out", str(out))
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 1, log
    bad = json.loads((out / "policy_kwargs.hh_heads=3" / "sweep_trial.json").read_text())
    assert bad["state"] == "failed" and bad["attempts"] == 2
    assert "not divisible by heads" in bad["error"]
    good = out / "policy_kwargs.hh_heads=4"
    assert load_checkpoint(good)["counters"]["update"] == 3
    table = status(out)
    assert "failed" in table and "finished" in table
    # the finished trial was tested when it finished, though the grid never completes
    ev = json.loads((good / "eval.json").read_text())
    assert ev["scenarios"]["train"]["episodes"] == 2
    assert not (out / "report").exists(), "the grid's report waits for every trial"
    # a trial that an older sweep finished untested is tested when the sweep goes on
    (good / "eval.json").unlink()
    proc = _sweep(str(out))
    log, _ = proc.communicate(timeout=300)
    assert "finished, skipped" in log and "evaluating" in log, log
    assert json.loads((good / "eval.json").read_text())["scenarios"]["train"]["episodes"] == 2


def test_a_bad_spec_fails_before_any_run(tmp_path, capsys):
    from heightnav.cli import main

    _base(tmp_path)
    spec = _spec(tmp_path, {"seed": [0], "set": {"ppo.no_such_field": [1]}})
    assert main(["sweep", str(spec), "--out", str(tmp_path / "s")]) == 2
    assert "no_such_field" in capsys.readouterr().err
    assert not (tmp_path / "s" / "seed0-ppo.no_such_field=1").exists()


def test_ctrl_c_stops_every_trial_with_a_checkpoint(tmp_path):
    _base(tmp_path, total_steps=10_000 * 128, checkpoint_every=1000)
    spec = _spec(tmp_path, {"seed": [0, 1]})
    out = tmp_path / "sweep"
    proc = _sweep(str(spec), "--out", str(out), "--max-parallel", "2")
    deadline = time.monotonic() + 200
    progress = [out / f"seed{s}" / "progress.csv" for s in (0, 1)]
    while not all(p.exists() and len(p.read_text().splitlines()) > 2 for p in progress):
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()[0]
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    log, _ = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, log
    for p in progress:
        rows = list(csv.DictReader(open(p)))
        assert load_checkpoint(p.parent)["counters"]["update"] == int(rows[-1]["update"])
        stored = json.loads((p.parent / "sweep_trial.json").read_text())
        # a stop asked for uses up none of the trial's retries
        assert stored["state"] == "stopped" and stored["attempts"] == 0, stored
    assert "stopped" in status(out)
    # a stopped trial is not shipped: it would be a half-trained model under a real name
    refused = subprocess.run([sys.executable, "-m", "heightnav.cli", "sweep", str(out),
                              "--ship", "seed0", "--as", "half", "--models",
                              str(tmp_path / "models")], capture_output=True, text=True)
    assert refused.returncode == 2 and "is not finished" in refused.stderr
    assert not (tmp_path / "models").exists()


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_grid_on_a_real_local_ray_cluster(tmp_path):
    import pytest

    pytest.importorskip("ray", reason="ray not installed (pip install 'heightnav[ray]')")
    _base(tmp_path)
    spec = _spec(tmp_path, {"policy": ["height"], "seed": [0, 1]},
                 eval={"scenarios": "train", "episodes": 2})
    out = tmp_path / "sweep"
    port = _free_port()
    # a throw-away cluster on the loopback: no auth token to generate and distribute
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    start = subprocess.run(["ray", "start", "--head", "--node-ip-address", "127.0.0.1",
                            "--port", str(port), "--num-cpus", "2", "--include-dashboard",
                            "false", "--disable-usage-stats"], env=env, capture_output=True,
                           text=True, timeout=120)
    assert start.returncode == 0, start.stdout + start.stderr
    try:
        proc = _sweep(str(spec), "--out", str(out), "--backend", "ray", "--address",
                      f"127.0.0.1:{port}", "--max-parallel", "2", "--cpus-per-run", "1",
                      env=env)
        log, _ = proc.communicate(timeout=400)
        assert proc.returncode == 0, log
        for name in ("height-seed0", "height-seed1"):
            assert load_checkpoint(out / name)["counters"]["update"] == 3
            cfg = load_checkpoint(out / name)["config"]
            assert cfg["workers"] == 1  # the trial's 1-CPU budget, not the machine's cores
            assert "(ray)" in (out / name / "train.log").read_text()
        assert (out / "report" / "table.md").exists()
        proc = _sweep(str(out), "--backend", "ray", "--address", f"127.0.0.1:{port}",
                      env=env)
        log, _ = proc.communicate(timeout=200)
        assert proc.returncode == 0 and log.count("finished, skipped") == 2, log
    finally:
        subprocess.run(["ray", "stop", "--force"], env=env, capture_output=True, timeout=120)


def test_the_grid_order_sets_the_run_order_and_never_the_names(tmp_path):
    from heightnav.sweep import load_spec, trials

    _base(tmp_path)
    spec = tmp_path / "seed_major.yaml"  # key order kept (the helper sorts keys)
    spec.write_text(yaml.safe_dump({"base": "base.yaml", "grid": {
        "seed": [0, 1], "policy": ["height", "homogat"]}}, sort_keys=False))
    seed_major = trials(load_spec(spec), tmp_path)
    assert [t.name for t in seed_major] == ["height-seed0", "homogat-seed0",
                                            "height-seed1", "homogat-seed1"]
    policy_major = trials(load_spec(_spec(tmp_path, {"policy": ["height", "homogat"],
                                                     "seed": [0, 1]})), tmp_path)
    assert [t.name for t in policy_major] == ["height-seed0", "height-seed1",
                                              "homogat-seed0", "homogat-seed1"]
    # each name's overrides are its own trial's
    for t in seed_major:
        policy, seed = t.name.split("-seed")
        assert f"policy={policy}" in t.overrides and f"seed={seed}" in t.overrides


def test_a_sweep_folder_keeps_its_base_and_goes_on_wherever_it_is_moved(tmp_path):
    import pytest

    from heightnav.rl.config import load_train_config
    from heightnav.sweep import SweepError, _spec_for, trials

    base = _base(tmp_path, total_steps=5 * 128)
    spec = _spec(tmp_path, {"seed": [0, 1]})
    out = tmp_path / "sweep"
    _spec_for(spec, out)
    # the same spec again, its base re-written with other comments: the same sweep
    base.write_text("# reworded\n" + base.read_text())
    _spec_for(spec, out)
    moved = tmp_path / "elsewhere" / "sweep"
    moved.parent.mkdir()
    out.rename(moved)
    base.unlink()
    kept = _spec_for(None, moved)
    assert kept["base"] == str((moved / "base.yaml").resolve())
    assert [t.name for t in trials(kept, moved)] == ["seed0", "seed1"]
    assert load_train_config(kept["base"], trials(kept, moved)[1].overrides).total_steps == 640
    # a spec whose base trains differently is another sweep
    _base(tmp_path, total_steps=6 * 128)
    with pytest.raises(SweepError, match="holds another sweep"):
        _spec_for(spec, moved)


def test_a_packed_sweep_goes_on_where_the_original_stopped(tmp_path):
    """--pack: a finished trial keeps weights only (and counts as finished and
    evaluated), an unfinished one its full checkpoint; the packed folder goes on."""
    import gzip

    import pytest

    from heightnav.eval.evaluate import evaluate, write_results
    from heightnav.rl.config import load_train_config
    from heightnav.rl.trainer import Trainer
    from heightnav.sweep import SweepError, _spec_for, pack_sweep, trials

    _base(tmp_path)
    spec = _spec(tmp_path, {"seed": [0, 1]}, eval={"scenarios": "train", "episodes": 2})
    out = tmp_path / "sweep"
    kept = _spec_for(spec, out)
    done, stopped = trials(kept, out)
    Trainer(load_train_config(kept["base"], done.overrides), done.folder,
            progress=False).train()
    results = evaluate(str(done.folder / "checkpoints" / "latest.pt"), "train", 2,
                       progress=False)
    results["name"] = done.name
    write_results(results, str(done.folder / "eval.json"), None)
    Trainer(load_train_config(kept["base"], stopped.overrides), stopped.folder,
            progress=False).train(max_updates=1)

    dest = tmp_path / "packed"
    lines = pack_sweep(out, dest)
    assert [ln.split(":")[0] for ln in lines] == ["seed0", "seed1"]
    assert "finished, weights only, evaluated" in lines[0]
    assert "at update 1 of 3, resumable" in lines[1]
    small = load_checkpoint(dest / "seed0" / "checkpoints" / "latest.pt")
    assert "optimizer" not in small and small["counters"]["update"] == 3
    assert set(small["model"]) == set(load_checkpoint(done.folder)["model"])
    assert (dest / "seed1" / "checkpoints" / "latest.pt").read_bytes() == \
        (stopped.folder / "checkpoints" / "latest.pt").read_bytes()
    assert not list(dest.glob("*/checkpoints/update_*.pt"))
    assert json.loads(gzip.decompress((dest / "seed0" / "eval.json.gz").read_bytes())) == \
        json.loads((done.folder / "eval.json").read_text())
    # packing again: the same bytes (gzip without a timestamp), a README beside is kept
    (dest / "README.md").write_text("notes")
    first = (dest / "seed0" / "eval.json.gz").read_bytes()
    pack_sweep(out, dest)
    assert (dest / "seed0" / "eval.json.gz").read_bytes() == first
    assert (dest / "README.md").read_text() == "notes"
    with pytest.raises(SweepError, match="not a packed sweep"):
        pack_sweep(out, tmp_path)  # a folder with other things in it

    # the packed folder, alone, goes on: seed0 skipped, seed1 resumed
    out.rename(tmp_path / "gone")
    proc = _sweep(str(dest))
    log, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, log
    assert "seed0: finished, skipped" in log and "seed0: evaluating" not in log
    assert "seed1: resuming" in log
    rows = list(csv.DictReader(open(dest / "seed1" / "progress.csv")))
    assert [int(r["update"]) for r in rows] == [1, 2, 3]
    table = (dest / "report" / "table.md").read_text()
    assert all(f"| train | seed{k} |" in table for k in range(2))


def test_only_runs_the_named_trials_in_the_grid_order(tmp_path, capsys):
    import pytest

    from heightnav.cli import main
    from heightnav.sweep import SweepError, load_spec, select_trials, trials

    _base(tmp_path)
    spec = _spec(tmp_path, {"policy": ["height", "homogat"], "seed": [0, 1, 2]})
    grid = trials(load_spec(spec), tmp_path)
    picked = select_trials(grid, ["homogat-seed*", "height-seed2"])
    assert [t.name for t in picked] == ["height-seed2", "homogat-seed0", "homogat-seed1",
                                        "homogat-seed2"]
    assert select_trials(grid, None) == grid
    with pytest.raises(SweepError, match="hieght-seed0: no such trial"):
        select_trials(grid, ["height-seed1", "hieght-seed0"])
    # through the command: a typo fails before anything runs; a pattern runs just that
    out = tmp_path / "sweep"
    assert main(["sweep", str(spec), "--out", str(out), "--only", "seed0"]) == 2
    assert "seed0: no such trial" in capsys.readouterr().err
    assert main(["sweep", str(spec), "--out", str(out), "--only", "homogat-seed1"]) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["homogat-seed1"]
    assert load_checkpoint(out / "homogat-seed1")["counters"]["update"] == 3


def test_a_cards_training_command_keeps_the_networks_kwargs():
    """A shipped card's `--set` line must rebuild the network it describes: a run with
    policy_kwargs (e.g. the authors' padded sum) is another model than the defaults."""
    import shlex

    from heightnav.rl.config import load_train_config
    from heightnav.ship import _train_command

    cfg = {"policy": "height_no_attn", "seed": 3, "total_steps": 1000,
           "policy_kwargs": {"sum_padding": True}}
    command = _train_command(cfg)
    sets = shlex.split(command.split("`--set ")[1].split("`")[0])
    rebuilt = load_train_config(None, sets)
    assert rebuilt.policy == "height_no_attn" and rebuilt.seed == 3
    assert rebuilt.policy_kwargs == {"sum_padding": True}
    assert "policy_kwargs" not in _train_command({**cfg, "policy_kwargs": {}})



def test_the_table2_sweep_keeps_the_recipe_its_rows_were_trained_with():
    """configs/table2_sweep.yaml names the 2026-12 recipe by its own file, so a faster
    default in height.yaml never changes the Table II rows: its settings equal the stored
    sweep's (training/table2_sweep/, the trials already trained), which it continues."""
    from pathlib import Path

    from heightnav.sweep import _same_sweep, load_spec

    root = Path(__file__).resolve().parents[1]
    spec = load_spec(root / "configs" / "table2_sweep.yaml")
    assert Path(spec["base"]).name == "height_2026-12.yaml"
    assert _same_sweep(spec) == _same_sweep(load_spec(root / "training" / "table2_sweep"
                                                      / "sweep.yaml"))


def test_a_grid_over_whole_kwargs_dicts_names_each_trial_by_its_pairs(tmp_path):
    """A grid over whole policy_kwargs dicts (one mend at a time) names each trial by its
    key=value pairs, {} as 'defaults', and passes each dict on unchanged."""
    from heightnav.sweep import load_spec, trials

    _base(tmp_path)
    kwargs = [{"hh_heads": 2, "human_embed_size": 32}, {}]  # the helper sorts keys
    grid = trials(load_spec(_spec(tmp_path, {"policy": ["height"],
                                             "set": {"policy_kwargs": kwargs}})), tmp_path)
    assert [t.name for t in grid] == [
        "height-policy_kwargs=hh_heads=2,human_embed_size=32", "height-policy_kwargs=defaults"]
    for t, kw in zip(grid, kwargs, strict=True):
        assert f"policy_kwargs={json.dumps(kw)}" in t.overrides


def test_every_shipped_sweep_spec_validates_its_trials(tmp_path):
    """Each sweep spec among the configs (a file with a grid) expands into trials that all
    load as training configs, the network's own sensors included (the faithful DRL-VO's
    velocity channels need the grid its network turns on)."""
    from pathlib import Path

    import yaml

    from heightnav.sweep import load_spec, trials

    root = Path(__file__).resolve().parents[1] / "configs"
    specs = [p for p in sorted(root.glob("*.yaml"))
             if "grid" in (yaml.safe_load(p.read_text()) or {})]
    assert any(p.name == "table2_faithful_drl_vo.yaml" for p in specs)
    for path in specs:
        assert trials(load_spec(path), tmp_path / path.stem), path.name


def test_trials_start_from_the_specs_init_weights_kept_with_the_sweep(tmp_path):
    """``init``: per policy, each fresh trial trains from those weights (``--init``); the
    sweep folder keeps copies, so it goes on (and packs) without the originals."""
    import pytest
    import torch

    from heightnav.rl.config import load_train_config
    from heightnav.rl.trainer import Trainer
    from heightnav.sweep import SweepError, _spec_for, _train_cmd, pack_sweep, trials

    base = _base(tmp_path, ppo={"num_minibatches": 2, "epochs": 1, "learning_rate": 1e-9},
                 total_steps=128)
    start = tmp_path / "start"
    Trainer(load_train_config(str(base), ["seed=7"]), start, progress=False).train()
    weights = load_checkpoint(start)["model"]
    spec = _spec(tmp_path, {"policy": ["height"], "seed": [0]},
                 init={"height": "start/checkpoints/latest.pt"})
    out = tmp_path / "sweep"
    (trial,) = trials(_spec_for(spec, out), out)
    assert (out / "init_height.pt").read_bytes() == \
        (start / "checkpoints" / "latest.pt").read_bytes()
    assert trial.init == (out / "init_height.pt").resolve()
    cmd = _train_cmd(_spec_for(None, out), trial)
    assert cmd[cmd.index("--init") + 1] == str(trial.init)
    import shutil
    shutil.rmtree(start)
    proc = _sweep(str(out))
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    trained = load_checkpoint(trial.folder)["model"]
    # one update at a learning rate of 1e-9: the init weights, not seed 0's own
    assert all(torch.allclose(trained[k], weights[k], atol=1e-6) for k in weights)
    assert not torch.allclose(trained["actor_out.weight"], Trainer(
        load_train_config(str(base), ["seed=0"]), tmp_path / "fresh",
        progress=False).net.state_dict()["actor_out.weight"])
    pack_sweep(out, tmp_path / "packed")
    assert (tmp_path / "packed" / "init_height.pt").is_file()
    bad = _spec(tmp_path, {"policy": ["homogat"]}, init={"height": str(out / "init_height.pt")})
    with pytest.raises(SweepError, match="no checkpoint for its policy 'homogat'"):
        trials(_spec_for(bad, tmp_path / "other"), tmp_path / "other")
