"""benchmarks/train_to_quality.py's reading of learning curves: the first evaluation
whose 2-point moving average reaches a threshold, medians over seeds with seeds that
never reach it ordered last, and wall time from the side-by-side speed."""

import importlib.util
from pathlib import Path

import pytest

_path = Path(__file__).resolve().parents[1] / "benchmarks" / "train_to_quality.py"
_spec = importlib.util.spec_from_file_location("train_to_quality", _path)
ttq = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ttq)


def test_steps_to_reach_uses_the_moving_average_of_two_evaluations():
    curve = [(1, 0.70), (2, 0.86), (3, 0.78), (4, 0.84), (5, 0.87), (6, 0.90)]
    # one evaluation at 0.86 is not enough: (0.70 + 0.86) / 2 = 0.78
    assert ttq.steps_to_reach(curve, 0.80) == 3  # (0.86 + 0.78) / 2 = 0.82
    assert ttq.steps_to_reach(curve, 0.85) == 5  # (0.84 + 0.87) / 2 = 0.855
    assert ttq.steps_to_reach(curve, 0.95) is None
    assert ttq.steps_to_reach(curve, 0.85, window=1) == 2
    assert ttq.steps_to_reach([], 0.5) is None


def test_the_summary_takes_medians_over_seeds_and_wall_time_from_the_speed():
    fast = {0: [(1_000_000, 0.82), (2_000_000, 0.86), (3_000_000, 0.88)],
            1: [(1_000_000, 0.70), (2_000_000, 0.84), (3_000_000, 0.90)],
            2: [(1_000_000, 0.50), (2_000_000, 0.60), (3_000_000, 0.70)]}
    slow = {0: [(1_000_000, 0.50), (2_000_000, 0.60)], 1: [(1_000_000, 0.55),
                                                         (2_000_000, 0.62)]}
    table = ttq.summarize({"fast.yaml": fast, "slow.yaml": slow},
                          {"fast.yaml": 1000.0, "slow.yaml": 500.0},
                          {"fast.yaml": 3_000_000, "slow.yaml": 2_000_000})
    row = next(ln for ln in table.splitlines() if ln.startswith("| fast |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    # to 0.80: seeds reach at 2M, 3M and never -> median 3M; 3M steps at 1000/s = 3,000 s
    assert cells[1] == "3" and cells[2] == "3M"
    assert cells[3] == "3.0M" and cells[5] == "3,000"
    # to 0.85: 2M, 3M (0.87), never -> 3M
    assert cells[4] == "3.0M"
    assert cells[7] == "0.880" and cells[8] == "1,000"
    slow_row = next(ln for ln in table.splitlines() if ln.startswith("| slow |"))
    assert slow_row.count(">budget") == 4
    # a recipe none of whose runs exists yet is "not run", never "beyond the budget"
    table = ttq.summarize({"fast.yaml": fast, "slow.yaml": {}},
                          {"fast.yaml": 1000.0, "slow.yaml": 500.0},
                          {"fast.yaml": 3_000_000, "slow.yaml": 2_000_000})
    slow_row = next(ln for ln in table.splitlines() if ln.startswith("| slow |"))
    assert ">budget" not in slow_row and slow_row.count("not run") == 5


def test_it_refuses_too_few_seeds_or_validation_episodes(tmp_path, capsys):
    for argv in (["--seeds", "0"], ["--eval-episodes", "100"]):
        with pytest.raises(SystemExit):
            ttq.main([str(tmp_path), "--recipe", "height", *argv])
        assert ">= 2 seeds and >= 200 validation episodes" in capsys.readouterr().err


def test_given_speeds_replace_the_measurement_and_bad_ones_are_refused(tmp_path, capsys,
                                                                          monkeypatch):
    run = tmp_path / "height-seed0"
    run.mkdir()
    (run / "eval.csv").write_text("update,timesteps,success_rate\n1,1000,0.9\n2,2000,0.9\n")
    monkeypatch.setattr(ttq, "measure_speed",
                        lambda recipes, *a: pytest.fail("measured anyway") if recipes else {})
    assert ttq.main([str(tmp_path), "--recipe", "height", "--skip-training",
                     "--fps", "height=500"]) == 0
    rows = (tmp_path / "curves.csv").read_text().splitlines()
    assert rows[1].split(",")[3] == "2.0"  # 1000 steps at 500 env-steps/s
    for bad in ("height=0", "height=fast", "other=100"):
        with pytest.raises(SystemExit):
            ttq.main([str(tmp_path), "--recipe", "height", "--skip-training", "--fps", bad])
        assert "--fps" in capsys.readouterr().err
