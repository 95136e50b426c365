import imageio.v2 as imageio
import numpy as np
import pytest

from heightnav.cli import main


def test_demo_runs_a_real_episode_and_writes_a_gif(tmp_path, capsys):
    out = tmp_path / "demo.gif"
    assert main(["demo", "--out", str(out), "--seed", "1"]) == 0
    frames = imageio.mimread(out)
    assert len(frames) > 10 and frames[0].shape[2] in (3, 4)
    text = capsys.readouterr().out
    assert "episode:" in text and "steps" in text


def test_render_png_strip_and_bad_input(tmp_path, capsys):
    out = tmp_path / "strip.png"
    assert main(["render", "--seed", "3", "--max-steps", "20", "--out", str(out)]) == 0
    img = imageio.imread(out)
    assert img.shape[1] > img.shape[0]  # several frames side by side
    assert main(["render", "--scenario", "nope", "--out", str(out)]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["render", "--set", "humans.radius=-1", "--out", str(out)]) == 2


def test_render_networks_with_attention_side_by_side(tmp_path, capsys):
    single = tmp_path / "one.png"
    assert main(["render", "--policy", "height", "--seed", "2", "--max-steps", "3",
                 "--out", str(single)]) == 0
    both = tmp_path / "both.png"
    assert main(["render", "--policy", "height,dwa", "--seed", "2", "--max-steps", "3",
                 "--out", str(both)]) == 0
    one, two = imageio.imread(single), imageio.imread(both)
    assert two.shape[1] == 2 * one.shape[1] and two.shape[0] == one.shape[0]
    assert main(["render", "--policy", "nope.pt", "--out", str(both)]) == 2
    assert "not a planner" in capsys.readouterr().err


def test_policy_specs_name_shipped_models_and_never_an_untrained_network_by_accident(
        monkeypatch, tmp_path):
    import pytest
    import torch

    from heightnav.core.checkpoint import shipped_checkpoint, shipped_names
    from heightnav.policies.spec import load_policy, resolve

    assert {"height", "height_hallway"} <= set(shipped_names())
    shipped = resolve("height", "train")
    stored, _ = load_policy(shipped_checkpoint("height"))
    for (name, p), q in zip(shipped.policy.state_dict().items(),
                            stored.state_dict().values(), strict=True):
        assert torch.equal(p, q), name  # the package's weights, not a fresh network
    assert shipped.label == "height"
    fresh = resolve("untrained:height", "train")
    assert fresh.label == "height (untrained)"
    assert not torch.equal(next(iter(fresh.policy.parameters())),
                           next(iter(shipped.policy.parameters())))
    import heightnav.modelfile as modelfile

    with monkeypatch.context() as patch:  # a package that ships no homogat
        patch.setattr(modelfile, "SHIPPED_DIR", tmp_path)
        with pytest.raises(FileNotFoundError, match="untrained:homogat"):
            resolve("homogat", "train")  # say so, offer the explicit form
    with pytest.raises(ValueError, match="not a network"):
        resolve("untrained:dwa", "train")
    assert resolve("dwa", "train").label == "dwa"


def test_every_shipped_model_loads_and_drives_a_seeded_episode_on_its_scenario():
    from pathlib import Path

    from heightnav.core.checkpoint import load_checkpoint, shipped_names
    from heightnav.policies.spec import resolve
    from heightnav.viz.recording import play_episode

    # the package's named models and the repo's other shipped ones (extra seeds of Table
    # II's methods, the padded "No attn"): models/<name>/<name>.npz, driven by path
    repo_models = Path(__file__).resolve().parents[1] / "models"
    repo_only = sorted(p for p in repo_models.glob("*/*.npz") if p.stem == p.parent.name)
    assert any("_seed" in p.stem for p in repo_only), repo_only  # the glob finds them
    assert not {p.stem for p in repo_only} & set(shipped_names())  # each model once
    for name in [*shipped_names(), *map(str, repo_only)]:
        scenario = load_checkpoint(name)["scenario"]["name"]
        r = resolve(name, scenario)
        paths = []
        for seed in (0, 0, 1):
            path = []
            play_episode(r.env, r.policy, seed, max_steps=40,
                         on_step=lambda v, path=path: path.append(v.env.state.pos[0, -1].copy()))
            paths.append(np.array(path))
        np.testing.assert_array_equal(paths[0], paths[1])  # same seed, same episode
        assert not np.array_equal(paths[0][0], paths[2][0]), name  # another seed, another
        assert np.linalg.norm(paths[0][-1] - paths[0][0]) > 0.3, name  # it drives


ZERO_HUMANS = ["humans.count_min=0", "humans.count_max=0", "humans.static_min=0",
               "humans.static_max=0"]


def test_a_world_without_humans_runs_everywhere(tmp_path, capsys):
    """A legal world with no people: every planner and network drives it, the renderer
    draws it, the Gymnasium spaces hold it (an empty human set) and check_env passes."""
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    from heightnav.policies import NETWORKS, PLANNERS
    from heightnav.policies.spec import resolve
    from heightnav.viz import viewer
    from heightnav.viz.recording import play_episode

    for name in [*PLANNERS, *(n for n in NETWORKS if n != "dsrnn_circles")]:
        spec = name if name in PLANNERS else f"untrained:{name}"
        r = resolve(spec, "train", ZERO_HUMANS)
        assert r.env.world.max_humans == 0
        play_episode(r.env, r.policy, 3, max_steps=15)  # no error is the assertion
    out = tmp_path / "z.png"
    assert main(["render", "--policy", "goal_seeker,height", "--seed", "1", "--max-steps",
                 "4", "--set", *ZERO_HUMANS, "--out", str(out)]) == 0
    assert "still running after 4 steps" in capsys.readouterr().out and out.exists()
    episodes = viewer.record("goal_seeker", "train", [0], ZERO_HUMANS)
    assert viewer.write_page(episodes, tmp_path / "z.html", "zero").exists()
    env = gymnasium.make("heightnav/CrowdNav-v0", scenario="train", overrides=ZERO_HUMANS)
    assert env.observation_space["human_mask"].shape == (0,)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("argv, says", [
    (["render", "--fps", "0"], "argument --fps: 0 must be >= 1"),
    (["render", "--fps", "-3"], "argument --fps: -3 must be >= 1"),
    (["render", "--max-steps", "0"], "argument --max-steps: 0 must be >= 1"),
    (["render", "--max-steps", "-5"], "argument --max-steps"),
    (["render", "--seed", "-1"], "argument --seed: -1 must be in [0, 9223372036854775807]"),
    (["render", "--seed", str(2**70)], "argument --seed"),
    (["render", "--seed", "1.5"], "is not an integer"),
    (["render", "--out", "/proc/x.gif"], "cannot write in '/proc'"),
    (["render", "--out", "ep.avi"], "must end in .gif, .mp4, .png"),
    (["demo", "--seed", "-2"], "argument --seed"),
    (["demo", "--out", "demo.txt"], "must end in"),
    (["eval", "--policy", "dwa", "--episodes", "-5"], "argument --episodes: -5 must be >= 1"),
    (["eval", "--policy", "dwa", "--episodes", "0"], "argument --episodes"),
    (["eval", "--policy", "dwa", "--num-envs", "0"], "argument --num-envs"),
    (["eval", "--policy", "dwa", "--num-envs", "-1"], "argument --num-envs"),
    (["eval", "--policy", "dwa", "--json", ""], "argument --json: an empty path"),
    (["eval", "--policy", "dwa", "--json", "out.yaml"], "must end in .json"),
    (["eval", "--policy", "dwa", "--csv", "out.json"], "must end in .csv"),
    (["eval", "--policy", "dwa", "--threads", "0"], "argument --threads"),
    (["eval", "--policy", "dwa", "--seed-offset", "-1"], "argument --seed-offset"),
    (["view", "x.json", "--limit", "-1"], "argument --limit: -1 must be >= 1"),
    (["view", "x.json", "--out", "page.txt"], "must end in .html"),
    (["bench", "sim", "--batch-sizes", "1,a"], "'a' is not an integer"),
    (["bench", "sim", "--batch-sizes", "0,16"], "0 must be >= 1"),
    (["bench", "sim", "--batch-sizes", "16,"], "comma-separated integers"),
    (["bench", "train", "--updates", "0"], "argument --updates"),
    (["sweep", "x.yaml", "--max-parallel", "0"], "argument --max-parallel"),
    (["ros", "bridge", "--duration", "-1"], "argument --duration"),
    (["ros", "bridge", "--duration", "nan"], "must be finite"),
    (["plot-curve", "run", "--out", "curve.txt"], "must end in .png, .pdf, .svg"),
])
def test_bad_arguments_are_refused_before_any_work(argv, says, capsys, tmp_path,
                                                   monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"heightnav {argv[0]}: error: " in err and says in err, err
    assert "Traceback" not in err


def test_scenarios_show_prints_a_yaml_file_that_loads(tmp_path, capsys):
    from heightnav.config import load_scenario

    assert main(["scenarios", "--show", "more_crowded"]) == 0
    path = tmp_path / "my.yaml"
    path.write_text(capsys.readouterr().out)
    assert load_scenario(path).to_dict() == {**load_scenario("more_crowded").to_dict(),
                                             "name": "more_crowded"}
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing set\n")
    assert main(["render", "--scenario", str(empty), "--out", str(tmp_path / "e.png")]) == 2
    assert "is empty" in capsys.readouterr().err


def test_every_command_has_help_with_defaults_and_a_version(capsys):
    from heightnav._version import __version__
    from heightnav.cli import build_parser

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == \
        f"heightnav {__version__}"
    commands = build_parser()._subparsers._group_actions[0].choices
    for name in commands:
        with pytest.raises(SystemExit):
            main([name, "--help"])
        assert "usage: heightnav" in capsys.readouterr().out, name
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "frames per second (default: 10)" in text
    assert "the episode's seed (default: 0)" in text


def test_every_flag_of_every_command_has_help_text():
    import argparse

    from heightnav.cli import build_parser

    missing = []

    def walk(parser, path):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, [*path, name])
            elif not isinstance(action, argparse._HelpAction) and not action.help:
                missing.append(f"{' '.join(path)} {action.option_strings or action.dest}")

    walk(build_parser(), ["heightnav"])
    assert not missing, missing


def test_models_lists_every_shipped_model_and_planner(capsys):
    from heightnav.cli import main
    from heightnav.modelfile import shipped_names
    from heightnav.policies import PLANNERS

    assert main(["models"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0] for line in out.splitlines() if line.startswith("  ")}
    assert rows == set(shipped_names()) | set(PLANNERS)
    assert "height_robust    height" in out  # a model's network beside its name


def test_plot_curve_writes_beside_the_run(tmp_path):
    import shutil
    from pathlib import Path

    from heightnav.cli import main

    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(Path(__file__).resolve().parents[1] / "models" / "height" / "run" /
                "progress.csv", run / "progress.csv")
    assert main(["plot-curve", str(run)]) == 0
    assert (run / "learning_curve.png").stat().st_size > 0
    assert not (tmp_path / "learning_curve.png").exists()


def test_a_reader_that_leaves_early_is_no_error():
    import subprocess
    import sys

    proc = subprocess.run(f"{sys.executable} -m heightnav.cli models | head -1", shell=True,
                          capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith("shipped models") and proc.stderr == "", proc.stderr
