"""The light install: every shipped model runs with torch absent (a subprocess with torch
made unimportable), and the Python API (``heightnav.load(...).predict``) acts as the
episode runner does. ``bash dev/light_install.sh`` checks the real thing: a fresh venv
without torch."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import heightnav
from heightnav.policies.episodes import run_episodes
from heightnav.policies.spec import resolve

NO_TORCH = "import sys\nsys.modules['torch'] = None  # torch unimportable\n"
TORCH_LOADED = ("loaded = [m for m, v in sys.modules.items() if v is not None and "
                "(m == 'torch' or m.startswith('torch.'))]\n"
                "assert not loaded, f'torch was imported: {loaded[:3]}'\n")


def run_without_torch(code: str, cwd) -> str:
    proc = subprocess.run([sys.executable, "-c", NO_TORCH + textwrap.dedent(code)
                           + TORCH_LOADED], cwd=cwd, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return proc.stdout


def api_episode(name: str, seed: int, runtime: str = "auto") -> tuple[str, int]:
    policy = heightnav.load(name, runtime=runtime)
    env = policy.make_env("train")
    obs, _ = env.reset(seed=seed)
    state, start = None, True
    while True:
        action, state = policy.predict(obs, state, episode_start=start)
        obs, _, terminated, truncated, info = env.step(action)
        start = False
        if terminated or truncated:
            return info["episode"]["outcome"], info["episode"]["steps"]


EPISODES = [("height", 3), ("astar_cnn", 5), ("dsrnn", 1), ("dwa", 2)]


def test_the_python_api_runs_shipped_models_and_planners_without_torch(tmp_path):
    """``heightnav.load`` + ``make_env`` + ``predict`` with torch absent give the episodes
    the torch runtime gives (outcome and length), for a HEIGHT model, a network reading
    planner inputs, the recurrent-per-slot DS-RNN and a planner."""
    out = run_without_torch(f"""
        import json, sys
        sys.path.insert(0, {str(__file__.rsplit('/', 1)[0])!r})
        from test_light_install import EPISODES, api_episode
        print(json.dumps([api_episode(n, s) for n, s in EPISODES]))
    """, tmp_path)
    without = [tuple(x) for x in json.loads(out.strip().splitlines()[-1])]
    with_torch = [api_episode(n, s, runtime="torch" if n != "dwa" else "auto")
                  for n, s in EPISODES]
    assert without == with_torch


def test_the_commands_run_without_torch_and_training_says_what_to_install(tmp_path):
    out = run_without_torch("""
        from heightnav.cli import main
        from heightnav.deploy.controller import load_runtime
        codes = {
            "demo": main(["demo", "--out", "demo.png"]),
            "eval": main(["eval", "--policy", "homogat", "--episodes", "3", "--no-progress",
                          "--json", "e.json"]),
            "render": main(["render", "--policy", "drl_vo", "--max-steps", "5",
                            "--out", "r.png"]),
            "view": main(["view", "--policy", "height", "--seeds", "0", "--out", "v.html"]),
            "models": main(["models"]),
            "train": main(["train", "--set", "total_steps=64"]),
            "export": main(["export", "height", "--format", "onnx", "--out", "h.onnx"]),
        }
        runtime = load_runtime("dsrnn")  # the ROS node's loader
        print("ROS runtime keys", runtime.obs_keys)
        print("CODES", codes)
    """, tmp_path)
    codes = eval(out.split("CODES", 1)[1].strip())
    assert codes == {"demo": 0, "eval": 0, "render": 0, "view": 0, "models": 0,
                     "train": 2, "export": 2}, out
    for name in ("demo.png", "e.json", "r.png", "v.html"):
        assert (tmp_path / name).stat().st_size > 0
    results = json.loads((tmp_path / "e.json").read_text())
    assert len(results["scenarios"]["train"]["records"]) == 3
    assert "obstacle_vertices" in out  # DS-RNN's inputs through the NumPy runtime


def test_without_torch_a_command_that_needs_it_names_the_extra(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", NO_TORCH + "from heightnav.cli import main\n"
         "sys.exit(main(['train', '--set', 'total_steps=64']))"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert "heightnav[train]" in proc.stderr and "Traceback" not in proc.stderr


def test_predict_on_a_batch_equals_predict_on_each_observation():
    policy = heightnav.load("homogat", runtime="numpy")
    venv = policy.make_env("train", num_envs=3)
    obs, _ = venv.reset(seed=[4, 5, 6])
    batched, state = policy.predict(obs)
    assert state.shape == (3, policy.network.hidden_size)
    one_by_one = [policy.predict({k: v[i] for k, v in obs.items()})[0] for i in range(3)]
    assert list(batched) == one_by_one and all(isinstance(a, int) for a in one_by_one)


def test_predict_explains_a_policy_that_needs_its_env():
    dwa = heightnav.load("dwa")
    obs, _ = heightnav.make_env("train").reset(seed=0)
    with pytest.raises(RuntimeError, match="make_env"):
        dwa.predict(obs)
    astar_cnn = heightnav.load("astar_cnn", runtime="numpy")
    with pytest.raises(RuntimeError, match="planner inputs"):
        astar_cnn.predict(obs)
    dsrnn = heightnav.load("dsrnn", runtime="numpy")
    with pytest.raises(ValueError, match="sensors the env lacks"):
        dsrnn.bind(heightnav.make_env("train"))
    with pytest.raises(FileNotFoundError, match="not a planner"):
        heightnav.load("no_such_model")
    with pytest.raises(ValueError, match="runtime"):
        heightnav.load("height", runtime="tensorflow")


def test_sampled_actions_follow_the_seed():
    policy_a = heightnav.load("height", runtime="numpy", seed=7)
    policy_b = heightnav.load("height", runtime="numpy", seed=7)
    obs, _ = policy_a.make_env("train", num_envs=16).reset(seed=list(range(16)))
    a, _ = policy_a.predict(obs, deterministic=False)
    b, _ = policy_b.predict(obs, deterministic=False)
    assert np.array_equal(a, b) and a.shape == (16,)


def test_sampled_actions_have_the_softmax_frequencies():
    from heightnav.policies.protocol import sample_actions

    logits = np.tile([0.0, np.log(3.0), -np.inf], (20_000, 1))
    drawn = sample_actions(logits, np.random.default_rng(0))
    assert set(np.unique(drawn)) == {0, 1}  # never an action of probability 0
    assert abs((drawn == 1).mean() - 0.75) < 0.015


def test_the_api_episode_is_the_episode_runner_s():
    """The Gymnasium loop through ``predict`` and ``heightnav eval``'s runner give the
    same episode (the runner's record is what Table II counts)."""
    r = resolve("height", "train", runtime="numpy")
    record = run_episodes(r.policy, r.scenario, [11], num_envs=1, shortest_paths=False)[0]
    assert api_episode("height", 11, runtime="numpy") == (record["outcome"], record["steps"])


def test_the_example_gymnasium_loop_runs(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "gymnasium_loop.py"
    proc = subprocess.run([sys.executable, str(example), "--episodes", "1"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = [line for line in proc.stdout.splitlines() if "seed 0" in line]
    assert [line.split()[0] for line in lines] == ["height", "dwa"]
    assert all("success" in line for line in lines)  # both reach the goal of seed 0
