"""Write (or check) the model store's manifest, ``src/heightnav/models/manifest.yaml``.

    python dev/manifest.py            # rewrite it from the model files, git and the records
    python dev/manifest.py --check    # exit 1 if it is stale (CI runs the test instead)

One entry per shipped model: its weights file and their SHA-256, what the header says
(network, training scenario, env steps, seed), where its card and training run live in
the repository, the commits that last wrote the weights (``weights_commit``) and first
added the training run (``run_commit``: the run was trained at or before it; the model
file does not record the code it was trained with), and its test success per
setting recomputed from the test records named in ``RECORDS`` (or the run's own
``eval.json.gz``). ``--policy NAME``, ``heightnav.load(NAME)`` and ``heightnav models``
read the manifest; a model file that it does not list is not shipped.
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # this checkout's heightnav, installed or not

from heightnav.eval.report import load_results  # noqa: E402
from heightnav.modelfile import read_header  # noqa: E402

SHIPPED = ROOT / "src" / "heightnav" / "models"
MANIFEST = SHIPPED / "manifest.yaml"
# test records of the models trained outside a sweep (a sweep's trial keeps its own,
# models/NAME/run/eval.json.gz)
RECORDS = {
    "height": "results/faithful/height.json",
    "height_hallway": "results/hallway/height_hallway.json",
    "height_atrium": "results/atrium/height_atrium.json",
    "height_robust": "results/generalization/height_robust.json.gz",
}
HEADER = ("# The model store: one entry per shipped model (heightnav.modelfile reads it).\n"
          "# Written by `python dev/manifest.py` from the model files, git and the test\n"
          "# records; tests/test_manifest.py checks it. Do not edit by hand.\n")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def commit_of(path: Path, first: bool = False) -> str:
    """The short commit that last wrote ``path`` (``first``: that first added it);
    'uncommitted' if git does not hold it as it is, 'unknown' without git history."""
    rel = str(path.relative_to(ROOT))
    log = ["git", "log", "--format=%h"] + (["--diff-filter=A"] if first else ["-1"])
    try:
        dirty = subprocess.run(["git", "status", "--porcelain", "--", rel], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        if dirty and not first:
            return "uncommitted"
        out = subprocess.run([*log, "--", rel], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return (out[-1] if first else out[0]) if out else ("uncommitted" if dirty else "unknown")


def records_path(name: str) -> Path | None:
    rel = RECORDS.get(name, f"models/{name}/run/eval.json.gz")
    path = ROOT / rel
    return path if path.is_file() else None


def test_success(path: Path) -> dict[str, Any]:
    (data,) = load_results([path])
    return {"records": str(path.relative_to(ROOT)),
            "episodes": int(data["episodes_per_scenario"]),
            "success": {sc: round(float(s["success_rate"]), 4)
                        for sc, s in data["scenarios"].items()}}


def entry(weights: Path) -> dict[str, Any]:
    name = weights.stem
    meta = read_header(weights)
    cfg, counters = meta["config"], meta.get("counters") or {}
    out: dict[str, Any] = {
        "weights": weights.name,
        "sha256": sha256(weights),
        "network": cfg["policy"],
        "trained_on": meta["scenario"].get("name", "?") + (" (a training mix)"
                                                           if cfg.get("mix") else ""),
        "env_steps": int(counters.get("global_step", 0)),
        "seed": cfg.get("seed"),
        "weights_commit": commit_of(weights),
    }
    for key, rel in (("card", f"models/{name}/README.md"), ("run", f"models/{name}/run")):
        if (ROOT / rel).exists():
            out[key] = rel
    if (ROOT / f"models/{name}/run/progress.csv").exists():
        out["run_commit"] = commit_of(ROOT / f"models/{name}/run/progress.csv", first=True)
    rec = records_path(name)
    if rec is not None:
        out["test"] = test_success(rec)
    return out


def build() -> dict[str, Any]:
    return {p.stem: entry(p) for p in sorted(SHIPPED.glob("*.npz"))}


def render(manifest: dict[str, Any]) -> str:
    return HEADER + yaml.safe_dump(manifest, sort_keys=False, width=100)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the manifest is stale")
    args = ap.parse_args()
    built = build()
    if args.check:
        # the commits are git's view of this checkout (a shallow clone sees other ones)
        def content(m: dict[str, Any]) -> dict[str, Any]:
            return {n: {k: v for k, v in e.items() if not k.endswith("commit")}
                    for n, e in m.items()}

        stored = yaml.safe_load(MANIFEST.read_text()) if MANIFEST.is_file() else None
        ok = isinstance(stored, dict) and content(stored) == content(built)
        print("manifest is current" if ok else f"{MANIFEST} is stale: run python "
              "dev/manifest.py")
        return 0 if ok else 1
    text = render(built)
    MANIFEST.write_text(text)
    print(f"wrote {MANIFEST} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
