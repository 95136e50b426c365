"""ONNX / torch.export (.pt2) export: the exported step equals the PyTorch policy over a
recorded episode, runs in the deploy controller, and rejects foreign files (old
TorchScript files with what to use instead)."""

import warnings

import numpy as np
import pytest
import torch

from heightnav.core.checkpoint import save_checkpoint, shipped_checkpoint
from heightnav.deploy.harness import run_in_process
from heightnav.policies import make, sensor_overrides
from heightnav.policies.spec import load_policy
from heightnav.sim.env import BatchedNavEnv

pytest.importorskip("onnxruntime")
pytest.importorskip("onnxscript")

from heightnav.deploy.graph import GraphPolicy, export_graph  # noqa: E402


def _record_episode(net, scenario, seed, max_steps=150):
    """Observations, states and greedy actions of one episode driven by ``net``."""
    from heightnav.policies.astar import PlannerInputs

    env = BatchedNavEnv(scenario, 1, autoreset=False)
    extra = PlannerInputs.for_policy(env, net)
    obs, _ = env.reset(seeds=[seed])
    obs = extra(obs)
    state = net.initial_state(1)
    start = torch.ones(1, dtype=torch.bool)
    steps = []
    for _ in range(max_steps):
        o = {k: torch.from_numpy(obs[k].copy()) for k in net.obs_keys}
        with torch.no_grad():
            out = net(o, state, start)
        steps.append(({k: v.numpy() for k, v in o.items()}, bool(start[0]), out))
        action = out.logits.argmax(-1)
        state, start = out.state, torch.zeros(1, dtype=torch.bool)
        obs, _, term, trunc, _ = env.step(action.numpy())
        obs = extra(obs)
        if term[0] or trunc[0]:
            break
    return steps


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """The shipped HEIGHT checkpoint and a fresh HomoGAT one (another network type)."""
    tmp = tmp_path_factory.mktemp("graph")
    torch.manual_seed(1)
    overrides = sensor_overrides("homogat")
    from heightnav.config import load_scenario

    scenario = load_scenario("train", overrides)
    net = make("homogat", scenario=scenario)
    homogat = save_checkpoint({"config": {"policy": "homogat", "policy_kwargs": {}},
                               "scenario": scenario.to_dict(), "model": net.state_dict()},
                              tmp / "homogat.pt")
    # the shipped weights steering by the A* sub-goal (an extra input) on the hallway map
    from heightnav.core.checkpoint import load_checkpoint

    data = load_checkpoint(shipped_checkpoint())
    data["config"]["policy_kwargs"] = {**data["config"].get("policy_kwargs", {}),
                                       "subgoal_lookahead": 1.5}
    data["scenario"] = load_scenario("hallway").to_dict()
    subgoal = save_checkpoint({k: data[k] for k in ("config", "scenario", "model")},
                              tmp / "height_subgoal.pt")
    return {"height": shipped_checkpoint(), "homogat": homogat, "height_subgoal": subgoal,
            "tmp": tmp}


@pytest.mark.parametrize("fmt", ["onnx", "pt2"])
@pytest.mark.parametrize("name", ["height", "homogat", "height_subgoal"])
def test_exported_graph_matches_torch_over_an_episode(checkpoints, fmt, name):
    ckpt = checkpoints[name]
    with warnings.catch_warnings():
        # the exporters' own notices are silenced or avoided: none reaches a user
        warnings.simplefilter("error")
        out = export_graph(ckpt, checkpoints["tmp"] / f"{name}.{fmt}", fmt)
    graph = GraphPolicy(out)
    assert graph.backend == fmt
    net, scenario = load_policy(ckpt)
    assert graph.obs_keys == tuple(net.obs_keys)
    assert graph.scenario.to_dict() == scenario.to_dict()
    steps = _record_episode(net, scenario, seed=11)
    assert len(steps) > 20
    state = graph.initial_state(1)
    for obs, start, ref in steps:
        logits, value, state = graph.step(obs, state, start)
        # the exported model carries its own state forward: errors would accumulate
        np.testing.assert_allclose(logits, ref.logits.numpy(), rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(value, ref.value.numpy(), rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(state, ref.state.numpy(), rtol=1e-4, atol=1e-4)
        assert logits.argmax() == ref.logits.argmax()


def test_exported_graph_has_a_dynamic_batch(checkpoints):
    graph = GraphPolicy(export_graph(checkpoints["height"], checkpoints["tmp"] / "b.onnx"))
    # the export leaves only its file: no temp file or external-data side file
    assert not list(checkpoints["tmp"].glob("b.onnx?*")), list(checkpoints["tmp"].iterdir())
    net, scenario = load_policy(checkpoints["height"])
    env = BatchedNavEnv(scenario, 7)
    obs, _ = env.reset(seed=3)
    state = torch.randn(7, net.hidden_size)
    start = torch.tensor([True, False] * 3 + [True])
    with torch.no_grad():
        ref = net({k: torch.from_numpy(obs[k]) for k in net.obs_keys}, state, start)
    logits, _, new_state = graph.step(obs, state.numpy(), start.numpy())
    np.testing.assert_allclose(logits, ref.logits.numpy(), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(new_state, ref.state.numpy(), rtol=1e-4, atol=1e-4)
    # a Gymnasium observation (int8 mask, float64 arrays) runs and gives the same step
    gym_obs = {k: (v.astype(np.int8) if k.endswith("mask") else v.astype(np.float64))
               for k, v in obs.items()}
    again = graph.step(gym_obs, state.numpy(), start.numpy())
    np.testing.assert_array_equal(again.logits, logits)
    np.testing.assert_array_equal(again.state, new_state)


def test_every_runtime_returns_the_same_step_record(checkpoints):
    """NumPy runtime, ONNX and torch.export: step -> PolicyStep(logits, value, state),
    equal logits and states (value None only for the actor-only NumPy runtime)."""
    from heightnav.policies.numpy_height import NumpyHeightPolicy, export_height
    from heightnav.policies.runtime import PolicyStep

    net, scenario = load_policy(checkpoints["height"])
    env = BatchedNavEnv(scenario, 3)
    obs, _ = env.reset(seed=4)
    state = np.zeros((3, net.hidden_size), np.float32)
    start = np.ones(3, bool)
    numpy_rt = NumpyHeightPolicy.load(export_height(net, checkpoints["tmp"] / "rt.npz"))
    runtimes = {"numpy": numpy_rt}
    for fmt in ("onnx", "pt2"):
        runtimes[fmt] = GraphPolicy(export_graph(checkpoints["height"],
                                                 checkpoints["tmp"] / f"rt.{fmt}"))
    steps = {name: rt.step(obs, state, start) for name, rt in runtimes.items()}
    for name, out in steps.items():
        assert isinstance(out, PolicyStep), name
        assert (out.value is None) == (name == "numpy"), name
        np.testing.assert_allclose(out.logits, steps["onnx"].logits, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(out.state, steps["onnx"].state, rtol=1e-4, atol=1e-4)


def test_controller_runs_the_onnx_policy_like_the_checkpoint(checkpoints):
    """The deploy controller (what the ROS node runs) on the ONNX file drives the same
    episode as on the checkpoint."""
    onnx_file = checkpoints["tmp"] / "height.onnx"
    if not onnx_file.exists():
        export_graph(checkpoints["height"], onnx_file)
    _, scenario = load_policy(checkpoints["height"])
    a = run_in_process(str(checkpoints["height"]), scenario, seed=5)
    b = run_in_process(str(onnx_file), scenario, seed=5)
    assert (a["outcome"], a["steps"]) == (b["outcome"], b["steps"])
    assert b["path_length"] == pytest.approx(a["path_length"], abs=1e-3)


def test_graph_policy_rejects_foreign_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        GraphPolicy(tmp_path / "missing.onnx")
    bad = tmp_path / "bad.pt2"
    bad.write_bytes(b"not a program")
    with pytest.raises(ValueError, match=r"not a torch.export \(.pt2\) file"):
        GraphPolicy(bad)
    plain = tmp_path / "plain.pt2"
    linear = torch.nn.Linear(2, 2)
    torch.export.save(torch.export.export(linear, (torch.zeros(1, 2),)), str(plain))
    with pytest.raises(ValueError, match="not a heightnav exported policy"):
        GraphPolicy(plain)
    with pytest.raises(ValueError, match="format"):
        export_graph(shipped_checkpoint(), tmp_path / "x.bin", "tflite")
    with pytest.raises(ValueError, match="cannot tell the format"):
        export_graph(shipped_checkpoint(), tmp_path / "x.bin")
    assert not list(tmp_path.glob("*x*")), "a refused export must write nothing"


def _torchscript_like_archive(path):
    """A zip laid out as torch.jit.save wrote one (serialized code and constants.pkl): the
    PyTorch that made real ones no longer exists on a current install."""
    import zipfile

    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("policy/data.pkl", b"")
        archive.writestr("policy/constants.pkl", b"")
        archive.writestr("policy/code/__torch__/heightnav.py", "def forward(self): ...")
        archive.writestr("policy/version", "6")
    return path


@pytest.mark.parametrize("name", ["old.ts", "old.torchscript", "renamed.pt2"])
def test_an_old_torchscript_file_says_what_to_export_instead(tmp_path, name):
    from heightnav.deploy.controller import load_runtime

    old = _torchscript_like_archive(tmp_path / name)
    with pytest.raises(ValueError, match="TorchScript is no longer supported.*--format pt2"):
        GraphPolicy(old)
    # the ROS node's loader takes the same path to the same message
    with pytest.raises(ValueError, match="TorchScript is no longer supported"):
        load_runtime(str(old))
    with pytest.raises(ValueError, match="TorchScript is no longer supported"):
        export_graph(shipped_checkpoint(), tmp_path / "new.ts")
    with pytest.raises(ValueError, match="TorchScript is no longer supported"):
        export_graph(shipped_checkpoint(), tmp_path / "new.pt2", "torchscript")


def test_cli_export_lists_the_formats_and_refuses_torchscript(tmp_path, capsys):
    from heightnav.cli import main

    with pytest.raises(SystemExit):
        main(["export", str(shipped_checkpoint()), "--format", "torchscript"])
    err = capsys.readouterr().err
    assert "invalid choice: 'torchscript'" in err and "onnx" in err and "pt2" in err
    out = tmp_path / "h.pt2"
    assert main(["export", str(shipped_checkpoint()), "--format", "pt2", "--out",
                 str(out)]) == 0
    assert GraphPolicy(out).backend == "pt2"
    assert not [p for p in tmp_path.iterdir() if p.name != "h.pt2"], list(tmp_path.iterdir())
