import imageio.v2 as imageio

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
    assert "neither a registered policy" in capsys.readouterr().err
