"""When the map is wrong: policies under map-drift levels (issue 44), and the table.

    python dev/drift_table.py run results/drift --policy height --policy dwa [--episodes 500]
    python dev/drift_table.py run results/drift --policy height --label height_fused \
        --set sensors.point_cloud_source=fused    # the same network, another point cloud
    python dev/drift_table.py table results/drift     # writes results/drift/README.md

``run`` evaluates each policy on the five Table II scenarios and the lounge map at every
level of :data:`LEVELS` (``heightnav eval --set``, the same test seeds at every level, one
torch thread), one JSON per policy and level (``OUT/<policy>/<level>.json.gz``); a
finished one is skipped, so the command goes on after an interruption. ``table`` reads
them all: success, obstacle collisions and the loss of success against no drift.
"""

from __future__ import annotations

import argparse
import gzip
import json
import shutil
import subprocess
import sys
from pathlib import Path

SCENARIOS = "train,less_crowded,more_crowded,less_constrained,more_constrained,lounge"
# the map's own furniture drifts too on the lounge (its outer walls do not); the random
# arenas have no map file, where the switch changes nothing
_MOVE = ["drift.move_distance=0.5", "drift.map_obstacles=true"]
LEVELS: dict[str, list[str]] = {
    "none": [],
    "moved_10": ["drift.moved_fraction=0.1", *_MOVE],
    "moved_30": ["drift.moved_fraction=0.3", *_MOVE],
    "moved_50": ["drift.moved_fraction=0.5", *_MOVE],
    "unmapped_on_path": ["drift.unmapped_count=1", "drift.unmapped_placement=path"],
}
LEVEL_TEXT = {
    "none": "no drift",
    "moved_10": "10% of obstacles moved 0.5 m",
    "moved_30": "30% moved 0.5 m",
    "moved_50": "50% moved 0.5 m",
    "unmapped_on_path": "one unmapped obstacle on the start-goal line",
}


def result_path(out: Path, policy: str, level: str) -> Path:
    return out / policy.replace("/", "_") / f"{level}.json.gz"


def run(out: Path, policies: list[str], episodes: int, levels: list[str],
        extra: list[str], label: str | None = None) -> None:
    if label and len(policies) > 1:
        raise SystemExit("--label names one policy's results: give one --policy with it")
    for policy in policies:
        for level in levels:
            dest = result_path(out, label or policy, level)
            if dest.exists():
                print(f"{policy} {level}: done, skipped")
                continue
            dest.parent.mkdir(parents=True, exist_ok=True)
            tmp = dest.with_suffix("")  # .json: eval writes it, then it is gzipped
            cmd = [sys.executable, "-m", "heightnav.cli", "eval", "--policy", policy,
                   "--scenario", SCENARIOS, "--episodes", str(episodes), "--threads", "1",
                   "--no-progress", "--json", str(tmp)]
            overrides = LEVELS[level] + extra
            if overrides:
                cmd += ["--set", *overrides]
            print(f"{policy} {level}: {' '.join(cmd[3:])}", flush=True)
            subprocess.run(cmd, check=True)
            data = json.loads(tmp.read_text())
            if data.get("partial"):
                raise SystemExit(f"{tmp}: interrupted; run again")
            with open(tmp, "rb") as src, gzip.open(dest, "wb") as dst:
                shutil.copyfileobj(src, dst)
            tmp.unlink()


def _load(path: Path) -> dict:
    with gzip.open(path, "rt") as f:
        return json.load(f)


def _pooled(res: dict, key: str = "success_rate") -> float:
    """The mean of a rate over the scenarios (each has the same episode count)."""
    vals = [s[key] for s in res["scenarios"].values()]
    return sum(vals) / len(vals)


def table(out: Path) -> str:
    from heightnav.eval.report import mcnemar_exact, paired_success

    policies = sorted(p.name for p in out.iterdir() if p.is_dir())
    lines = ["# When the map is wrong: success under map drift", "",
             f"Written by `python dev/drift_table.py table {out}` from the JSON files beside "
             "it (`python dev/drift_table.py run`; docs/drift.md says what each level is). "
             "Every level runs the same test episodes (seeds 2e12 + 0..N-1): drift draws "
             "from a second stream, so a seed keeps its start, goal, people and mapped "
             "obstacles. Cell: success / obstacle-collision rate / change of success "
             "against no drift, with its exact McNemar p on the paired episodes.", ""]
    summary = ["## Pooled over the six scenarios", "",
               "| policy | " + " | ".join(LEVEL_TEXT[lv] for lv in LEVELS) + " |",
               "|---|" + "---|" * len(LEVELS)]
    for policy in policies:
        results = {lv: _load(result_path(out, policy, lv)) for lv in LEVELS
                   if result_path(out, policy, lv).exists()}
        if "none" not in results:
            continue
        base = results["none"]
        scenarios = list(base["scenarios"])
        episodes = base["episodes_per_scenario"]
        extra = base.get("overrides", [])
        lines += [f"## {policy} ({episodes} episodes per cell"
                  + (f"; `--set {' '.join(extra)}`" if extra else "") + ")", "",
                  "| drift | " + " | ".join(scenarios) + " |",
                  "|---|" + "---|" * len(scenarios)]
        row = [f"{_pooled(base):.3f}"] + [
            f"{_pooled(results[lv]):.3f} ({_pooled(results[lv]) - _pooled(base):+.3f})"
            if lv in results else "-" for lv in list(LEVELS)[1:]]
        for lv, res in results.items():
            cells = []
            for sc in scenarios:
                s = res["scenarios"].get(sc)
                if s is None:
                    cells.append("-")
                    continue
                cell = f"{s['success_rate']:.3f} / {s['obstacle_collision_rate']:.3f}"
                if lv != "none":
                    pair = paired_success(s["records"], base["scenarios"][sc]["records"])
                    p = mcnemar_exact(pair["only_first"], pair["only_second"])
                    cell += f" / {pair['difference']:+.3f} (p {p:.2g})"
                cells.append(cell)
            lines.append(f"| {LEVEL_TEXT[lv]} | " + " | ".join(cells) + " |")
        lines.append("")
        summary.append(f"| {policy} | " + " | ".join(row) + " |")
    head = 4  # title, blank, text, blank
    return "\n".join(lines[:head] + summary + [""] + lines[head:])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    r.add_argument("--policy", action="append", required=True)
    r.add_argument("--episodes", type=int, default=500)
    r.add_argument("--level", action="append", choices=list(LEVELS), default=None)
    r.add_argument("--set", nargs="*", default=[], help="more overrides at every level "
                   "(e.g. sensors.point_cloud_source=fused for a fused-source model)")
    r.add_argument("--label", default=None, help="the results' folder name (default: the "
                   "policy's): one policy under other settings")
    t = sub.add_parser("table")
    t.add_argument("out", type=Path)
    args = ap.parse_args()
    if args.cmd == "run":
        run(args.out, args.policy, args.episodes, args.level or list(LEVELS), args.set,
            args.label)
    else:
        text = table(args.out)
        (args.out / "README.md").write_text(text + "\n")
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
