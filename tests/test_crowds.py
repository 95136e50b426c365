"""Recorded crowds: the shipped scenes' time bases, the loader, resampling."""

import gzip

import numpy as np
import pytest

from heightnav.crowds import CrowdError, load_recording, load_scene, shipped_scenes


@pytest.mark.parametrize("name", ["eth", "hotel", "zara1", "zara2"])
def test_shipped_scenes_walk_at_real_walking_speeds(name):
    """Median speed 1.0-1.6 m/s (people walking; the univ scenes hold many standing
    students and are checked below). A wrong time base fails here: ETH read at the UCY
    rate (0.4 s per 10 frames) walks at 2.4 m/s."""
    rec = load_scene(name)
    median = float(np.median(rec.speeds()))
    assert 1.0 <= median <= 1.6, (name, median)
    assert rec.annotation_step == pytest.approx(10 / rec.fps)
    assert len(np.unique(rec.ped_ids)) > 100


def test_eth_has_its_own_time_base():
    from heightnav.crowds.io import DATA_DIR

    eth = load_scene("eth")
    assert eth.fps == 15.0 and eth.annotation_step == pytest.approx(2 / 3)
    # the same file at the UCY videos' 25 fps: people would run
    as_ucy = load_recording(DATA_DIR / shipped_scenes()["eth"]["file"], fps=25.0)
    assert np.median(as_ucy.speeds()) > 2.0


def test_univ_scenes_load_with_slower_crowds():
    for name in ("univ", "univ3"):
        speeds = load_scene(name).speeds()
        assert 0.3 < np.median(speeds) < 1.0 and np.percentile(speeds, 90) < 2.0, name
    assert set(shipped_scenes()) == {"eth", "hotel", "univ", "univ3", "zara1", "zara2"}


def test_resampling_interpolates_inside_a_track_and_never_across_a_gap(tmp_path):
    # person 1 walks x = 0.1 m per frame from frame 0 to 40, every 10 frames; person 2
    # is seen at frames 0-10 and again at 60-70 (a gap of 5 annotation steps)
    rows = [(f, 1, 0.1 * f, 2.0) for f in range(0, 41, 10)]
    rows += [(0, 2, 0.0, 0.0), (10, 2, 1.0, 0.0), (60, 2, 5.0, 0.0), (70, 2, 6.0, 0.0)]
    path = tmp_path / "mine.txt.gz"
    with gzip.open(path, "wt") as f:
        for r in rows[::-1]:  # any order
            f.write("\t".join(str(v) for v in r) + "\n")
    rec = load_recording(path, fps=25.0)
    assert rec.annotation_step == pytest.approx(0.4)
    tracks = rec.resample(0.1)
    one = [t for t in tracks if t.ped_id == 1]
    assert len(one) == 1 and one[0].start == 0
    t = np.arange(len(one[0].positions)) * 0.1
    np.testing.assert_allclose(one[0].positions[:, 0], 0.1 * 25.0 * t, atol=1e-12)
    assert len(one[0].positions) == 17  # 0 .. 1.6 s
    two = sorted((t for t in tracks if t.ped_id == 2), key=lambda t: t.start)
    assert [t.start for t in two] == [0, 24] and [len(t.positions) for t in two] == [5, 5]
    np.testing.assert_allclose(two[1].positions[0], (5.0, 0.0))


@pytest.mark.parametrize("text, match", [
    ("0 1 2.0\n", "expected 'frame ped_id x y'"),
    ("0 1 a b\n", "not numbers"),
    ("0 1 nan 1\n", "not finite"),
    ("# only a comment\n", "no rows"),
    ("0 1 0 0\n0 1 1 1\n", "appears twice"),
])
def test_bad_recordings_name_the_line(tmp_path, text, match):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(CrowdError, match=match):
        load_recording(path, fps=25.0)


def test_bad_time_base_and_unknown_scene_are_refused(tmp_path):
    path = tmp_path / "ok.txt"
    path.write_text("0 1 0 0\n10 1 1 0\n")
    for fps in (0, -1, float("nan"), "25"):
        with pytest.raises(CrowdError, match="fps"):
            load_recording(path, fps=fps)
    with pytest.raises(CrowdError, match="shipped: eth"):
        load_scene("times_square")
    with pytest.raises(CrowdError, match="no such file"):
        load_recording(tmp_path / "nope.txt", fps=25.0)
