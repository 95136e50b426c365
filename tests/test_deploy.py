"""Exported NumPy runtime: parity with the torch network, file checks."""

import numpy as np
import pytest
import torch

from heightnav.bench import policy_inputs
from heightnav.maps.io import occupancy_to_rects
from heightnav.policies import make
from heightnav.policies.numpy_height import NumpyHeightPolicy, export_height


@pytest.mark.parametrize("kw", [
    {},
    {"hh_attention": False},
    {"rh_attention": False},
    {"rh_attention": False, "sum_padding": True},
    {"hh_attention": False, "rh_attention": False, "sum_padding": True},
    {"egocentric": False},
    {"human_embed_size": 64, "hh_heads": 4, "attention_out_proj": False,
     "head_sizes": (128, 128)},
    {"subgoal_lookahead": 1.5},
])
@pytest.mark.parametrize("batch", [1, 5])
def test_exported_policy_matches_torch(tmp_path, kw, batch):
    torch.manual_seed(0)
    net = make("height", scenario="train", **kw).eval()
    pol = NumpyHeightPolicy.load(export_height(net, tmp_path / "p.npz"))
    obs = policy_inputs(net, "train", batch, seed=2)
    obs["human_mask"][0, :] = False  # one env sees nobody
    state = torch.randn(batch, net.hidden_size)
    start = torch.zeros(batch, dtype=torch.bool)
    start[-1] = True
    with torch.no_grad():
        ref = net(obs, state, start)
    logits, value, new_state = pol.step({k: v.numpy() for k, v in obs.items()},
                                        state.numpy(), start.numpy())
    assert value is None  # the NumPy runtime is actor-only
    np.testing.assert_allclose(logits, ref.logits.numpy(), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(new_state, ref.state.numpy(), rtol=1e-4, atol=1e-5)
    if net.rh_attention:
        np.testing.assert_allclose(pol.last_attention["rh"], net.last_attention["rh"].numpy(),
                                   atol=1e-5)


def test_export_rejects_other_networks_and_bad_files(tmp_path):
    with pytest.raises(ValueError, match="HEIGHT networks.*--format onnx or pt2"):
        export_height(make("homogat", scenario="train"), tmp_path / "x.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a heightnav NumPy policy"):
        NumpyHeightPolicy.load(bad)


def test_launch_example_passes_only_parameters_the_node_declares():
    """examples/ros2/heightnav.launch.py forwards launch arguments as node parameters:
    each must be one PolicyNode declares (a typo would be silently ignored by ROS)."""
    import ast
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    launch = ast.parse((root / "examples/ros2/heightnav.launch.py").read_text())
    params = next(ast.literal_eval(n.value) for n in ast.walk(launch)
                  if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "PARAMETERS")
    source = (root / "src/heightnav/deploy/ros_node.py").read_text()
    node = source[source.index("class PolicyNode"):source.index("def spin_until")]
    declared = set(re.findall(r'\b_param\(\s*"(\w+)"', node))
    topics = re.search(r'for k in\s*\(([^)]*)\)\}', node).group(1)
    declared |= {f"{t.strip().strip(chr(34))}_topic" for t in topics.split(",")}
    assert {"stale_timeout", "watchdog_rate", "odom_topic", "commanded_topic"} <= declared
    assert params and set(params) <= declared, set(params) - declared


@pytest.mark.parametrize("frame", ["simulator", "map"])
def test_deploy_subgoals_equal_the_simulator_provider(frame):
    """The controller's A* + pure-pursuit sub-goal (what a subgoal-steered policy reads on
    the robot) equals the simulator's along an episode: exactly in the simulator frame;
    from the map file's own frame the grid is aligned differently, so the path (and the
    point 1.5 m along it) moves a little, never by metres (a frame error would)."""
    from heightnav.deploy.controller import SubgoalProvider
    from heightnav.deploy.harness import world_of
    from heightnav.maps.io import MAP_DIR, load_map
    from heightnav.policies.astar import AStarPurePursuit
    from heightnav.sim.env import BatchedNavEnv

    env = BatchedNavEnv("hallway", 1, autoreset=False)
    env.reset(seeds=[3])
    sim = AStarPurePursuit(env, lookahead=1.5)
    s, h = env.state, env.max_humans
    if frame == "simulator":
        world = world_of(env)
        provider = SubgoalProvider(np.array(world["rects"]), env.cfg.robot.radius, 1.5,
                                   world["arena_half"])
        offset, tol = np.zeros(2), 0.0
    else:
        grid = load_map(MAP_DIR / "hallway.yaml")
        provider = SubgoalProvider(occupancy_to_rects(grid), env.cfg.robot.radius, 1.5)
        offset, tol = env.layout.offset, 0.5
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(60):
        want = sim.subgoals()[0]
        got = provider.subgoal(s.pos[0, h] + offset, s.goal[0, h] + offset) - offset
        np.testing.assert_allclose(got, want, atol=tol + 1e-12)
        errors.append(np.linalg.norm(got - want))
        env.step(np.array([int(rng.choice([4, 7, 5]))]))  # wander forward
        if s.outcome[0]:
            break
    assert len(errors) > 20 and np.mean(errors) <= tol / 2


def _checkpoint(tmp_path, scenario_overrides=None):
    from heightnav.config import load_scenario
    from heightnav.core.checkpoint import save_checkpoint

    scenario = load_scenario("train", scenario_overrides)
    torch.manual_seed(0)
    net = make("height", scenario=scenario)
    return save_checkpoint({"config": {"policy": "height", "policy_kwargs": {}},
                            "scenario": scenario.to_dict(), "model": net.state_dict()},
                           tmp_path / "p.pt")


def test_the_controller_executes_what_the_simulator_does(tmp_path):
    """A TurtleBot policy's commands become the simulator's executed motion (the wheel
    clip); an ideal-unicycle policy's stay as commanded."""
    from heightnav.deploy.controller import Controller
    from heightnav.deploy.harness import run_in_process
    from heightnav.sim.dynamics import wheel_limited
    from heightnav.sim.env import BatchedNavEnv

    rects = np.zeros((0, 5))
    ctrl = Controller(str(_checkpoint(tmp_path)), rects, 6.0)
    for v, w in [(0.5, 1.0), (-0.5, -1.0), (0.3, 0.2), (0.0, 1.0)]:
        assert ctrl.executed(v, w) == pytest.approx(wheel_limited(v, w, 0.035, 0.23, 11.5))
    assert ctrl.executed(0.5, 0.0) == pytest.approx((0.4025, 0.0))
    # what the simulator executes for the same command
    env = BatchedNavEnv("train", 1, overrides={"robot.start_delay_steps": 0,
                                               "robot.command_delay_steps": 0,
                                               "robot.wheel_noise_std": 0.0}, autoreset=False)
    env.reset(seed=1)
    for _ in range(10):
        env.step(np.array([8]))  # +dv, +dw: commanded (0.5, 1.0)
    assert tuple(env.state.exec_vw[0]) == pytest.approx(ctrl.executed(0.5, 1.0))
    ideal = Controller(str(_checkpoint(tmp_path / "u", ["robot.kinematics=unicycle"])),
                       rects, 6.0)
    assert ideal.executed(0.5, 1.0) == (0.5, 1.0)
    # the in-process deploy loop still runs a whole episode on the faithful world
    assert run_in_process(str(_checkpoint(tmp_path)), "train", 0)["steps"] > 0


def test_action_integrator_matches_the_simulator_commands():
    """The deploy ActionIntegrator turns actions into the same commanded (v, w) as the
    simulator (state v, w after each step), saturation at both limits included."""
    from heightnav.config import load_scenario
    from heightnav.deploy.controller import ActionIntegrator
    from heightnav.sim.env import BatchedNavEnv

    cfg = load_scenario("train")
    rng = np.random.default_rng(0)
    compared, limits = 0, set()
    seed = 0
    while compared < 400:
        env = BatchedNavEnv(cfg, 1, autoreset=False)
        env.reset(seeds=[seed])
        integ = ActionIntegrator(env.world.robot)
        # long runs of one action reach the limits; the rest is random
        actions = np.concatenate([np.full(15, rng.integers(0, 9)), rng.integers(0, 9, 60)])
        for a in actions:
            _, _, term, trunc, _ = env.step(np.array([a]))
            v, w = integ.apply(int(a))
            assert (v, w) == pytest.approx((env.state.v[0], env.state.w[0]), abs=1e-12)
            limits |= {round(abs(v), 6) == cfg.robot.max_speed,
                       round(abs(w), 6) == cfg.robot.max_rotation}
            compared += 1
            if term[0] or trunc[0]:
                break
        seed += 1
    assert True in limits  # saturation was exercised
