"""The NumPy runtime of every shipped network equals the torch network, and model files
(the shipped weights' format) read and refuse as they should."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from heightnav import load_scenario, modelfile
from heightnav.policies.astar import PlannerObservations
from heightnav.policies.base import obs_to_tensors
from heightnav.policies.episodes import run_episodes
from heightnav.policies.numpy_nets import load_numpy_network, numpy_network
from heightnav.policies.spec import resolve

ENVS, STEPS = 8, 30  # 240 recorded observations per network


@pytest.mark.parametrize("name", modelfile.shipped_names())
def test_numpy_runtime_equals_the_torch_network_on_recorded_observations(name):
    """Logits, values and recurrent states within 1e-5 (relative to their size) and the
    same greedy action on every one of 240 observations of episodes the torch network
    drives (episode starts with a live state included)."""
    torch.set_num_threads(1)
    r = resolve(name, "train", num_envs=ENVS, autoreset=True, runtime="torch")
    net = r.policy
    runtime, _ = load_numpy_network(name)
    for model in (net, runtime):
        if hasattr(model, "fit_scenario"):
            model.fit_scenario(r.scenario)
    _drive_both(net, runtime, PlannerObservations.for_policy(r.env, net), seed=40)


def _drive_both(net, runtime, env, seed, steps=STEPS):
    """Step the torch network and its NumPy runtime side by side through the episodes
    the torch network drives (an episode start with a live state half way): logits,
    values and states within 1e-5, the same greedy action."""
    obs, _ = env.reset(seeds=np.arange(ENVS) + seed)
    h_torch, h_np = net.initial_state(ENVS), runtime.initial_state(ENVS)
    start = np.ones(ENVS, bool)
    for k in range(steps):
        if k == steps // 2:
            start[::2] = True  # an episode start with a live state: the reset path
        with torch.no_grad():
            ref = net(obs_to_tensors(obs, net.obs_keys), h_torch, torch.as_tensor(start))
        out = runtime.step(obs, h_np, start)
        for got, want in ((out.logits, ref.logits), (out.value, ref.value),
                          (out.state, ref.state)):
            np.testing.assert_allclose(got, want.numpy(), rtol=1e-5, atol=1e-5)
        greedy = ref.logits.argmax(-1).numpy()
        np.testing.assert_array_equal(out.logits.argmax(-1), greedy)
        h_torch, h_np = ref.state, out.state
        obs, _, term, trunc, _ = env.step(greedy)
        start = term | trunc


@pytest.mark.parametrize("name", ["homogat", "dsrnn", "drl_vo"])
def test_evaluation_records_are_the_same_on_both_runtimes(name):
    """Whole episodes (every metric of every record) equal, torch or NumPy."""
    seeds = list(range(2_000_000_000_000, 2_000_000_000_004))
    records = {}
    for runtime in ("torch", "numpy"):
        r = resolve(name, "train", runtime=runtime)
        records[runtime] = run_episodes(r.policy, r.scenario, seeds, num_envs=4)
    assert records["torch"] == records["numpy"]


def test_a_network_without_a_numpy_runtime_is_refused_with_the_way_out():
    with pytest.raises(ValueError, match=r"dsrnn_circles.*heightnav\[train\]"):
        numpy_network("dsrnn_circles", {}, {}, load_scenario("train"))


def test_model_file_round_trip_and_clear_errors(tmp_path):
    weights = {"a.weight": np.arange(6, dtype=np.float32).reshape(2, 3),
               "a.bias": np.zeros(2, np.float32)}
    cfg, scen = {"policy": "height", "policy_kwargs": {"hidden_size": 64}}, {"name": "train"}
    path = modelfile.save_model_file(tmp_path / "m.npz", cfg, scen, weights,
                                     {"global_step": 7})
    back = modelfile.load_model_file(path)
    assert back.policy == "height" and back.policy_kwargs == {"hidden_size": 64}
    assert back.counters == {"global_step": 7} and back.scenario == scen
    assert all(np.array_equal(back.weights[k], v) for k, v in weights.items())
    assert not list(tmp_path.glob(".*"))  # the temp file of the atomic write is gone

    with pytest.raises(modelfile.ModelFileError, match="ends in .npz"):
        modelfile.save_model_file(tmp_path / "m.pt", cfg, scen, weights)
    with pytest.raises(modelfile.ModelFileError, match="no such file"):
        modelfile.load_model_file(tmp_path / "none.npz")
    truncated = tmp_path / "t.npz"
    truncated.write_bytes(path.read_bytes()[:200])
    with pytest.raises(modelfile.ModelFileError, match="cannot be read"):
        modelfile.load_model_file(truncated)
    foreign = tmp_path / "f.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(modelfile.ModelFileError, match="cannot be read|not a heightnav"):
        modelfile.load_model_file(foreign)
    for meta, match in (({"format": "other"}, "not a heightnav model"),
                        ({"format": modelfile.FORMAT, "version": 99}, "version 99"),
                        ({"format": modelfile.FORMAT, "version": 1, "config": {}},
                         "lacks the config's policy")):
        bad = tmp_path / "bad.npz"
        np.savez(bad, __meta__=np.frombuffer(json.dumps(meta).encode(), np.uint8))
        with pytest.raises(modelfile.ModelFileError, match=match):
            modelfile.load_model_file(bad)
    diverged = modelfile.save_model_file(
        tmp_path / "nan.npz", cfg, scen, {"a.weight": np.array([np.nan], np.float32)})
    with pytest.raises(modelfile.ModelFileError, match="NaN"):
        modelfile.load_model_file(diverged)


def test_a_model_file_reads_without_pickle(tmp_path):
    """An object array (a pickle) inside a model file is refused, never unpickled."""
    path = tmp_path / "p.npz"
    meta = {"format": modelfile.FORMAT, "version": 1, "config": {"policy": "height"},
            "scenario": {}}
    np.savez(path, __meta__=np.frombuffer(json.dumps(meta).encode(), np.uint8),
             evil=np.array([object()], dtype=object))
    with pytest.raises(modelfile.ModelFileError, match="cannot be read"):
        modelfile.load_model_file(path)


def test_shipped_models_are_model_files_and_the_checkpoint_loader_reads_them():
    from heightnav.core.checkpoint import load_checkpoint

    names = modelfile.shipped_names()
    assert {"height", "homogat", "dsrnn", "astar_cnn", "drl_vo"} <= set(names)
    assert not list(modelfile.SHIPPED_DIR.glob("*.pt"))  # one format, one copy each
    data = load_checkpoint("homogat")
    header = modelfile.read_header(modelfile.shipped_model("homogat"))
    assert data["config"] == header["config"]
    assert all(isinstance(v, torch.Tensor) for v in data["model"].values())


def test_numpy_masked_softmax_equals_torch_s_including_rows_with_nothing_visible():
    """The runtime's masked softmax is the networks' (``policies.base.masked_softmax``):
    masked entries weigh 0 and a row with nothing visible is all zeros (not uniform)."""
    from heightnav.policies.base import masked_softmax
    from heightnav.policies.numpy_nets import _masked_softmax

    rng = np.random.default_rng(0)
    scores = rng.normal(size=(64, 11)).astype(np.float32) * 4
    mask = rng.random((64, 11)) < 0.4
    mask[:5] = False  # nothing visible
    got = _masked_softmax(scores, mask)
    want = masked_softmax(torch.from_numpy(scores), torch.from_numpy(mask)).numpy()
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert not got[:5].any() and np.allclose(got[5:].sum(-1)[mask[5:].any(-1)], 1.0)


@pytest.mark.parametrize("kwargs", [
    {"pad_fill": 15.0, "temperature": "edges", "carry_padding": True},
    {"temperature": "edges"}, {"carry_padding": True}, {"pad_fill": 15.0}],
    ids=["authors", "temperature", "carry", "fill"])
def test_the_numpy_dsrnn_equals_torch_in_the_authors_form(kwargs):
    """DS-RNN's switches back to the authors' form (issue 42) run on both runtimes."""
    from heightnav.policies import make

    torch.manual_seed(1)  # random weights: no trained DS-RNN of this form exists yet
    net = make("dsrnn", scenario="train", **kwargs).eval()
    weights = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    env = resolve("goal_seeker", "train", overrides=["sensors.obstacle_vertices=true"],
                  num_envs=ENVS, autoreset=True).env
    _drive_both(net, numpy_network("dsrnn", weights, kwargs, env.cfg), env, seed=7, steps=12)


HEIGHT_AUTHORS = {"hh_pre_proj": True, "rh_value_proj": False, "rh_temperature": "edges",
                  "obstacle_linears": 2}


@pytest.mark.parametrize("kwargs", [HEIGHT_AUTHORS, {"hh_pre_proj": True},
                                    {"rh_value_proj": False}, {"rh_temperature": "edges"},
                                    {"obstacle_linears": 2}],
                         ids=["authors", "pre_proj", "no_value", "temperature", "obstacle"])
def test_the_numpy_height_equals_torch_in_the_authors_form(kwargs):
    """HEIGHT's switches back to the authors' form (issue 42) run on both runtimes (the
    extra q/k/v Linears composed into one map in NumPy)."""
    from heightnav.policies import make

    torch.manual_seed(2)  # random weights: no trained HEIGHT of this form exists yet
    net = make("height", scenario="train", **kwargs).eval()
    weights = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    env = resolve("goal_seeker", "train", num_envs=ENVS, autoreset=True).env
    _drive_both(net, numpy_network("height", weights, kwargs, env.cfg), env, seed=9, steps=12)
