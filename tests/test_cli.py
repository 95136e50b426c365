import imageio.v2 as imageio
import numpy as np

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

    from heightnav.policies.spec import resolve
    from heightnav.rl.checkpoint import load_policy, shipped_checkpoint, shipped_names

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
    import heightnav.rl.checkpoint as checkpoint

    with monkeypatch.context() as patch:  # a package that ships no homogat
        patch.setattr(checkpoint, "SHIPPED_DIR", tmp_path)
        with pytest.raises(FileNotFoundError, match="untrained:homogat"):
            resolve("homogat", "train")  # say so, offer the explicit form
    with pytest.raises(ValueError, match="not a network"):
        resolve("untrained:dwa", "train")
    assert resolve("dwa", "train").label == "dwa"


def test_every_shipped_model_loads_and_drives_a_seeded_episode_on_its_scenario():
    from pathlib import Path

    from heightnav.policies.spec import resolve
    from heightnav.rl.checkpoint import load_checkpoint, shipped_names
    from heightnav.viz.recording import play_episode

    # the package's named models and the repo's other shipped ones (extra seeds of Table
    # II's methods, the padded "No attn"): models/<name>/<name>.pt, driven by path
    repo_models = Path(__file__).resolve().parents[1] / "models"
    repo_only = sorted(p for p in repo_models.glob("*/*.pt") if p.stem == p.parent.name)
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
