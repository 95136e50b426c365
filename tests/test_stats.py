"""Seed-level statistics (heightnav.eval.stats): intervals that cover at their nominal
rate when training seeds vary, Welch's test, Holm's adjustment, and the report's seed
table from eval records."""

import json
import math

import numpy as np
import pytest

from heightnav.eval import stats


def _simulated_seed_rates(rng, seeds, experiments, mean=0.8, seed_sd=0.03, episodes=500):
    """Per-seed success rates of ``experiments`` independent sweeps: each seed's true
    rate drawn around ``mean`` (the training-seed spread), then ``episodes`` test
    episodes of it (the episode noise)."""
    true = np.clip(rng.normal(mean, seed_sd, size=(experiments, seeds)), 0.0, 1.0)
    return rng.binomial(episodes, true) / episodes


@pytest.mark.parametrize("seeds", [3, 5])
def test_the_t_interval_covers_the_method_mean_at_its_nominal_rate(seeds):
    rng = np.random.default_rng(0)
    rates = _simulated_seed_rates(rng, seeds, 3000)
    covered = [(s := stats.t_interval(r)).low <= 0.8 <= s.high for r in rates]
    assert 0.935 <= np.mean(covered) <= 0.965, np.mean(covered)
    # the episode-level binomial interval of one seed would not: it ignores seed spread
    one_seed = rates[:, 0]
    half = 1.96 * np.sqrt(one_seed * (1 - one_seed) / 500)
    assert np.mean(np.abs(one_seed - 0.8) <= half) < 0.85


def test_welch_rejects_at_its_nominal_rate_under_no_difference_and_finds_a_real_one():
    rng = np.random.default_rng(1)
    a, b = _simulated_seed_rates(rng, 3, 3000), _simulated_seed_rates(rng, 3, 3000)
    p = np.array([stats.welch(x, y).p_value for x, y in zip(a, b, strict=True)])
    assert 0.03 <= np.mean(p < 0.05) <= 0.07, np.mean(p < 0.05)
    c = _simulated_seed_rates(rng, 5, 300, mean=0.88)
    d = _simulated_seed_rates(rng, 5, 300, mean=0.80)
    found = [stats.welch(x, y) for x, y in zip(c, d, strict=True)]
    assert np.mean([t.p_value < 0.05 for t in found]) > 0.8
    covered = [t.low <= 0.08 <= t.high for t in found]
    assert 0.93 <= np.mean(covered) <= 0.97


def test_welch_by_hand_and_the_cases_without_a_test():
    a, b = [0.86, 0.88, 0.85], [0.80, 0.82, 0.87]  # unequal spreads: df < 4
    t = stats.welch(a, b)
    va, vb = np.var(a, ddof=1) / 3, np.var(b, ddof=1) / 3
    assert t.difference == pytest.approx(np.mean(a) - np.mean(b))
    assert t.df == pytest.approx((va + vb) ** 2 / (va**2 / 2 + vb**2 / 2))
    statistic = t.difference / math.sqrt(va + vb)
    from scipy import stats as sps

    assert t.p_value == pytest.approx(2 * sps.t.sf(abs(statistic), t.df))
    assert t.p_value == pytest.approx(sps.ttest_ind(a, b, equal_var=False).pvalue)
    assert t.low < t.difference < t.high
    one = stats.welch(a, [0.7])  # one seed: no variance to estimate, no test
    assert math.isnan(one.p_value) and one.difference == pytest.approx(np.mean(a) - 0.7)
    same = stats.welch([0.8, 0.8], [0.8, 0.8])
    assert same.p_value == 1.0 and same.difference == 0.0
    summary = stats.t_interval([0.5])
    assert summary.seeds == 1 and math.isnan(summary.low)
    with pytest.raises(ValueError, match="no values"):
        stats.t_interval([])


def test_holm_adjusts_step_down_and_skips_tests_that_could_not_run():
    adjusted = stats.holm_adjust([0.01, 0.04, math.nan, 0.03])
    # three tests: 0.01 x 3, then max(0.03, 0.03 x 2), then max(0.06, 0.04 x 1)
    assert adjusted[0] == pytest.approx(0.03)
    assert adjusted[3] == pytest.approx(0.06)
    assert adjusted[1] == pytest.approx(0.06)
    assert math.isnan(adjusted[2])
    assert stats.verdict(+0.02, 0.03) == "confirmed"
    assert stats.verdict(-0.02, 0.03) == "refuted"
    assert stats.verdict(+0.02, 0.2) == "not decided"
    assert stats.verdict(+0.02, math.nan).startswith("not decided")


def _eval_file(tmp_path, name, rates, episodes=100):
    data = {"name": name, "scenarios": {scen: {"episodes": episodes, "success_rate": r}
                                        for scen, r in rates.items()}}
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))
    return str(path)


def test_the_report_compares_methods_by_their_seeds(tmp_path, capsys):
    from heightnav.cli import main

    files = [_eval_file(tmp_path, f"height-seed{k}", {"train": r, "more_crowded": r - 0.1})
             for k, r in enumerate([0.86, 0.88, 0.87])]
    files += [_eval_file(tmp_path, f"homogat-seed{k}", {"train": r, "more_crowded": r - 0.1})
              for k, r in enumerate([0.80, 0.82, 0.81])]
    files += [_eval_file(tmp_path, "drl_vo-seed0", {"train": 0.6, "more_crowded": 0.5})]
    assert main(["report", *files, "--seed-level", "height",
                 "--family", "table2=homogat,drl_vo"]) == 0
    out = capsys.readouterr().out
    pooled = stats.welch([0.81, 0.83, 0.82], [0.75, 0.77, 0.76])
    assert f"| height > homogat | 3 vs 3 | {pooled.difference:+.3f} " in out
    assert "| height > drl_vo | 3 vs 1 |" in out and "needs >= 2 seeds" in out
    assert "Holm-corrected over its 1 tests" in out
    row = next(ln for ln in out.splitlines() if ln.startswith("| height > homogat"))
    assert row.rstrip(" |").endswith("confirmed")
    # bad requests: a clear error, exit 2
    for bad, says in ((["--family", "x=homogat"], "needs --seed-level"),
                      (["--seed-level", "nosuch"], "no such method"),
                      (["--seed-level", "height", "--family", "x=nosuch"], "nosuch"),
                      (["--seed-level", "height", "--family", "x"], "NAME=METHOD")):
        assert main(["report", *files, *bad]) == 2
        assert says in capsys.readouterr().err
    assert main(["report", files[0], files[0]]) == 2
    assert "given more than once" in capsys.readouterr().err
