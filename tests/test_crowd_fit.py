"""Real2sim crowd fit (heightnav.eval.crowd_fit): windows cut from recordings, the
simulator's human models walking a recorded person among the others replayed, and a fit
that recovers parameters from paths the simulator itself made."""

import json

import numpy as np
import pytest

from heightnav.config import ConfigError, load_scenario
from heightnav.crowds.io import Recording, load_scene
from heightnav.eval import crowd_fit as cf


def _straight_recording(n_people=3, rows=30, speed=1.0, gap=4.0):
    """People walking straight, parallel and far apart, one row per 0.4 s."""
    frames, ids, xy = [], [], []
    for p in range(n_people):
        for k in range(rows):
            frames.append(10.0 * k)
            ids.append(p)
            xy.append((speed * 0.4 * k, gap * p))
    return Recording("straight", 25.0, np.array(frames), np.array(ids, np.int64),
                     np.array(xy, float))


def test_windows_hold_the_recorded_future_and_the_others_of_the_same_time():
    w = cf.recording_windows(_straight_recording(), 0.2, horizon=10, stride=5)
    assert len(w) > 0 and w.truth.shape[1:] == (10, 2) and w.present.shape[1] == 10
    # velocity 1 m/s along x; the truth is 0.2 m a step ahead; the goal the track's end
    np.testing.assert_allclose(w.vel0, [[1.0, 0.0]] * len(w), atol=1e-9)
    np.testing.assert_allclose(w.truth[:, 0] - w.pos0, [[0.2, 0.0]] * len(w), atol=1e-9)
    np.testing.assert_allclose(w.goal[:, 0], w.goal[0, 0])
    # the others walk beside the person, gap 4 m, at the same times
    assert w.present[:, :, :2].all() and not w.present[:, :, 2:].any()
    dy = np.abs(w.others[:, :, :2, 1] - w.pos0[:, None, None, 1])
    assert set(np.round(np.unique(dy), 6)) <= {4.0, 8.0}
    np.testing.assert_allclose(w.others[:, 0, :2, 0], np.repeat(w.pos0[:, :1], 2, 1))
    with pytest.raises(cf.FitError, match="no track"):
        cf.recording_windows(_straight_recording(rows=3), 0.2, horizon=10, stride=5)


@pytest.mark.parametrize("model", cf.MODELS)
def test_a_person_alone_at_its_own_speed_walks_as_constant_velocity(model):
    """Far from everybody, heading for its goal at its recorded speed, the simulated person
    is exactly the constant-velocity prediction (both are zero error on a straight walk)."""
    w = cf.recording_windows(_straight_recording(gap=40.0), 0.2, horizon=10, stride=5)
    params = cf.param_dict(model, **({"relaxation_time": 0.5} if model != "orca" else {}))
    pred = cf.simulate(w, model, params, speeds="observed")
    assert cf.errors(pred, w)["ade"] < 1e-6
    assert cf.errors(cf.constant_velocity(w), w)["ade"] < 1e-9
    # at the model's speeds (0.4-0.6 m/s) instead of 1 m/s it falls behind
    slow = cf.errors(cf.simulate(w, model, params), w)
    assert slow["fde"] > 0.5 * 10 * 0.2 * 0.9


@pytest.mark.parametrize("model,true", [
    ("orca", {"planning_radius": 0.5, "time_horizon": 3.0}),
    ("social_force", {"relaxation_time": 1.0, "agent_strength": 4.0}),
])
def test_the_fit_recovers_parameters_from_paths_the_simulator_made(model, true):
    """Recorded people's starts and the others of a dense scene (univ), but the person's
    future simulated with known parameters: the fit from the defaults finds them again
    (within 5% of each value), and they explain the paths (ADE < a tenth of the
    defaults')."""
    w = cf.recording_windows(load_scene("univ"), 0.25, horizon=19, stride=8, max_windows=150)
    w.truth = cf.simulate(w, model, cf.param_dict(model, **true), speeds="observed")[:, 0]
    result = cf.fit(w, model, (19,), only=list(true))
    for name, value in true.items():
        assert result.params[name] == pytest.approx(value, rel=0.05), name
    assert result.objective < 0.1 * result.default_objective
    with pytest.raises(cf.FitError, match="unknown parameter"):
        cf.fit(w, model, (19,), only=["no_such_thing"])


def test_the_speed_distribution_has_the_moving_peoples_mean_and_spread():
    rng = np.random.default_rng(0)
    w = cf.recording_windows(_straight_recording(), 0.2, horizon=10, stride=5)
    speed = np.r_[rng.uniform(0.8, 1.6, 400), np.zeros(100)]  # 100 standing
    w = w.select(np.zeros(len(speed), int))
    w.vel0 = np.c_[speed, np.zeros_like(speed)]
    d = cf.speed_distribution(w)
    assert d["pref_speed_min"] == pytest.approx(0.8, abs=0.05)
    assert d["pref_speed_max"] == pytest.approx(1.6, abs=0.05)
    w.vel0[:] = 0.0
    with pytest.raises(cf.FitError, match="too few"):
        cf.speed_distribution(w)


@pytest.mark.parametrize("model", cf.MODELS)
def test_fitted_parameters_make_a_valid_scenario(model):
    params = cf.param_dict(model, pref_speed_min=0.9, pref_speed_max=1.5)
    if model == "orca":
        params["planning_radius"] = 0.2  # narrower than the body: a negative margin
    over = cf.scenario_overrides(model, params)
    cfg = load_scenario("train", over)
    assert (cfg.humans.pref_speed_min, cfg.humans.pref_speed_max) == (0.9, 1.5)
    if model == "orca":
        assert cfg.humans.radius == 0.3  # the body is kept
        assert cfg.humans.radius + cfg.humans.safety_margin == pytest.approx(0.2)
        with pytest.raises(ConfigError, match="planning radius"):
            load_scenario("train", {"humans": {"safety_margin": -0.3}})
        assert cfg.humans.social_force_fraction == 0.0
    else:
        assert cfg.humans.social_force_fraction == 1.0
        assert cfg.humans.social_force.agent_strength == params["agent_strength"]
    with pytest.raises(cf.FitError, match="crowd model"):
        cf.param_dict("boids")


def test_heightnav_calibrate_writes_the_table_the_fits_and_a_loadable_scenario(tmp_path,
                                                                                capsys):
    from heightnav.cli import main

    scenario = tmp_path / "crowd.yaml"
    assert main(["calibrate", "--scene", "hotel", "--scene", "zara1", "--model", "orca",
                 "--max-windows", "40", "--horizons", "2.0", "4.0", "--out",
                 str(tmp_path / "out"), "--scenario-out", str(scenario)]) == 0
    table = (tmp_path / "out" / "ade_fde.md").read_text()
    for row in ("| hotel | constant velocity |", "| zara1 | orca calibrated, own speed |"):
        assert row in table
    record = json.loads((tmp_path / "out" / "fit.json").read_text())
    assert record["windows"] == {"hotel": 40, "zara1": 40}
    fold = record["folds"]["hotel"]["orca"]
    assert fold["fit"]["objective"] < fold["fit"]["default_objective"]  # the fit moved
    cfg = load_scenario(scenario)
    assert "Fit: heightnav calibrate" in scenario.read_text()
    assert cfg.humans.pref_speed_max == pytest.approx(
        record["scenario"]["params"]["pref_speed_max"], abs=1e-3)
    capsys.readouterr()
    assert main(["calibrate", "--recording", "nowhere.txt"]) == 2
    assert "expected PATH:FPS" in capsys.readouterr().err


def _head_on_recording():
    """Person 0 walks along y = 0 at 1 m/s; person 1 stands at x = 6 m, 0.25 m off its line."""
    frames, ids, xy = [], [], []
    for k in range(31):
        frames += [10.0 * k, 10.0 * k]
        ids += [0, 1]
        xy += [(0.4 * k, 0.0), (6.0, 0.25)]
    order = np.lexsort((frames, ids))
    return Recording("head_on", 25.0, np.array(frames)[order], np.array(ids, np.int64)[order],
                     np.array(xy, float)[order])


@pytest.mark.parametrize("model", cf.MODELS)
def test_the_simulated_person_steps_around_a_replayed_person_in_its_way(model):
    w = cf.recording_windows(_head_on_recording(), 0.1, horizon=90, stride=200)
    w = w.select(np.flatnonzero(w.pos0[:, 0] < 1.0))  # the walker, not the one standing
    assert len(w) == 1 and w.present[0, :, 0].all()
    params = cf.param_dict(model, **({"planning_radius": 0.3} if model == "orca" else {}))
    path = cf.simulate(w, model, params, speeds="observed")[0, 0]
    gap = np.linalg.norm(path - w.others[0, :, 0], axis=1).min()
    assert path[-1, 0] > 7.0  # it got past
    if model == "orca":
        assert gap > 2 * 0.3 - 0.05  # ORCA keeps the two planning radii apart
    else:
        ignoring = cf.simulate(w, model, {**params, "agent_strength": 0.0}, "observed")[0, 0]
        assert gap > 0.3 > np.linalg.norm(ignoring - w.others[0, :, 0], axis=1).min()


def _two_walkers_head_on():
    """Person 0 walks +x along y = 0, person 1 walks -x along y = 0.1, 12 m apart at first."""
    frames, ids, xy = [], [], []
    for p, (x0, sign, y) in enumerate([(0.0, 1.0, 0.0), (12.0, -1.0, 0.1)]):
        for k in range(31):
            frames.append(10.0 * k)
            ids.append(p)
            xy.append((x0 + sign * 0.4 * k, y))
    return Recording("head_on_walkers", 25.0, np.array(frames), np.array(ids, np.int64),
                     np.array(xy, float))


def test_all_simulated_together_the_other_person_gives_way_too():
    """Replayed, the oncoming person walks its recorded straight line, so the simulated one
    steps aside alone; simulated together (ORCA's reciprocity), each takes part of it."""
    w = cf.recording_windows(_two_walkers_head_on(), 0.1, horizon=90, stride=200)
    w = w.select(np.flatnonzero(w.pos0[:, 0] < 1.0))
    assert len(w) == 1 and w.present[0, 0, 0]
    params = cf.param_dict("orca", planning_radius=0.3)
    alone = cf.simulate(w, "orca", params, speeds="observed")[0, 0]
    joint = cf.simulate(w, "orca", params, speeds="observed", joint=True)[0, 0]
    side_alone, side_joint = np.abs(alone[:, 1]).max(), np.abs(joint[:, 1]).max()
    assert side_alone > 0.3 and 0.05 < side_joint < side_alone
    # far apart nobody interacts: both are the recorded straight walk
    far = cf.recording_windows(_straight_recording(gap=40.0), 0.2, horizon=10, stride=5)
    assert cf.errors(cf.simulate(far, "orca", params, "observed", joint=True), far)["ade"] < 1e-6
    with pytest.raises(cf.FitError, match="own speed"):
        cf.simulate(w, "orca", params, speeds="model", joint=True)


def test_calibrate_fit_on_one_scene_tests_on_each_of_the_others(tmp_path, capsys):
    from heightnav.cli import main

    out = tmp_path / "out"
    args = ["calibrate", "--scene", "hotel", "--scene", "zara1", "--scene", "zara2",
            "--model", "orca", "--max-windows", "30", "--horizons", "2.0", "4.0",
            "--out", str(out)]
    scenario = tmp_path / "crowd.yaml"
    assert main([*args, "--fit-on", "hotel", "--scenario-out", str(scenario)]) == 0
    assert "orca fitted to hotel\n# (30 windows" in scenario.read_text()
    record = json.loads((out / "fit.json").read_text())
    assert list(record["folds"]) == ["zara1", "zara2"] and record["fit_on"] == ["hotel"]
    fits = [record["folds"][k]["orca"]["fit"] for k in ("zara1", "zara2")]
    assert fits[0] == fits[1]  # one fit, on hotel alone
    assert "fitted on hotel, tested on the others" in (out / "ade_fde.md").read_text()
    capsys.readouterr()
    for bad in (["--fit-on", "eth"], ["--fit-on", "hotel", "--fit-on", "zara1",
                                      "--fit-on", "zara2"]):
        assert main([*args, *bad]) == 2
        assert "must be some, not all" in capsys.readouterr().err
