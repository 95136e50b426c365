"""The model store's manifest: every shipped model listed once, each entry true to its
weights file and its test records."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

import heightnav.modelfile as modelfile
from heightnav.eval.report import load_results

ROOT = Path(__file__).resolve().parents[1]


def test_every_model_file_in_the_package_is_listed_and_nothing_else():
    files = {p.name for p in modelfile.SHIPPED_DIR.glob("*.npz")}
    listed = modelfile.manifest()
    assert {e["weights"] for e in listed.values()} == files
    assert sorted(listed) == modelfile.shipped_names()
    assert all(modelfile.shipped_model(n) == modelfile.SHIPPED_DIR / e["weights"]
               for n, e in listed.items())
    assert modelfile.shipped_model("not_a_model") is None


@pytest.mark.parametrize("name", modelfile.shipped_names())
def test_an_entry_is_true_to_its_weights_and_its_test_records(name):
    e = modelfile.manifest()[name]
    path = modelfile.shipped_model(name)
    assert hashlib.sha256(path.read_bytes()).hexdigest() == e["sha256"]
    meta = modelfile.read_header(path)
    assert e["network"] == meta["config"]["policy"]
    assert e["env_steps"] == meta["counters"]["global_step"]
    assert e["seed"] == meta["config"].get("seed")
    for key in ("card", "run"):
        assert (ROOT / e[key]).exists(), f"{name}: {key} {e[key]} is missing"
    (data,) = load_results([ROOT / e["test"]["records"]])
    assert e["test"]["episodes"] == data["episodes_per_scenario"]
    assert e["test"]["success"] == {sc: round(s["success_rate"], 4)
                                    for sc, s in data["scenarios"].items()}


def test_the_manifest_is_what_the_generator_writes():
    out = subprocess.run([sys.executable, str(ROOT / "dev" / "manifest.py"), "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_a_broken_manifest_is_a_clear_error(tmp_path, monkeypatch):
    bad = tmp_path / "manifest.yaml"
    bad.write_text("height: [unclosed\n")
    monkeypatch.setattr(modelfile, "MANIFEST", bad)
    modelfile._manifest.cache_clear()
    try:
        with pytest.raises(modelfile.ModelFileError, match="manifest cannot be read"):
            modelfile.shipped_names()
    finally:
        monkeypatch.undo()
        modelfile._manifest.cache_clear()


def test_a_model_file_the_manifest_does_not_list_is_not_shipped(tmp_path, monkeypatch):
    import shutil

    src = modelfile.shipped_model("height")
    shutil.copy(src, tmp_path / "height.npz")
    shutil.copy(src, tmp_path / "stray.npz")
    entry = modelfile.manifest()["height"]
    (tmp_path / "manifest.yaml").write_text(json.dumps({"height": entry}))
    monkeypatch.setattr(modelfile, "SHIPPED_DIR", tmp_path)
    monkeypatch.setattr(modelfile, "MANIFEST", tmp_path / "manifest.yaml")
    modelfile._manifest.cache_clear()
    try:
        assert modelfile.shipped_names() == ["height"]
        assert modelfile.shipped_model("stray") is None
        assert modelfile.shipped_model("height") == tmp_path / "height.npz"
    finally:
        monkeypatch.undo()
        modelfile._manifest.cache_clear()


def test_models_details_show_each_entry(capsys):
    from heightnav.cli import main

    assert main(["models", "--details"]) == 0
    out = capsys.readouterr().out
    for name, e in modelfile.manifest().items():
        assert f"sha256 {e['sha256'][:16]}" in out and e["card"] in out, name
        assert e["test"]["records"] in out, name
