"""Seeded trajectories of every planner and every shipped network, recorded, to show that
a refactor changes nothing: record before, record after, compare bit for bit.

    python dev/trajectories.py record before.json
    python dev/trajectories.py record after.json
    python dev/trajectories.py compare before.json after.json

``--seeds N`` records seeds 0..N-1 (default 3); the policies are every planner on
``train`` and ``hallway`` and one shipped network of every kind on its scenario.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from heightnav.policies import PLANNERS
from heightnav.viz.recording import load_recording, save_recording
from heightnav.viz.viewer import record

SCENARIOS = ("train", "hallway")
# one shipped network of every kind (HEIGHT, its hallway model, the learned baselines)
NETWORKS = (("height", "train"), ("height_hallway", "hallway"), ("homogat", "train"),
            ("dsrnn", "train"), ("astar_cnn", "train"), ("drl_vo", "train"))


def specs() -> list[tuple[str, str]]:
    return [(p, s) for p in PLANNERS for s in SCENARIOS] + list(NETWORKS)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("out")
    r.add_argument("--seeds", type=int, default=3, help="episodes per policy (seeds 0..N-1)")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args()
    if args.cmd == "record":
        eps, seeds = [], tuple(range(args.seeds))
        for policy, scenario in specs():
            eps += record(policy, scenario, seeds)
            outcomes = [e["outcome"] for e in eps[-len(seeds):]]
            print(f"{policy} on {scenario}: {outcomes.count('success')} of {len(seeds)} "
                  "reached the goal", flush=True)
        save_recording(eps, args.out)
        return 0
    a, b = load_recording(args.a)["episodes"], load_recording(args.b)["episodes"]

    def key(e: dict) -> tuple:
        return e["policy"], e["scenario"], e["seed"]

    after = {key(e): e for e in b}
    added = set(after) - {key(e) for e in a}
    if added:  # a new planner or model: nothing to compare it with
        print(f"{len(added)} episodes only in {args.b}: "
              f"{sorted({k[0] for k in added})}")
    bad = 0
    for x in a:
        name = f"{x['policy']} {x['scenario']} seed {x['seed']}"
        y = after.get(key(x))
        if y is None:
            bad += 1
            print(f"MISSING: {name}")
            continue
        diff = [k for k in x["arrays"] if k not in y["arrays"] or
                x["arrays"][k].shape != y["arrays"][k].shape or
                not np.array_equal(x["arrays"][k], y["arrays"][k])]
        if diff or x["outcome"] != y["outcome"] or x["metrics"] != y["metrics"]:
            bad += 1
            print(f"DIFFERENT: {name}: {diff or 'outcome/metrics'}")
    print(f"{len(a) - bad} of {len(a)} episodes bit-identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
