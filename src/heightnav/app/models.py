"""``heightnav models``: the model store (shipped models) and the planners, a line each."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    m = sub.add_parser("models", help="list the shipped models and the planners")
    m.add_argument("--details", action="store_true",
                   help="each model's manifest entry: weights, SHA-256, card, training "
                        "run, commit, test success per setting")
    m.set_defaults(func=run)


def _success(entry: dict) -> str:
    test = entry.get("test")
    if not test:
        return "no test records"
    first, rate = next(iter(test["success"].items()))
    return f"test success {rate:.3f} on {first}"


def run(args: argparse.Namespace) -> int:
    import heightnav.modelfile as modelfile

    from ..policies import PLANNER_SUMMARIES

    print("shipped models (--policy NAME, heightnav.load(NAME)); any runs without torch:")
    for name, e in modelfile.manifest().items():
        print(f"  {name:<16} {e['network']:<15} trained on {e['trained_on']}, "
              f"{e['env_steps'] / 1e6:.1f} M env steps, seed {e.get('seed', '?')}; "
              f"{_success(e)}")
        if args.details:
            print(f"      weights {modelfile.SHIPPED_DIR / e['weights']} (sha256 "
                  f"{e['sha256'][:16]}...), written in commit {e['weights_commit']}")
            print(f"      card {e.get('card', '-')}, run {e.get('run', '-')} (in the "
                  f"repository; committed in {e.get('run_commit', '-')})")
            if e.get("test"):
                rates = ", ".join(f"{k} {v:.3f}" for k, v in e["test"]["success"].items())
                print(f"      test ({e['test']['episodes']} episodes each, "
                      f"{e['test']['records']}): {rates}")
    print("planners (no training):")
    for name, summary in sorted(PLANNER_SUMMARIES.items()):
        print(f"  {name:<16} {summary}")
    print(f"model cards: models/NAME/README.md in the repository; the store's manifest: "
          f"{modelfile.MANIFEST}")
    return 0
