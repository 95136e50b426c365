"""Faults a user meets through the public CLI and config: run folders in use, interrupted
runs, unwritable outputs, test seeds moved onto training seeds, bad configuration values.
(The ROS node's faults: test_ros_faults.py.)"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from heightnav.config import ConfigError, load_scenario
from heightnav.rl.config import load_train_config
from heightnav.rl.trainer import lock_run_dir

CLI = [sys.executable, "-m", "heightnav.cli"]
TINY = ["scenario_overrides=[world.arena_size=6, world.max_steps=40, humans.count_min=0, "
        "humans.count_max=0, humans.static_max=0, humans.circle_radius=2, "
        "sensors.max_humans=1, obstacles.count_min=0, obstacles.count_max=1, "
        "robot.goal_dist_min=1.5, robot.goal_dist_max=2.5]",
        "num_envs=4", "rollout_steps=8", "eval_every=0", "ppo.num_minibatches=1",
        "policy_kwargs={human_embed_size: 32, hh_heads: 2, head_sizes: [64, 64]}"]


def _cli(*args, timeout=120):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def test_a_run_folder_is_locked_by_its_trainer(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    held = lock_run_dir(out)
    try:
        r = _cli("train", "--out", str(out), "--no-progress", "--set", *TINY, "total_steps=64")
        assert r.returncode == 2 and "in use by a running heightnav train" in r.stderr
        assert f"pid {os.getpid()}" in r.stderr and "Traceback" not in r.stderr
    finally:
        held.close()
    # a lock left by a dead process is no lock
    code = ("import sys, time; from pathlib import Path; from heightnav.rl.trainer import "
            "lock_run_dir; h = lock_run_dir(Path(sys.argv[1])); print('locked', flush=True); "
            "time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE,
                              text=True)
    assert holder.stdout.readline().strip() == "locked"
    with pytest.raises(RuntimeError, match="in use"):
        lock_run_dir(out)
    holder.kill()
    holder.wait()
    lock_run_dir(out).close()


def test_an_interrupted_training_exits_non_zero_and_resumes(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([*CLI, "train", "--out", str(out), "--no-progress", "--set", *TINY,
                             "total_steps=10000000", "checkpoint_every=1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out / "checkpoints" / "latest.pt").exists():
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, (stdout, stderr)
    assert json.loads(stdout.strip().splitlines()[-1])["stopped_by_signal"] == signal.SIGINT
    assert (out / "checkpoints" / "latest.pt").exists()


def test_eval_checks_its_outputs_before_any_episode(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("")
    t0 = time.monotonic()
    r = _cli("eval", "--policy", "goal_seeker", "--episodes", "5000", "--no-progress",
             "--json", str(blocked / "x.json"))
    assert r.returncode == 2 and "x.json" in r.stderr and "Traceback" not in r.stderr
    assert time.monotonic() - t0 < 60  # refused before running 5000 episodes
    r = _cli("eval", "--policy", "goal_seeker", "--episodes", "2", "--no-progress",
             "--seed-offset", "-1000000000000")
    assert r.returncode == 2 and "seed-offset" in r.stderr
    out = tmp_path / "res.json"
    r = _cli("eval", "--policy", "goal_seeker", "--episodes", "3", "--no-progress",
             "--scenario", "all", "--json", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["partial"] is False and len(data["scenarios"]) == 5


@pytest.mark.parametrize("override, field", [
    ("world.arena_size=.inf", "world.arena_size"),
    ("humans.pref_speed_max=.inf", "humans.pref_speed_max"),
    ("humans.circle_radius=-1", "humans.circle_radius"),
    ("robot.goal_dist_min=-5", "robot.goal_dist_min"),
    ("humans.goal_tolerance=-0.1", "humans.goal_tolerance"),
    ("humans.count_max=1000000", "humans.count_max"),
    ("robot.max_speed=[1", "robot.max_speed"),
    ("robot.max_speed=fast", "robot.max_speed"),
])
def test_bad_scenario_values_name_the_field(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_scenario("train", [override])


def test_numbers_in_exponent_notation_and_bad_files(tmp_path):
    cfg = load_train_config("configs/height.yaml", ["total_steps=2e7", "ppo.learning_rate=1e-4"])
    assert cfg.total_steps == 20_000_000 and cfg.ppo.learning_rate == 1e-4
    for body in ("- a\n- b\n", "just a string\n"):
        path = tmp_path / "s.yaml"
        path.write_text(body)
        with pytest.raises(ConfigError, match="top level"):
            load_scenario(path)
        with pytest.raises(ConfigError, match="top level"):
            load_train_config(path)
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump({"robot": {"wheel_noise_std": "1.5e-1"}}))
    assert load_scenario(path).robot.wheel_noise_std == 0.15


def test_a_new_run_removes_temp_files_a_killed_writer_left(tmp_path):
    out = tmp_path / "run"
    (out / "checkpoints").mkdir(parents=True)
    stray = out / "checkpoints" / ".latest.pt.tmp12345"
    stray.write_bytes(b"half a checkpoint")
    keep = out / "checkpoints" / "notes.txt"
    keep.write_text("mine")
    r = _cli("train", "--out", str(out), "--no-progress", "--set", *TINY, "total_steps=32")
    assert r.returncode == 0, r.stderr
    assert not stray.exists() and keep.exists()
    assert (out / "checkpoints" / "latest.pt").exists()


def test_eval_refuses_a_scenario_whose_episodes_fall_back_unless_asked(tmp_path):
    """A start-goal distance no free pair in the arena can have: every episode would put
    the robot on the default line and score as if it were the scenario. Refused before
    any episode runs; with --allow-fallbacks it runs and the summary says so."""
    from heightnav.eval.evaluate import check_placements

    cfg = load_scenario("train", ["robot.goal_dist_min=11", "robot.goal_dist_max=11.5"])
    path = tmp_path / "far_goal.yaml"
    path.write_text(yaml.safe_dump(cfg.to_dict()))
    r = _cli("eval", "--policy", "goal_seeker", "--episodes", "20", "--no-progress",
             "--scenario", str(path))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "20 of 20 test episodes could not be generated" in r.stderr
    assert "robot_placement_failed in 20" in r.stderr and "--allow-fallbacks" in r.stderr
    out = tmp_path / "res.json"
    r = _cli("eval", "--policy", "goal_seeker", "--episodes", "20", "--no-progress",
             "--scenario", str(path), "--allow-fallbacks", "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert "robot_placement_failed 20 of 20" in r.stdout
    summary = json.loads(out.read_text())["scenarios"][str(path)]
    assert summary["fallback_episodes"]["robot_placement_failed"] == 20
    # a shipped scenario passes the check (its relaxations are not severe)
    counts = check_placements(load_scenario("train"), np.arange(200))
    assert "robot_placement_failed" not in counts
