"""Networks: masks and padding, permutation invariance, recurrence, gradients, dtypes."""

import math

import numpy as np
import pytest
import torch

from heightnav.bench import policy_inputs
from heightnav.policies import NETWORKS, make, sensor_overrides
from heightnav.policies.base import masked_softmax, robot_frame
from heightnav.policies.gru import masked_gru_sequence
from heightnav.sim.env import BatchedNavEnv

HUMAN_SET = ("height", "height_no_attn", "height_rh", "height_hh", "homogat", "dsrnn",
             "dsrnn_circles")


def _net(name, **kw):
    torch.manual_seed(0)
    return make(name, scenario="train", **kw).eval()


_OBS_CACHE: dict = {}


def _obs(net, batch=8, seed=3):
    # one simulator reset per (batch, seed), shared by every network
    if (batch, seed) not in _OBS_CACHE:
        everything = make("height", scenario="train")
        everything.obs_keys = (*everything.obs_keys, "lidar", "human_grid", "obstacle_circles",
                               "obstacle_circle_mask", "obstacle_vertices",
                               "obstacle_vertex_mask", "waypoints", "subgoal")
        _OBS_CACHE[batch, seed] = policy_inputs(everything, "train", batch, seed)
    return {k: _OBS_CACHE[batch, seed][k].clone() for k in net.obs_keys}


def _step(net, obs, state=None):
    batch = next(iter(obs.values())).shape[0]
    state = net.initial_state(batch) if state is None else state
    with torch.no_grad():
        return net(obs, state, torch.zeros(batch, dtype=torch.bool))


def _with_humans(obs, visible, rng):
    """Obs with exactly ``visible`` random visible humans in the first slots, and random
    garbage in the padded ones."""
    obs = {k: v.clone() for k, v in obs.items()}
    b, m, _ = obs["humans"].shape
    obs["humans"] = torch.from_numpy(rng.normal(0, 3, (b, m, 4)).astype(np.float32))
    mask = torch.zeros(b, m, dtype=torch.bool)
    mask[:, :visible] = True
    obs["human_mask"] = mask
    return obs


def test_registry_lists_every_network_and_rejects_unknown_names():
    for name in NETWORKS:
        assert _net(name).num_parameters() > 0
    with pytest.raises(KeyError, match="unknown policy"):
        make("no_such_policy")
    assert sensor_overrides("dsrnn") == {"sensors.obstacle_vertices": True}
    assert sensor_overrides("dsrnn_circles") == {"sensors.obstacle_circles": True}


@pytest.mark.parametrize("name", HUMAN_SET)
def test_padded_slots_never_reach_the_output(name):
    net = _net(name)
    rng = np.random.default_rng(0)
    obs = _with_humans(_obs(net), 4, rng)
    ref = _step(net, obs)
    changed = {k: v.clone() for k, v in obs.items()}
    changed["humans"][:, 4:] = torch.from_numpy(
        rng.normal(0, 50, changed["humans"][:, 4:].shape).astype(np.float32))
    perm = torch.tensor([0, 1, 2, 3, 8, 6, 10, 5, 7, 4, 9])
    changed["humans"] = changed["humans"][:, perm]
    out = _step(net, changed)
    torch.testing.assert_close(out.logits, ref.logits, rtol=0, atol=0)
    torch.testing.assert_close(out.value, ref.value, rtol=0, atol=0)
    torch.testing.assert_close(out.state, ref.state, rtol=0, atol=0)


def test_padded_obstacle_circles_never_reach_dsrnn_circles_output():
    net = _net("dsrnn_circles")
    obs = _obs(net)
    ref = _step(net, obs)
    changed = {k: v.clone() for k, v in obs.items()}
    pad = ~changed["obstacle_circle_mask"]
    assert pad.any()
    changed["obstacle_circles"][pad] = 123.0
    torch.testing.assert_close(_step(net, changed).logits, ref.logits, rtol=0, atol=0)


def test_dsrnn_keeps_no_edge_state_for_padding_and_padding_never_reaches_later_steps():
    net = _net("dsrnn")
    rng = np.random.default_rng(4)
    clean = _with_humans(_obs(net), 4, rng)
    obstacle_pad = ~clean["obstacle_vertex_mask"]
    assert obstacle_pad.any() and clean["obstacle_vertex_mask"].any()
    states = [net.initial_state(8), net.initial_state(8)]
    start = torch.zeros(8, dtype=torch.bool)
    for _ in range(3):
        noisy = {k: v.clone() for k, v in clean.items()}
        noisy["humans"][:, 4:] = torch.from_numpy(rng.normal(0, 50, (8, 7, 4)).astype(np.float32))
        noisy["obstacle_vertices"][obstacle_pad] = torch.from_numpy(
            rng.normal(0, 50, (int(obstacle_pad.sum()), 8)).astype(np.float32))
        with torch.no_grad():
            outs = [net(o, h, start) for o, h in zip((clean, noisy), states, strict=True)]
        torch.testing.assert_close(outs[1].logits, outs[0].logits, rtol=0, atol=0)
        torch.testing.assert_close(outs[1].state, outs[0].state, rtol=0, atol=0)
        states = [o.state for o in outs]
    _, _, spatial = net._split(states[0])
    slots = torch.cat([clean["human_mask"], clean["obstacle_vertex_mask"]], dim=1)
    assert spatial.abs().sum(-1)[slots].min() > 0 and not spatial[~slots].any()


DSRNN_AUTHORS = {"pad_fill": 15.0, "temperature": "edges", "carry_padding": True}
"""DS-RNN as the authors have it: every mend switched back (issue 42's faithful row)."""


@pytest.mark.parametrize("kwargs", [{}, DSRNN_AUTHORS, {"carry_padding": True}],
                         ids=["ours", "authors", "carry_only"])
def test_dsrnn_sequence_equals_stepping_while_slots_come_and_go(kwargs):
    # humans entering and leaving detection every step, and an episode start: the
    # sequence path must reset exactly the edge states the stepping path resets
    net = _net("dsrnn", **kwargs)
    rng = np.random.default_rng(7)
    base = _with_humans(_obs(net, batch=4), 11, rng)
    t_len = 5
    seq = {k: v[None].repeat(t_len, *([1] * v.dim())) for k, v in base.items()}
    seq["humans"] = torch.from_numpy(rng.normal(0, 3, (t_len, 4, 11, 4)).astype(np.float32))
    seq["human_mask"] = torch.from_numpy(rng.random((t_len, 4, 11)) < 0.5)
    starts = torch.zeros(t_len, 4, dtype=torch.bool)
    starts[2, 1] = True
    h0 = net.initial_state(4)
    with torch.no_grad():
        out = net.forward_sequence(seq, h0, starts)
        h, logits = h0, []
        for t in range(t_len):
            step = net({k: v[t] for k, v in seq.items()}, h, starts[t])
            h = step.state
            logits.append(step.logits)
    torch.testing.assert_close(out.logits, torch.stack(logits), rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(out.state, h, rtol=1e-4, atol=1e-5)


def test_dsrnn_in_the_authors_form_attends_to_padding_and_carries_its_states():
    """Each switch back to the authors' form does what it says: the padded slots hold
    15s and get attention weight (their score scale grows with the slot count), and their
    edge states go on; ours masks them out and zeroes them."""
    from heightnav.policies.catalog import attention_score_scale

    rng = np.random.default_rng(4)
    ours, theirs = _net("dsrnn"), _net("dsrnn", **DSRNN_AUTHORS)
    obs = _with_humans(_obs(ours), 4, rng)
    pad = torch.cat([~obs["human_mask"], ~obs["obstacle_vertex_mask"]], dim=1)
    assert pad.any()
    for net in (ours, theirs):
        h = net.initial_state(8)
        for _ in range(2):
            h = _step(net, obs, h).state
        weights = torch.cat([net.last_attention["rh"], net.last_attention["obstacles"]], 1)
        _, _, spatial = net._split(h)
        if net is ours:
            assert not weights[pad].any() and not spatial[pad].any()
        else:
            assert (weights[pad] > 0).all() and (spatial[pad].abs().sum(-1) > 0).all()
    # the padding's inputs are the authors' 15s: other padded values change nothing
    noisy = {k: v.clone() for k, v in obs.items()}
    noisy["humans"][~obs["human_mask"]] = 123.0
    torch.testing.assert_close(_step(theirs, noisy).logits, _step(theirs, obs).logits)
    assert attention_score_scale("edges", 30, 128) == pytest.approx(30 / math.sqrt(128))
    assert attention_score_scale("sqrt", 30, 128) == pytest.approx(1 / math.sqrt(128))
    with pytest.raises(ValueError, match="temperature"):
        _net("dsrnn", temperature="hot")


HEIGHT_AUTHORS = {"hh_pre_proj": True, "rh_value_proj": False, "rh_temperature": "edges",
                  "obstacle_linears": 2}
"""HEIGHT as the authors have it (fidelity row 15; issue 42's faithful HEIGHT row)."""


def test_height_in_the_authors_form_has_their_layers_and_their_rh_temperature():
    """The paper-size HEIGHT in the authors' form has their ~479k parameters (extra q/k/v
    Linears, no RH value projection, a second Linear after the CNN); its RH weights
    sharpen with the number of human slots (num_edges / sqrt(d)) where ours, scaled by
    1 / sqrt(d), do not depend on padding; the human features are pooled as they are."""
    ours, theirs = _net("height"), _net("height", **HEIGHT_AUTHORS)
    count = lambda net: sum(p.numel() for p in net.parameters())  # noqa: E731
    assert (count(ours), count(theirs)) == (435_418, 478_746)
    assert theirs.rh_value is None and len(theirs.hh.pre) == 3
    rng = np.random.default_rng(5)
    obs = _with_humans(_obs(ours), 3, rng)
    wider = {k: v.clone() for k, v in obs.items()}  # the same people, twice the slots
    wider["humans"] = torch.cat([obs["humans"], obs["humans"]], 1)
    wider["human_mask"] = torch.cat([obs["human_mask"], torch.zeros_like(obs["human_mask"])], 1)
    for net in (ours, theirs):
        _step(net, obs)
        narrow_w = net.last_attention["rh"]
        _step(net, wider)
        wide_w = net.last_attention["rh"][:, :obs["humans"].shape[1]]
        if net is ours:
            torch.testing.assert_close(wide_w, narrow_w)
        else:  # twice the temperature: the largest weight grows
            assert (wide_w.max(1).values > narrow_w.max(1).values + 1e-4).all()
    with pytest.raises(ValueError, match="rh_temperature"):
        _net("height", rh_temperature="hot")
    with pytest.raises(ValueError, match="obstacle_linears"):
        _net("height", obstacle_linears=3)


def test_dsrnn_circles_skipping_all_padding_slots_changes_nothing_but_the_work():
    net = _net("dsrnn_circles")
    obs = _obs(net, batch=16)
    mask = obs["obstacle_circle_mask"]
    used = mask.sum(1)
    # the case that matters: rows of different sizes, all far below the padded width
    assert used.min() < used.max() < mask.shape[1] // 2
    # a row whose circles are not a prefix: the cut must keep its last visible slot
    obs["obstacle_circle_mask"][0, int(used.max()) + 5] = True
    obs["obstacle_circles"][0, int(used.max()) + 5] = torch.tensor([0.5, -0.3])
    outs, attention = [], []
    for trim in (True, False):
        net.trim_padding = trim
        outs.append(_step(net, obs))
        attention.append(net.last_attention["obstacles"])
    torch.testing.assert_close(outs[0].logits, outs[1].logits, rtol=0, atol=0)
    torch.testing.assert_close(outs[0].state, outs[1].state, rtol=0, atol=0)
    torch.testing.assert_close(attention[0], attention[1], rtol=0, atol=0)
    assert attention[0].shape == mask.shape and attention[0][0, int(used.max()) + 5] > 0


@pytest.mark.parametrize("name", HUMAN_SET)
def test_reordering_visible_humans_leaves_the_output_unchanged(name):
    net = _net(name)
    rng = np.random.default_rng(1)
    obs = _with_humans(_obs(net), 6, rng)
    ref = _step(net, obs)
    perm = torch.tensor([5, 3, 0, 4, 1, 2, 6, 7, 8, 9, 10])
    shuffled = dict(obs)
    shuffled["humans"] = obs["humans"][:, perm]
    out = _step(net, shuffled)
    torch.testing.assert_close(out.logits, ref.logits, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(out.value, ref.value, rtol=1e-5, atol=1e-5)


def test_visible_humans_do_change_the_output():
    # the invariances above are not vacuous: moving a visible human matters
    net = _net("height")
    rng = np.random.default_rng(2)
    obs = _with_humans(_obs(net), 3, rng)
    ref = _step(net, obs)
    moved = {k: v.clone() for k, v in obs.items()}
    moved["humans"][:, 0, :2] += 1.0
    assert not torch.allclose(_step(net, moved).logits, ref.logits)


@pytest.mark.parametrize("name", HUMAN_SET)
@pytest.mark.parametrize("visible", [0, 1, 11])
@pytest.mark.parametrize("batch", [1, 256])
def test_shapes_and_finiteness_for_any_number_of_humans(name, visible, batch):
    net = _net(name)
    obs = _with_humans(_obs(net, batch), visible, np.random.default_rng(visible))
    out = _step(net, obs)
    assert out.logits.shape == (batch, 9)
    assert out.value.shape == (batch,)
    assert out.state.shape == (batch, net.hidden_size)
    assert torch.isfinite(out.logits).all() and torch.isfinite(out.value).all()


def test_attention_weights_are_exposed_and_respect_the_mask():
    net = _net("height")
    obs = _with_humans(_obs(net), 3, np.random.default_rng(4))
    _step(net, obs)
    rh, hh = net.last_attention["rh"], net.last_attention["hh"]
    assert rh.shape == (8, 11) and hh.shape == (8, 11, 11)
    torch.testing.assert_close(rh.sum(-1), torch.ones(8))
    assert (rh[:, 3:] == 0).all() and (hh[:, :, 3:] == 0).all()


def test_masked_softmax_with_nothing_visible_is_zero_not_nan():
    w = masked_softmax(torch.randn(2, 5), torch.zeros(2, 5, dtype=torch.bool))
    assert torch.equal(w, torch.zeros(2, 5))


@pytest.mark.parametrize("name", NETWORKS)
def test_episode_start_resets_the_recurrent_state(name):
    net = _net(name)
    obs = _obs(net, 4)
    fresh = _step(net, obs)
    old = torch.randn(4, net.hidden_size)
    with torch.no_grad():
        reset = net(obs, old, torch.ones(4, dtype=torch.bool))
        kept = net(obs, old, torch.zeros(4, dtype=torch.bool))
    torch.testing.assert_close(reset.logits, fresh.logits)
    torch.testing.assert_close(reset.state, fresh.state)
    assert not torch.allclose(kept.state, fresh.state)


@pytest.mark.parametrize("name", ["height", "homogat", "dsrnn", "dsrnn_circles"])
def test_sequence_forward_equals_stepping(name):
    net = _net(name)
    overrides = sensor_overrides(name)
    env = BatchedNavEnv("train", 3, overrides=overrides)
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(0)
    steps, starts = [], []
    start = np.array([True, False, True])
    for _ in range(6):
        steps.append({k: torch.from_numpy(obs[k].copy()) for k in net.obs_keys})
        starts.append(torch.from_numpy(start.copy()))
        obs, _, term, trunc, _ = env.step(rng.integers(0, 9, 3))
        start = term | trunc
        start[1] = len(steps) == 3  # force an episode start mid-sequence
    seq = {k: torch.stack([s[k] for s in steps]) for k in net.obs_keys}
    starts = torch.stack(starts)
    h0 = torch.randn(3, net.hidden_size)
    with torch.no_grad():
        out = net.forward_sequence(seq, h0, starts)
        h = h0
        for t in range(6):
            step = net(steps[t], h, starts[t])
            h = step.state
            torch.testing.assert_close(out.logits[t], step.logits, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(out.state, h, rtol=1e-5, atol=1e-5)


def test_the_hand_written_gru_backward_is_the_gradient_of_the_steps():
    """policies/gru.py back-propagates through time by hand: its gradients (inputs, initial
    state, both weights) must be those of autograd through _gru_step, resets included."""
    gen = torch.Generator().manual_seed(4)
    t_len, batch, hidden = 5, 4, 6
    keep = (torch.rand(t_len, batch, 1, generator=gen) > 0.3).double()
    keep[2, 1] = 0.0  # at least one reset mid-sequence
    args = [torch.randn(t_len, batch, 3 * hidden, generator=gen, dtype=torch.double),
            torch.randn(batch, hidden, generator=gen, dtype=torch.double),
            torch.randn(3 * hidden, hidden, generator=gen, dtype=torch.double) * 0.5,
            torch.randn(3 * hidden, generator=gen, dtype=torch.double)]
    for a in args:
        a.requires_grad_(True)
    # gradcheck in float64 against finite differences (the function computes in float32,
    # so this checks the backward's formulas at float32 accuracy)
    assert torch.autograd.gradcheck(
        lambda x, h, w, b: masked_gru_sequence(x, h, keep, w, b).double(), args,
        eps=1e-3, atol=2e-3, rtol=1e-2)
    # and against autograd through the network's own step, in float32
    net = _net("height", hidden_size=hidden, head_sizes=(8,))
    x, h0 = (a.detach().float().requires_grad_(True) for a in args[:2])
    weight = torch.randn(t_len, batch, hidden, generator=gen)
    grads = []
    for by_hand in (True, False):
        net.zero_grad()
        x.grad = h0.grad = None
        if by_hand:
            out = masked_gru_sequence(x, h0, keep.float(), net.gru_hidden.weight,
                                      net.gru_hidden.bias)
        else:
            h, states = h0, []
            for t in range(t_len):
                h = net._gru_step(x[t], h * keep[t].float())
                states.append(h)
            out = torch.stack(states)
        (out * weight).sum().backward()
        grads.append([x.grad, h0.grad, net.gru_hidden.weight.grad, net.gru_hidden.bias.grad])
    for by_hand, autograd in zip(*grads, strict=True):
        torch.testing.assert_close(by_hand, autograd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("name", NETWORKS)
def test_gradients_reach_every_parameter(name):
    torch.manual_seed(0)
    net = make(name, scenario="train")
    obs = _with_humans(_obs(net, 6), 5, np.random.default_rng(5)) if "humans" in net.obs_keys \
        else _obs(net, 6)
    # a robot in motion (a reset one stands: v = w = 0 would starve inputs made of them)
    obs["robot"][:, 5:7] = torch.tensor([[0.3, -0.2]])
    seq = {k: v[None].expand(2, *v.shape) for k, v in obs.items()}
    out = net.forward_sequence(seq, torch.randn(6, net.hidden_size),
                               torch.zeros(2, 6, dtype=torch.bool))
    (out.logits.square().sum() + out.value.square().sum()).backward()
    missing = [n for n, p in net.named_parameters() if p.grad is None or not p.grad.any()]
    assert not missing


@pytest.mark.parametrize("name", NETWORKS)
def test_bfloat16_autocast_and_bfloat16_weights(name):
    net = _net(name)
    obs = _obs(net, 4)
    ref = _step(net, obs)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        auto = _step(net, obs)
    assert torch.isfinite(auto.logits).all()
    torch.testing.assert_close(auto.logits.float(), ref.logits, rtol=0.1, atol=0.05)
    net_bf16 = _net(name).to(torch.bfloat16)
    out = _step(net_bf16, obs, net_bf16.initial_state(4).to(torch.bfloat16))
    assert out.logits.dtype == torch.bfloat16 and torch.isfinite(out.logits.float()).all()
    torch.testing.assert_close(out.logits.float(), ref.logits, rtol=0.1, atol=0.05)


def test_subgoal_steering_reads_the_subgoal_instead_of_the_goal():
    torch.manual_seed(0)
    net = make("height", scenario="train", subgoal_lookahead=1.5).eval()
    assert net.obs_keys[-1] == "subgoal"
    obs = policy_inputs(net, "train", 4, seed=1)  # the A* provider fills "subgoal"
    assert obs["subgoal"].shape == (4, 2)
    state, start = net.initial_state(4), torch.zeros(4, dtype=torch.bool)
    with torch.no_grad():
        ref = net(obs, state, start).logits
        moved_goal = {**obs, "robot": obs["robot"].clone()}
        moved_goal["robot"][:, 2:4] += 3.0
        same = net(moved_goal, state, start).logits
        moved_sub = {**obs, "subgoal": obs["subgoal"] + 1.0}
        other = net(moved_sub, state, start).logits
    torch.testing.assert_close(same, ref)
    assert (other - ref).abs().max() > 1e-4
    with pytest.raises(ValueError, match="subgoal_lookahead"):
        make("height", scenario="train", subgoal_lookahead=-1.0)


def test_without_rh_attention_the_humans_are_summed_so_the_crowd_size_counts():
    # the authors' ablation sums the human embeddings: a second person standing exactly
    # where the first stands changes the features (a mean would not see them)
    net = _net("height_hh")
    one = _with_humans(_obs(net), 1, np.random.default_rng(2))
    two = {k: v.clone() for k, v in one.items()}
    two["humans"][:, 1] = two["humans"][:, 0]
    two["human_mask"][:, 1] = True
    net_no_hh = _net("height_no_attn")
    for model in (net, net_no_hh):
        with torch.no_grad():
            f1, f2 = model.encode(one), model.encode(two)
        rh_part = slice(0, model.rh_out[0].out_features)
        assert not torch.allclose(f1[:, rh_part], f2[:, rh_part])
        torch.testing.assert_close(f1[:, rh_part.stop:], f2[:, rh_part.stop:])


def test_sum_padding_sums_the_authors_dummy_person_in_every_empty_slot():
    """sum_padding (the authors' no-RH ablation): each empty slot adds the embedding of a
    person at (15, 15, 15, 15) in the robot frame, whatever the slot held; without it the
    empty slots add nothing."""
    from heightnav.policies.height import PADDING_VALUE, masked_sum

    padded = _net("height_no_attn", sum_padding=True)
    masked = _net("height_no_attn")
    masked.load_state_dict(padded.state_dict())
    rng = np.random.default_rng(4)
    obs = _with_humans(_obs(padded), 3, rng)
    other = _with_humans(obs, 3, rng)
    other["humans"][:, :3] = obs["humans"][:, :3]  # same people, other garbage in padding
    with torch.no_grad():
        torch.testing.assert_close(padded.encode(obs), padded.encode(other))
        rh_part = slice(0, padded.rh_out[0].out_features)
        # the padded sum == the masked sum + (empty slots) x the dummy person's embedding
        _, ego = robot_frame(obs["robot"].float(), obs["humans"].float())
        dummy = padded.human_out(padded.human_embed(torch.full((1, 4), PADDING_VALUE)))
        visible = masked_sum(padded.human_out(padded.human_embed(ego)), obs["human_mask"])
        empty = (~obs["human_mask"]).sum(1, keepdim=True).float()
        torch.testing.assert_close(padded.encode(obs)[:, rh_part],
                                   padded.rh_out(visible + empty * dummy))
        assert not torch.allclose(padded.encode(obs)[:, rh_part],
                                  masked.encode(obs)[:, rh_part])
    with pytest.raises(ValueError, match="sum_padding"):
        make("height", scenario="train", sum_padding=True)  # RH attention has a mask


def test_a_network_built_for_one_setting_drives_every_other():
    # DS-RNN keeps a recurrent state per person and obstacle slot; the settings allow
    # different numbers of both (more_crowded 16 people, train 11), so the same weights
    # must drive each, as a 500-episode test run of a `train` model does.
    from heightnav.policies.episodes import run_episodes

    people = {"more_crowded": 16, "train": 11}
    assert make("dsrnn", scenario="less_crowded").num_humans < people["train"]

    torch.manual_seed(0)
    for name in ("dsrnn", "height", "homogat"):
        net = make(name, scenario="train")
        weights = {k: v.clone() for k, v in net.state_dict().items()}
        for setting in ("more_crowded", "less_crowded", "more_constrained", "train"):
            records = run_episodes(net, setting, [1, 2], num_envs=2,
                                   overrides={"world.max_steps": 5, **sensor_overrides(name)},
                                   shortest_paths=False)
            assert len(records) == 2 and all(1 <= r["steps"] <= 5 for r in records)
            if name == "dsrnn" and setting in people:
                assert net.num_humans == people[setting]
        for k, v in net.state_dict().items():  # driving never changes the weights
            torch.testing.assert_close(v, weights[k])
        if name == "dsrnn":  # back to train's slots at the end
            assert net.hidden_size == make("dsrnn", scenario="train").hidden_size


def test_a_recorded_episode_of_dsrnn_runs_in_a_setting_with_more_people():
    from heightnav.viz.recording import play_episode

    net = make("dsrnn", scenario="train")
    env = BatchedNavEnv("more_crowded", 1, overrides={"world.max_steps": 4,
                                                      **sensor_overrides("dsrnn")})
    play_episode(env, net, seed=3)
    assert net.num_humans == 16
    with pytest.raises(ValueError, match="fit_scenario"):  # a caller that skips the fit
        net.act(policy_inputs(make("dsrnn", scenario="train"), "train", 2),
                net.initial_state(2), torch.ones(2, dtype=torch.bool))
