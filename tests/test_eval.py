"""Metrics and the episode runner; ``heightnav train`` -> ``heightnav eval`` end to end."""

import json

import pytest

from heightnav.cli import main
from heightnav.config import load_scenario
from heightnav.core.metrics import mean_and_sem, summarize, wilson_interval
from heightnav.policies import make
from heightnav.policies.episodes import run_episodes
from heightnav.sim.env import BatchedNavEnv


def test_wilson_interval_known_values():
    # 8 of 10: the textbook Wilson 95% interval is (0.490, 0.943)
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = wilson_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)
    assert mean_and_sem([1.0, 2.0, 3.0]) == pytest.approx((2.0, 1 / 3**0.5))


def test_summarize_hand_computed_records():
    def rec(outcome, t, length):
        return {"outcome": outcome, "nav_time": t, "path_length": length, "return": 1.0}
    s = summarize([rec("success", 10.0, 5.0), rec("success", 20.0, 7.0),
                   rec("collision_human", 3.0, 1.0), rec("collision_wall", 2.0, 1.0),
                   rec("timeout", 49.1, 3.0)])
    assert s["episodes"] == 5
    assert s["success_rate"] == 0.4 and s["collision_rate"] == 0.4
    assert s["human_collision_rate"] == 0.2 and s["wall_collision_rate"] == 0.2
    assert s["obstacle_collision_rate"] == 0.0 and s["timeout_rate"] == 0.2
    assert s["nav_time"] == 15.0 and s["path_length"] == 6.0  # successful episodes only


def test_runner_gives_the_same_records_at_any_batch_size():
    planner = make("goal_seeker", BatchedNavEnv("train", 1))
    seeds = [5, 6, 7, 8, 9]
    a = run_episodes(planner, "train", seeds, num_envs=1)
    b = run_episodes(planner, "train", seeds, num_envs=3)
    assert [r["seed"] for r in a] == seeds
    strip = [{k: v for k, v in r.items() if k != "env"} for r in a]
    assert strip == [{k: v for k, v in r.items() if k != "env"} for r in b]


def test_runner_records_each_wanted_seed_and_no_filler_episode():
    """An env whose seed list has run out runs unrecorded filler episodes; one that ends
    before a wanted episode must neither be returned nor end the run early."""
    from heightnav.core.runner import FILLER_SEED_BASE

    planner = make("goal_seeker", BatchedNavEnv("train", 1))
    first = run_episodes(planner, "train", list(range(10)), num_envs=1, shortest_paths=False)
    short = min(first, key=lambda r: r["steps"])
    long = max(first, key=lambda r: r["steps"])
    (filler,) = run_episodes(planner, "train", [FILLER_SEED_BASE], num_envs=1,
                             shortest_paths=False)
    # the short episode's env starts the first filler, which ends before the long one
    assert short["steps"] + filler["steps"] < long["steps"]
    both = run_episodes(planner, "train", [short["seed"], long["seed"]], num_envs=2,
                        shortest_paths=False)
    assert [(r["seed"], r["steps"]) for r in both] == [(short["seed"], short["steps"]),
                                                       (long["seed"], long["steps"])]


def test_train_then_eval_a_checkpoint_from_the_cli(tmp_path, capsys):
    run = tmp_path / "run"
    tiny = ["humans.count_min=1", "humans.count_max=2", "obstacles.count_min=1",
            "obstacles.count_max=2", "world.max_steps=40"]
    overrides = ["total_steps=256", "num_envs=8", "rollout_steps=16", "eval_every=0",
                 "ppo.num_minibatches=2", "ppo.epochs=1",
                 "scenario_overrides=[" + ",".join(f'"{o}"' for o in tiny) + "]"]
    assert main(["train", "--policy", "height", "--out", str(run), "--no-progress",
                 "--set", *overrides]) == 0
    assert (run / "checkpoints" / "latest.pt").exists()
    assert (run / "progress.csv").read_text().count("\n") == 3  # header + 2 updates
    out = tmp_path / "eval.json"
    assert main(["eval", "--policy", str(run / "checkpoints" / "latest.pt"), "--episodes", "3",
                 "--no-progress", "--json", str(out), "--name", "tiny-seed0"]) == 0
    data = json.loads(out.read_text())
    assert data["name"] == "tiny-seed0"  # what reports call it (default: the file's name)
    s = data["scenarios"]["train"]
    assert s["episodes"] == 3 and len(s["records"]) == 3
    assert s["success_rate"] + s["collision_rate"] + s["timeout_rate"] == pytest.approx(1.0)
    # a bad checkpoint path is a clear error, not a traceback
    assert main(["eval", "--policy", str(tmp_path / "nope.pt"), "--episodes", "1"]) == 2
    assert "not a planner" in capsys.readouterr().err


def test_report_marks_the_best_value_per_scenario(tmp_path):
    from heightnav.eval.report import report

    def result(name, succ, coll, time):
        m = {"episodes": 10, "success_rate": succ, "collision_rate": coll,
             "human_collision_rate": coll, "obstacle_collision_rate": 0.0,
             "wall_collision_rate": 0.0, "timeout_rate": 1 - succ - coll, "nav_time": time,
             "path_length": 6.0}
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"name": name, "scenarios": {"train": m}}))
        return path

    md = report([result("a", 0.9, 0.1, 20.0), result("b", 0.5, 0.3, 15.0)], tmp_path / "out")
    lines = [ln for ln in md.splitlines() if ln.startswith("| train")]
    assert "**0.90**" in lines[0] and "**0.10**" in lines[0] and "**15.00**" in lines[1]
    assert "**0.50**" not in lines[1]
    for name in ("table.md", "table.csv", "table.tex", "rates.png"):
        assert (tmp_path / "out" / name).exists()
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(ValueError, match="not a heightnav eval JSON"):
        report([bad])


@pytest.mark.parametrize("content, why", [
    (b"\xff\xfe\x00binary", "not a heightnav eval JSON"),
    (b'{"scenarios": {"train": {"success_rate": 0.5', "not a heightnav eval JSON"),
    (b'"scenarios"', "no 'scenarios' mapping"),
    (b'[{"scenarios": {}}]', "no 'scenarios' mapping"),
    (b'{"scenarios": ["train"]}', "no 'scenarios' mapping"),
    (b'{"scenarios": {"train": 0.9}}', "not a metrics mapping"),
    (b'{"name": 3, "scenarios": {}}', "'name' must be a string"),
])
def test_report_refuses_malformed_results_with_the_file_named(tmp_path, capsys, content,
                                                               why):
    bad = tmp_path / "bad.json"
    bad.write_bytes(content)
    assert main(["report", str(bad)]) == 2
    err = capsys.readouterr().err
    assert why in err and "bad.json" in err


def test_report_labels_a_partial_eval(tmp_path, capsys):
    from heightnav.eval.report import report

    m = {"episodes": 10, "success_rate": 0.5, "collision_rate": 0.2, "timeout_rate": 0.3}
    path = tmp_path / "run.json"
    path.write_text(json.dumps({"name": "height", "partial": True, "scenarios": {"train": m}}))
    md = report([path])
    assert "height (partial)" in md
    assert "partial eval" in capsys.readouterr().err


def test_network_records_do_not_depend_on_the_batch_size():
    import torch

    torch.manual_seed(0)
    net = make("height", scenario="train").eval()
    seeds = list(range(40, 46))
    over = ["world.max_steps=60"]
    a = run_episodes(net, "train", seeds, num_envs=1, overrides=over)
    b = run_episodes(net, "train", seeds, num_envs=4, overrides=over)
    strip = [{k: v for k, v in r.items() if k != "env"} for r in a]
    assert strip == [{k: v for k, v in r.items() if k != "env"} for r in b]


def test_checkpoint_selection_and_failure_rendering(tmp_path, capsys):
    run = tmp_path / "run"
    overrides = ["total_steps=512", "num_envs=8", "rollout_steps=16", "eval_every=0",
                 "checkpoint_every=1", "ppo.num_minibatches=2", "ppo.epochs=1",
                 'scenario_overrides=["world.max_steps=30"]']
    assert main(["train", "--out", str(run), "--no-progress", "--set", *overrides]) == 0
    assert len(list((run / "checkpoints").glob("update_*.pt"))) == 4
    fails = tmp_path / "fails"
    short = tmp_path / "short.yaml"
    load_scenario("train", ["world.max_steps=30"]).save(short)
    assert main(["eval", "--checkpoints", str(run), "--last", "2", "--select-episodes", "4",
                 "--episodes", "3", "--scenario", str(short), "--no-progress",
                 "--save-failures", str(fails),
                 "--max-failures", "2"]) == 0
    text = capsys.readouterr().out
    assert "selected" in text and "update_000000" in text
    assert 1 <= len(list(fails.glob("*.gif"))) <= 2  # 30-step episodes mostly time out


def test_exact_mcnemar_gives_the_textbook_values():
    from heightnav.eval.report import mcnemar_exact

    # b ~ Binomial(b + c, 1/2) under no difference; two-sided = 2 x the smaller tail
    assert mcnemar_exact(10, 0) == pytest.approx(2 / 2**10)
    assert mcnemar_exact(0, 10) == pytest.approx(2 / 2**10)
    assert mcnemar_exact(7, 2) == pytest.approx(2 * (1 + 9 + 36) / 2**9)  # 0.1797
    assert mcnemar_exact(5, 5) == 1.0 and mcnemar_exact(0, 0) == 1.0


def test_holm_correction_gives_the_textbook_answer():
    from heightnav.eval.report import holm_significant

    # m = 4: 0.005 <= 0.05/4 and 0.01 <= 0.05/3 hold, 0.03 > 0.05/2 stops the procedure
    # (0.04 is not tested, although 0.04 < 0.05: it would be without the correction)
    assert holm_significant([0.01, 0.04, 0.03, 0.005]) == [True, False, False, True]
    assert holm_significant([0.2, 0.01], alpha=0.05) == [False, True]
    assert holm_significant([0.03, 0.03], alpha=0.05) == [False, False]
    assert holm_significant([]) == []


def test_paired_report_and_seed_spread_on_a_constructed_example(tmp_path):
    from heightnav.eval.report import paired_success, report

    def records(successes):
        return [{"seed": 100 + i, "success": s} for i, s in enumerate(successes)]

    # 20 shared episodes: both succeed on 8, only A on 10, only B on 0, neither on 2
    a = [True] * 8 + [True] * 10 + [False] * 2
    b = [True] * 8 + [False] * 10 + [False] * 2
    t = paired_success(records(a), records(b))
    assert (t["pairs"], t["only_first"], t["only_second"]) == (20, 10, 0)
    assert t["difference"] == pytest.approx(0.5) and t["p_value"] == pytest.approx(2 / 1024)
    paths = []
    for name, succ, rate in (("height-seed0", a, 0.9), ("height-seed1", a, 0.7),
                             ("dsrnn-seed0", b, 0.4)):
        m = {"episodes": 20, "success_rate": rate, "collision_rate": 0.1,
             "timeout_rate": 0.0, "records": records(succ)}
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"name": name, "scenarios": {"train": m}}))
        paths.append(path)
    md = report(paths, paired_against="height-seed0")
    assert "| train | height | 2 | 0.800 | 0.141 |" in md  # sd of 0.9, 0.7 = 0.1414
    assert "| train | dsrnn | 1 |" not in md  # one seed has no spread to show
    assert "| train | dsrnn-seed0 | 20 | 10 | 0 | +0.500 | 0.00195 * † |" in md
    assert "| train | height-seed1 | 20 | 0 | 0 | +0.000 | 1 |" in md
    assert main(["report", *map(str, paths), "--paired-against", "nobody"]) == 2


def test_the_across_seeds_comparison_pairs_episodes_and_carries_the_seed_spread(tmp_path):
    import numpy as np

    from heightnav.eval.report import bootstrap_difference, report

    alternating = np.arange(200) % 2 == 0  # success on every other episode: 0.5
    # paired: two methods with the same outcome on every episode differ by exactly 0 in
    # every replicate (an unpaired bootstrap would give an interval around 0 instead)
    assert bootstrap_difference(alternating[None], alternating[None]) == (0.0, 0.0, 0.0)
    assert bootstrap_difference(np.ones((2, 200), bool), np.zeros((1, 200), bool)) == \
        (1.0, 1.0, 1.0)
    # the same mean (0.5 against 0.5) from two consistent seeds: episode noise only, the
    # interval is narrow ...
    steady = np.stack([alternating, ~alternating])
    point, low, high = bootstrap_difference(steady, alternating[None])
    assert point == 0.0 and -0.15 < low < 0 < high < 0.15
    # ... from one seed that always succeeds and one that never does: resampling the
    # seeds gives 0, 0.5 or 1 (1/4, 1/2, 1/4), so the interval spans about -0.5 to +0.5
    split = np.stack([np.ones(200, bool), np.zeros(200, bool)])
    point, low, high = bootstrap_difference(split, alternating[None])
    assert point == 0.0 and low < -0.4 and high > 0.4
    with pytest.raises(ValueError, match="same, non-empty episode set"):
        bootstrap_difference(split, alternating[None, :100])

    def write(name, scenarios):
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"name": name, "scenarios": {
            scen: {"episodes": len(succ), "success_rate": float(np.mean(succ)),
                   "records": [{"seed": 100 + i, "success": bool(v)}
                               for i, v in enumerate(succ)]}
            for scen, succ in scenarios.items()}}))
        return path

    ones, zeros = [True] * 50, [False] * 50
    paths = [write("height-seed0", {"train": ones, "more_crowded": ones}),
             write("height-seed1", {"train": ones, "more_crowded": zeros}),
             write("dsrnn-seed0", {"train": zeros, "more_crowded": zeros})]
    md = report(paths, paired_against="height-seed0")
    assert "Across seeds (height's seeds vs each method's)" in md
    assert "| train | dsrnn | 2 vs 1 | 50 | 1.000 | 0.000 | +1.000 (+1.000 to +1.000) * |" in md
    # more crowded: one HEIGHT seed at 1, one at 0; pooled: 100 episodes at 0.75 vs 0
    assert "| more_crowded | dsrnn | 2 vs 1 | 50 | 0.500 | 0.000 | +0.500 (+0.000 to" in md
    assert "| all settings | dsrnn | 2 vs 1 | 100 | 0.750 | 0.000 | +0.750" in md
    # one seed of the reference method: the per-run McNemar table only
    assert "Across seeds" not in report(paths[1:], paired_against="height-seed1")


def test_scenario_lists_and_groups_name_shipped_scenarios():
    from heightnav.config import scenario_names
    from heightnav.eval.evaluate import scenario_list

    assert scenario_list("generalization")[:3] == ["train", "social_force_crowd", "fast_crowd"]
    assert set(scenario_list("generalization")) | set(scenario_list("all")) <= set(
        scenario_names())
    assert scenario_list("train, replay_zara1") == ["train", "replay_zara1"]
    with pytest.raises(ValueError, match="empty name"):
        scenario_list("train,,hallway")


def test_matrix_report_puts_methods_in_rows_and_worlds_in_columns(tmp_path):
    from heightnav.eval.report import report

    def result(name, rates):
        scen = {s: {"episodes": 100, "success_rate": v, "success_rate_ci95": [v - 0.1, v + 0.1]}
                for s, v in rates.items()}
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"name": name, "scenarios": scen}))
        return path

    paths = [result("a", {"train": 0.9, "replay_eth": 0.4}), result("b", {"replay_eth": 0.6})]
    md = report(paths, tmp_path / "out", matrix="success_rate")
    head, _, row_a, row_b = md.splitlines()[:4]
    assert head.split("|")[2:4] == [" train ", " replay_eth "]
    assert "**0.900 (0.80-1.00)**" in row_a and "| 0.400 (0.30-0.50) |" in row_a
    assert row_b.split("|")[2].strip() == "-" and "**0.600" in row_b
    assert (tmp_path / "out" / "success_rate.md").read_text() == md
    with pytest.raises(ValueError, match="not a column"):
        report(paths, matrix="speed")


def test_report_reads_gzipped_results_named_after_the_file(tmp_path):
    import gzip

    from heightnav.eval.report import load_results

    m = {"episodes": 10, "success_rate": 0.5}
    path = tmp_path / "astar.json.gz"
    path.write_bytes(gzip.compress(json.dumps({"scenarios": {"train": m}}).encode()))
    (loaded,) = load_results([path])
    assert loaded["name"] == "astar" and loaded["scenarios"]["train"]["success_rate"] == 0.5
    path.write_bytes(gzip.compress(b"{broken")[:-4])
    with pytest.raises(ValueError, match="not a heightnav eval JSON"):
        load_results([path])


def test_evaluation_runs_on_one_torch_thread_and_restores_the_setting(monkeypatch):
    """With every core busy (a training beside it), 2 OpenMP threads made an evaluation
    40x slower than 1, and BLAS's threads the NumPy runtime's 25x: evaluate runs both on
    EVAL_THREADS unless told, and puts them back."""
    import torch
    from threadpoolctl import threadpool_info, threadpool_limits

    import heightnav.eval.evaluate as ev

    def blas_threads():
        return {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}

    seen, seen_blas = [], []
    real = ev.run_episodes

    def spy(*args, **kwargs):
        seen.append(torch.get_num_threads())
        seen_blas.append(blas_threads())
        return real(*args, **kwargs)

    monkeypatch.setattr(ev, "run_episodes", spy)
    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        with threadpool_limits(2, user_api="blas"):
            ev.evaluate("dwa", "train", 2, progress=False)
            assert seen == [1] and torch.get_num_threads() == 3
            assert seen_blas == [{1}] and blas_threads() == {2}
        ev.evaluate("dwa", "train", 2, progress=False, threads=None)  # torch's own setting
        assert seen[-1] == 3
        with pytest.raises(ValueError, match="threads=0"):
            ev.evaluate("dwa", "train", 2, progress=False, threads=0)
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)


def test_a_shipped_models_run_folder_is_labelled_by_the_model(tmp_path):
    from heightnav.eval.plots import run_label

    assert run_label(tmp_path / "models" / "homogat" / "run") == "homogat"
    assert run_label(tmp_path / "runs" / "table2" / "homogat-seed0") == "homogat-seed0"


def test_seed_mean_curves_interpolate_within_each_run_and_group_by_network(tmp_path,
                                                                          monkeypatch):
    from heightnav.eval import plots

    # on the longest curve's steps, cut where the shortest ends: no extrapolation
    steps, mean, low, high = plots.seed_mean_curve([([0, 10, 20], [0, 1, 2]),
                                                    ([0, 15], [2, 2])])
    assert steps == [0, 10] and mean == [1.0, 1.5] and low == [0, 1] and high == [2, 2]
    with pytest.raises(ValueError, match="share no steps"):
        plots.seed_mean_curve([([0, 1], [0, 0]), ([2, 3], [1, 1])])
    with pytest.raises(ValueError, match="do not increase"):
        plots.seed_mean_curve([([0, 2, 1], [0, 0, 0])])

    def run(name, policy, seed, success):
        folder = tmp_path / "models" / name / "run"
        folder.mkdir(parents=True)
        (folder / "config.yaml").write_text(f"policy: {policy}\nseed: {seed}\n")
        rows = ["timesteps,success_rate,ep_reward_mean"]
        rows += [f"{t},{s},{10 * float(s)}" for t, s in zip((100, 200, 300), success,
                                                           strict=True)]
        (folder / "progress.csv").write_text("\n".join(rows) + "\n")
        return folder

    runs = [run("height_paper", "height", 0, (0.1, 0.3, 0.5)),
            run("height_paper_seed1", "height", 1, (0.3, 0.5, 0.9)),
            run("homogat", "homogat", 0, (0.2, 0.2, 0.2)),
            run("homogat_seed1", "homogat", 1, ("nan", "nan", "nan")),  # just started
            run("dsrnn", "dsrnn", 0, ("nan", "nan", "nan"))]  # no finished episode yet
    shown = {}
    monkeypatch.setattr(plots, "save_figure", lambda fig, out: shown.setdefault("fig", fig))
    plots.plot_learning_curves(runs, tmp_path / "c.png", mean_over_seeds=True)
    success_axis = shown["fig"].axes[0]
    lines = {line.get_label(): list(line.get_ydata()) for line in success_axis.get_lines()}
    # DS-RNN, with no point yet, draws nothing (and does not stop the figure); HomoGAT's
    # seed 1, with no point yet, is not counted in its label nor given a band
    assert lines == {"height_paper (2 seeds)": pytest.approx([0.2, 0.4, 0.7]),
                     "homogat": pytest.approx([0.2, 0.2, 0.2])}
    assert len(success_axis.collections) == 1  # one band: only HEIGHT has two seeds
    # the CLI: the flag needs several runs
    assert main(["plot-curve", str(runs[0]), "--mean-over-seeds"]) == 2


def test_a_learning_curve_names_every_world_of_a_training_mix(tmp_path, monkeypatch):
    """A mix entry is a share or a named world ({scenario, share, overrides}):
    models/height_drift's run has both kinds."""
    from heightnav.eval import plots

    (tmp_path / "progress.csv").write_text(
        "timesteps,success_rate,ep_reward_mean\n100,0.5,1.0\n200,0.6,2.0\n")
    (tmp_path / "config.yaml").write_text(
        "scenario: train\nmix:\n  drift: 0.25\n"
        "  drift_heavy: {scenario: drift, share: 0.25, overrides: [drift.moved_fraction=0.5]}\n")
    shown = {}
    monkeypatch.setattr(plots, "save_figure", lambda fig, out: shown.setdefault("fig", fig))
    plots.plot_learning_curve(tmp_path / "progress.csv", tmp_path / "c.png")
    title = shown["fig"]._suptitle.get_text()
    assert "'train' (50% of the envs) + 'drift' (25%), 'drift_heavy' (25%)" in title


def test_eval_on_the_validation_split_runs_the_seeds_training_validates_on():
    from heightnav.eval.evaluate import evaluate
    from heightnav.seeds import TEST_SEED_BASE, VALIDATION_SEED_BASE

    val = evaluate("goal_seeker", "train", episodes=3, progress=False, split="validation")
    test = evaluate("goal_seeker", "train", episodes=3, progress=False)
    seeds = [r["seed"] for r in val["scenarios"]["train"]["records"]]
    assert sorted(seeds) == [VALIDATION_SEED_BASE + k for k in range(3)]
    assert val["split"] == "validation" and "split" not in test
    assert min(r["seed"] for r in test["scenarios"]["train"]["records"]) == TEST_SEED_BASE
    with pytest.raises(ValueError, match="split"):
        evaluate("goal_seeker", "train", episodes=3, progress=False, split="training")
