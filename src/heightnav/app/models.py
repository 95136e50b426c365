"""``heightnav models``: the shipped models and the planners, a line each."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    m = sub.add_parser("models", help="list the shipped models and the planners")
    m.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import heightnav.modelfile as modelfile

    from ..policies import PLANNER_SUMMARIES

    print("shipped models (--policy NAME, heightnav.load(NAME)); any runs without torch:")
    for name in modelfile.shipped_names():
        meta = modelfile.read_header(modelfile.shipped_model(name))
        cfg, counters = meta["config"], meta.get("counters", {})
        mix = " (a training mix)" if cfg.get("mix") else ""
        steps = counters.get("global_step", 0) / 1e6
        print(f"  {name:<16} {cfg['policy']:<15} trained on {meta['scenario'].get('name', '?')}"
              f"{mix}, {steps:.1f} M env steps, seed {cfg.get('seed', '?')}")
    print("planners (no training):")
    for name, summary in sorted(PLANNER_SUMMARIES.items()):
        print(f"  {name:<16} {summary}")
    print("model cards: models/NAME/README.md in the repository")
    return 0
