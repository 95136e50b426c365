"""``heightnav demo``: one episode of the shipped HEIGHT (or any policy) as a GIF."""

from __future__ import annotations

import argparse

from .. import argtypes
from ..extras import RUNTIMES
from .common import RUNTIME_HELP, VIDEO_SUFFIXES, default_policy, policy_and_env


def add_parser(sub: argparse._SubParsersAction) -> None:
    d = sub.add_parser("demo", help="run one episode and write a GIF")
    d.add_argument("--scenario", default="train", help="shipped name or YAML path")
    d.add_argument("--seed", type=argtypes.seed, default=0, help="the episode's seed")
    d.add_argument("--out", type=argtypes.out_file(*VIDEO_SUFFIXES),
                   default="heightnav_demo.gif", help="the episode as .gif, .mp4 or .png")
    d.add_argument("--policy", default=None,
                   help="a planner, a shipped model or a checkpoint (default: height, the "
                        "shipped HEIGHT)")
    d.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    d.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..viz.render import record_episode, save_frames

    spec = args.policy or default_policy()
    policy, env, name = policy_and_env(spec, args.scenario, None, args.runtime)
    what = ("the trained HEIGHT policy shipped with heightnav" if spec == "height"
            else f"policy {spec}")
    print(f"heightnav demo: scenario {env.cfg.name!r}, seed {args.seed}, {what}")
    frames, record = record_episode(env, policy, args.seed, title=name)
    out = save_frames(frames, args.out)
    print(f"episode: {record.get('outcome', 'unfinished')} after {record.get('steps', '?')} "
          f"steps, path {record.get('path_length', float('nan')):.2f} m -> {out}")
    return 0
