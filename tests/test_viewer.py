"""Episode recordings and the HTML viewer, checked in a real headless Chromium."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from chromium import Browser, find_chromium

from heightnav.sim.env import BatchedNavEnv
from heightnav.viz import viewer
from heightnav.viz.recording import (
    POINT_CLOUD_SCALE,
    load_recording,
    save_recording,
    to_document,
)

SHIPPED = "src/heightnav/models/height.npz"


@pytest.fixture(scope="module")
def episodes():
    """goal_seeker and DWA on three seeds (seed 1: the goal seeker collides), plus the
    shipped HEIGHT on seed 1 (attention and values)."""
    eps = viewer.record("goal_seeker", "train", [0, 1, 2])
    eps += viewer.record("dwa", "train", [0, 1])
    eps += viewer.record(SHIPPED, "train", [1])
    return eps


def test_recording_is_the_simulated_episode(episodes):
    """Replaying the recorded actions in a fresh env gives the recorded states: poses,
    humans, detections and point cloud (within its millimetre quantization)."""
    ep = episodes[1]
    a = ep["arrays"]
    env = BatchedNavEnv("train", 1, autoreset=False)
    obs, _ = env.reset(seeds=[ep["seed"]])
    H = env.max_humans
    assert ep["num_steps"] == len(a["action"]) == len(a["robot"]) - 1 > 10
    for k in range(ep["num_steps"] + 1):
        s = env.state
        np.testing.assert_allclose(a["robot"][k], [*s.pos[0, H], s.theta[0]], atol=1e-5)
        np.testing.assert_allclose(a["humans"][k, :, :2], s.pos[0, :H], atol=1e-5)
        np.testing.assert_array_equal(a["detected"][k], env.detected[0])
        np.testing.assert_array_equal(a["human_active"][k], s.active[0, :H])
        pc = a["point_cloud"][k] * POINT_CLOUD_SCALE
        np.testing.assert_allclose(pc, obs["point_cloud"][0], atol=POINT_CLOUD_SCALE / 2 + 1e-6)
        if k < ep["num_steps"]:
            obs, reward, *_ = env.step(np.array([a["action"][k]]))
            assert a["reward"][k] == pytest.approx(reward[0], abs=1e-5)
            np.testing.assert_allclose(a["executed_vw"][k], s.exec_vw[0], atol=1e-6)
    assert ep["outcome"] == "collision_human"
    # the reward terms add up to the reward of each step
    np.testing.assert_allclose(a["reward_terms"].sum(1), a["reward"], atol=1e-4)


def test_network_episodes_carry_attention_and_values(episodes):
    ep = episodes[-1]
    a = ep["arrays"]
    T = ep["num_steps"]
    assert a["value"].shape == (T,) and np.isfinite(a["value"]).all()
    rh = a["attention_rh"]
    mask = a["obs_human_mask"][:T].astype(bool)
    assert rh.shape == mask.shape
    # RH weights: a softmax over the detected humans (uint8-quantized), zero elsewhere
    seen = mask.any(1)
    np.testing.assert_allclose(rh.astype(float).sum(1)[seen] / 255, 1.0, atol=12 / 255)
    assert (rh[~mask] == 0).all()
    assert "value" not in episodes[0]["arrays"]  # planners have none


def test_file_round_trip_and_format_errors(episodes, tmp_path):
    path = save_recording(episodes[:2], tmp_path / "rec.json", "t")
    doc = load_recording(path)
    assert doc["version"] == 1 and len(doc["episodes"]) == 2
    for got, want in zip(doc["episodes"], episodes[:2], strict=True):
        assert got["seed"] == want["seed"] and got["outcome"] == want["outcome"]
        for name, arr in want["arrays"].items():
            scale = {"point_cloud": POINT_CLOUD_SCALE}.get(name, 1)
            np.testing.assert_allclose(got["arrays"][name], arr * scale, rtol=1e-6)
    # the same episodes always give the same bytes (no timestamps in the gzip streams)
    assert json.dumps(to_document(episodes[:1])) == json.dumps(to_document(episodes[:1]))
    raw = json.loads(path.read_text())
    with pytest.raises(ValueError, match="newer"):
        load_recording({**raw, "version": 99})
    with pytest.raises(ValueError, match="not a heightnav recording"):
        load_recording({"format": "other"})


def test_seed_lists_and_bad_input(tmp_path):
    assert viewer.parse_seeds("0-3,7") == [0, 1, 2, 3, 7]
    for bad in ("", "3-1", "a", "1-b"):
        with pytest.raises(ValueError):
            viewer.parse_seeds(bad)
    with pytest.raises(ValueError, match="no episodes"):
        viewer.write_page([], tmp_path / "x.html")
    with pytest.raises(ValueError, match=".html"):
        viewer.write_page([{"arrays": {}}], tmp_path / "x.txt")
    with pytest.raises(ValueError, match="results"):
        viewer.from_results({"foo": 1})


def test_failures_page_from_eval(tmp_path):
    """``eval --save-failures`` writes a GIF per failure and one page holding them all."""
    from heightnav.eval.evaluate import evaluate
    from heightnav.viz.failures import save_failures

    results = evaluate("goal_seeker", "train", episodes=6, progress=False)
    failed = [r for r in results["scenarios"]["train"]["records"] if r["outcome"] != "success"]
    assert failed, "the goal seeker should fail some of 6 episodes"
    paths = save_failures(results, tmp_path, limit=2)
    page = tmp_path / "failures.html"
    assert page in paths and len([p for p in paths if p.suffix == ".gif"]) == min(2, len(failed))
    doc = viewer.read_page(page)
    assert [(e["seed"], e["outcome"]) for e in doc["episodes"]] == \
        [(r["seed"], r["outcome"]) for r in failed[:2]]


chromium = find_chromium()
needs_browser = pytest.mark.skipif(chromium is None, reason="no Chromium (OS package "
                                   "'chromium'; HEIGHTNAV_CHROMIUM names another)")


def _robot_pixels(png: bytes, color: str) -> np.ndarray:
    import imageio.v2 as imageio

    img = imageio.imread(io.BytesIO(png))[..., :3].astype(int)
    rgb = np.array([int(color[i:i + 2], 16) for i in (1, 3, 5)])
    ys, xs = np.nonzero(np.abs(img - rgb).sum(-1) < 30)
    return np.stack([xs, ys], 1)


def _choose(b: Browser, element: str, value: str) -> None:
    """Pick ``value`` in the <select> ``element`` as a user would (a change event)."""
    b.evaluate(f"(() => {{ const e = document.getElementById('{element}'); "
               f"e.value = '{value}'; e.dispatchEvent(new Event('change')); }})()")


@needs_browser
def test_viewer_page_in_headless_chromium(episodes, tmp_path):
    page = viewer.write_page(episodes, tmp_path / "view.html", "test </script> title")
    url = page.resolve().as_uri()
    js = "window.heightnavViewer"
    with Browser(chromium) as b:
        b.navigate(url)
        assert b.evaluate(f"{js}.ready") is True
        target = 5  # the HEIGHT episode
        b.evaluate(f"document.querySelector('#episodes tr[data-index=\"{target}\"]')"
                   ".dispatchEvent(new MouseEvent('click', {bubbles: true}))")
        b.evaluate("new Promise(r => setTimeout(r, 200))")
        assert b.evaluate(f"{js}.state().episode") == target
        # uncluttered frames: the robot is the only thing in its colour
        for box in ("show-trails", "show-rays", "show-attention", "show-fov"):
            b.evaluate(f"document.getElementById('{box}').click()")
        robot = episodes[target]["arrays"]["robot"]
        moved = int(np.argmax(np.linalg.norm(robot[:, :2] - robot[0, :2], axis=1) > 1.0))
        assert moved > 0
        centres = []
        for k in (0, moved):
            # step the timeline by script, as a user would: the step button k times
            b.evaluate(f"for (let i = 0; i < {k}; i++) document.getElementById('next').click()"
                       if k else "document.getElementById('timeline').value = 0, "
                       "document.getElementById('timeline').dispatchEvent(new Event('input'))")
            state = b.evaluate(f"{js}.state()")
            assert state["step"] == k
            np.testing.assert_allclose(state["robot"], robot[k], atol=1e-6)
            assert b.evaluate("Number(document.getElementById('timeline').value)") == k
            px = _robot_pixels(b.screenshot(), state["robotColor"])
            assert len(px) > 20, "robot not drawn"
            centre = px.mean(0)
            # drawn where the recording says, in page pixels; the heading line covers a
            # sliver of the disc, so the centroid sits within a pixel or two of the centre
            np.testing.assert_allclose(centre, state["robotOnPage"], atol=2.5)
            expected_px = np.linalg.norm(robot[k, :2] - robot[0, :2]) * state["scale"]
            centres.append(centre)
        assert np.linalg.norm(centres[1] - centres[0]) == pytest.approx(expected_px, abs=3)
        # the slider reaches the last state; the panel shows that step's numbers
        last = episodes[target]["num_steps"]
        b.evaluate(f"document.getElementById('timeline').value = {last}; "
                   "document.getElementById('timeline').dispatchEvent(new Event('input'))")
        assert b.evaluate(f"{js}.state().step") == last
        assert "final state" in b.evaluate("document.getElementById('panel').textContent")
        b.evaluate(f"{js}.setStep(3)")
        panel = b.evaluate("document.getElementById('panel').textContent")
        assert f"{episodes[target]['arrays']['value'][3]:.3f}" in panel
        # the episode list filters by outcome and sorts by nav time
        outcomes = [e["outcome"] for e in episodes]
        for choice, keep in (("failure", lambda o: o != "success"),
                             ("success", lambda o: o == "success"), ("all", lambda o: True)):
            _choose(b, "filter", choice)
            rows = b.evaluate("Array.from(document.querySelectorAll('#episodes tbody tr'), "
                              "r => [Number(r.dataset.index), r.dataset.outcome])")
            want = [i for i, o in enumerate(outcomes) if keep(o)]
            assert [r[0] for r in rows] == want and len(want) > 0
            assert all(keep(o) for _, o in rows)
        _choose(b, "sort", "nav_time")
        order = b.evaluate("Array.from(document.querySelectorAll('#episodes tbody tr'), "
                           "r => Number(r.dataset.index))")
        times = [episodes[i]["metrics"]["nav_time"] for i in order]
        assert times == sorted(times) and sorted(order) == list(range(len(episodes)))
        # side by side: the other policies on the same seed are offered
        b.evaluate(f"{js}.select(1)")
        options = b.evaluate("Array.from(document.getElementById('compare').options, "
                             "o => o.value).filter(v => v)")
        assert sorted(int(v) for v in options) == [4, 5]  # DWA and HEIGHT on seed 1
        _choose(b, "compare", "4")
        b.evaluate("new Promise(r => setTimeout(r, 200))")
        assert b.evaluate(f"{js}.state().compare") == 4
        assert b.evaluate("getComputedStyle(document.getElementById('view-b')).display") != "none"
        # no network: the only request is the page itself, and no page error
        assert b.requests() == [url]
        assert b.evaluate("performance.getEntriesByType('resource').length") == 0
        assert b.console_errors() == []
        assert b.evaluate("document.title") == "test </script> title"


def test_a_drifted_episode_records_the_robots_map_and_the_page_draws_it(tmp_path):
    """Under map drift the recording holds the map beside the true obstacles, and the
    viewer draws it (dashed, in its own colour)."""
    eps = viewer.record("goal_seeker", "drift", [3], overrides=["drift.moved_fraction=1.0"])
    world = eps[0]["world"]
    assert len(world["map_obstacles"]) == len(world["obstacles"])
    assert world["map_obstacles"] != world["obstacles"]  # every obstacle moved
    assert "map_obstacles" not in viewer.record("goal_seeker", "train", [3])[0]["world"]
    if chromium is None:
        return
    page = viewer.write_page(eps, tmp_path / "drift.html", "drift")
    with Browser(chromium) as b:
        b.navigate(page.resolve().as_uri())
        assert b.evaluate("window.heightnavViewer.ready") is True
        assert len(_robot_pixels(b.screenshot(), "#1f3b8c")) > 50  # the map's outlines
