"""A shipped model and a planner in a Gymnasium loop, through the same call.

    python examples/gymnasium_loop.py                   # HEIGHT vs DWA, 3 episodes each
    python examples/gymnasium_loop.py --policy homogat --scenario more_crowded

Runs without torch (the NumPy runtime); with torch installed, ``--runtime torch`` runs
the torch network instead (the same actions).
"""

from __future__ import annotations

import argparse

import heightnav


def run(policy: heightnav.LoadedPolicy, scenario: str, seeds: list[int]) -> None:
    env = policy.make_env(scenario)  # the sensors this policy reads, bound to it
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        state, start, total = None, True, 0.0
        while True:
            action, state = policy.predict(obs, state, episode_start=start)
            obs, reward, terminated, truncated, info = env.step(action)
            start, total = False, total + reward
            if terminated or truncated:
                break
        ep = info["episode"]
        print(f"{policy.label:>12} seed {seed}: {ep['outcome']:<16} {ep['steps']:>4} steps, "
              f"return {total:7.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", default="height", help="a shipped model or a model file")
    ap.add_argument("--planner", default="dwa", help="a planner to run beside it")
    ap.add_argument("--scenario", default="train")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--runtime", default="auto", choices=["auto", "numpy", "torch"])
    args = ap.parse_args()
    seeds = list(range(args.episodes))
    run(heightnav.load(args.policy, runtime=args.runtime), args.scenario, seeds)
    run(heightnav.load(args.planner), args.scenario, seeds)


if __name__ == "__main__":
    main()
