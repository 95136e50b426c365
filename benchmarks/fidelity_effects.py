"""The measured effect of each fidelity switch (docs/fidelity.md): success of a few
policies in the faithful `train` world with one switch set back to heightnav's earlier
choice at a time, on the same test seeds.

    python benchmarks/fidelity_effects.py --episodes 200 \
        --policies orca_reference,dwa_reference,orca,src/heightnav/models/height.pt

Writes a Markdown table to stdout and ``--csv`` if given.
"""

from __future__ import annotations

import argparse
import csv
import sys

import numpy as np

from heightnav.config import load_scenario
from heightnav.core.metrics import summarize
from heightnav.policies import PLANNERS, make, sensor_overrides
from heightnav.policies.episodes import run_episodes
from heightnav.seeds import TEST_SEED_BASE
from heightnav.sim.env import BatchedNavEnv

# row of docs/fidelity.md -> the overrides that restore heightnav's choice before 0.2
SWITCHES = {
    "faithful (all reference rules)": [],
    "1 start/goal anywhere": ["robot.start_goal_box=0"],
    "2 static humans counted among 5-9": ["humans.static_added=false"],
    "4 obstacle centres uniform inside": ["obstacles.placement=inside"],
    "5 old human starts/goals": ["humans.circle_noise=0.5", "humans.mirror_goal=false",
                                 "humans.static_on_circle=false", "humans.start_clearance=0",
                                 "humans.static_start_clearance=0", "humans.new_goal=uniform"],
    "6 no wheel limit": ["robot.wheel_speed_max=0"],
    "7 no wheel noise, start or command delay": ["robot.wheel_noise_std=0",
                                                 "robot.start_delay_steps=0",
                                                 "robot.command_delay_steps=0"],
    "8 success radius = robot radius": ["reward.goal_radius=0"],
    "10 detection also by the centre ray": ["sensors.detection_center_ray=true"],
}
OLD_WORLD = [o for k, v in SWITCHES.items() if k[0].isdigit() for o in v] + [
    "robot.kinematics=unicycle", "reward.reverse_scale=0"]
SWITCHES["all of them (heightnav 9facb52)"] = OLD_WORLD


def _policy(name: str, cfg):
    if name in PLANNERS:
        return make(name, BatchedNavEnv(cfg, 1))
    from heightnav.policies.spec import load_policy

    return load_policy(name)[0]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policies", default="orca_reference,dwa_reference,orca")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--scenario", default="train")
    ap.add_argument("--csv", default=None)
    args = ap.parse_args(argv)
    policies = args.policies.split(",")
    seeds = TEST_SEED_BASE + np.arange(args.episodes)
    rows = []
    for label, overrides in SWITCHES.items():
        row = {"switch": label}
        for name in policies:
            key = name if name in PLANNERS else "height"
            extra = [f"{k}={v}" for k, v in sensor_overrides(key).items()]
            cfg = load_scenario(args.scenario, overrides + extra)
            records = run_episodes(_policy(name, cfg), cfg, seeds, num_envs=50)
            row[name] = summarize(records)["success_rate"]
        rows.append(row)
        print(label, {k: round(v, 3) for k, v in row.items() if k != "switch"},
              file=sys.stderr, flush=True)
    print(f"| switch | {' | '.join(policies)} |")
    print("|---|" + "---|" * len(policies))
    for row in rows:
        print(f"| {row['switch']} | " + " | ".join(f"{row[p]:.3f}" for p in policies) + " |")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, ["switch", *policies])
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
