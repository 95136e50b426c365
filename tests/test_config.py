import pytest

from heightnav.config import ConfigError, default_config, load_scenario, scenario_names


def test_all_shipped_scenarios_load_with_table_ii_counts():
    expected = {
        "train": (5, 9, 8, 12),
        "less_crowded": (0, 4, 8, 12),
        "more_crowded": (10, 14, 8, 12),
        "less_constrained": (5, 9, 3, 7),
        "more_constrained": (5, 9, 13, 17),
    }
    assert set(expected) <= set(scenario_names())
    for name, counts in expected.items():
        cfg = load_scenario(name)
        got = (cfg.humans.count_min, cfg.humans.count_max, cfg.obstacles.count_min,
               cfg.obstacles.count_max)
        assert got == counts, name


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ({"humans.radus": 0.3}, "humans.radus: unknown key"),
        ({"humans.radius": -0.1}, "humans.radius=-0.1"),
        ({"humans.count_min": 7, "humans.count_max": 3}, "humans.count_min=7: min > max"),
        ({"obstacles.count_min": 300, "obstacles.count_max": 300}, "obstacles.count_max=300"),
        ({"world.arena_size": 3.0}, "arena"),
        ({"robot.kinematics": "tank"}, "robot.kinematics='tank'"),
        ({"world.max_steps": "long"}, "world.max_steps: expected an integer"),
        ({"sensors.max_humans": -1}, "sensors.max_humans=-1"),
    ],
)
def test_bad_input_names_field_and_value(overrides, fragment):
    with pytest.raises(ConfigError) as err:
        load_scenario("train", overrides)
    assert fragment in str(err.value)


def test_unknown_scenario_and_missing_file():
    with pytest.raises(ConfigError, match="not found"):
        load_scenario("no_such_scenario")
    with pytest.raises(ConfigError, match="does not exist"):
        load_scenario("/tmp/definitely/missing.yaml")


def test_yaml_round_trip_and_string_overrides(tmp_path):
    cfg = load_scenario("more_crowded", ["humans.count_max=13", "reward.variant=reference"])
    assert cfg.humans.count_max == 13 and cfg.reward.variant == "reference"
    path = tmp_path / "s.yaml"
    cfg.save(path)
    again = load_scenario(path)
    assert again == cfg


def test_default_config_is_the_paper_setting():
    cfg = default_config().validate()
    assert cfg.world.arena_size == 12.0 and cfg.world.max_steps == 491
    assert cfg.robot.radius == 0.2 and cfg.humans.radius == 0.3
    assert cfg.sensors.num_rays == 180 and cfg.sensors.ray_range == 25.0
    assert cfg.goal_radius == 0.3  # the reference's success radius (crowd_sim.py:83)
