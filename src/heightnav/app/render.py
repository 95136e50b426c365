"""``heightnav render``: seeded episodes as video, several policies side by side."""

from __future__ import annotations

import argparse

from .. import argtypes
from ..extras import RUNTIMES
from .common import POLICY_SPEC, RUNTIME_HELP, VIDEO_SUFFIXES, default_policy, policy_and_env


def add_parser(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("render", help="render one seeded episode (.gif, .mp4, .png strip)")
    r.add_argument("--scenario", default="train", help="shipped name or YAML path")
    r.add_argument("--seed", type=argtypes.seed, default=0, help="the episode's seed")
    r.add_argument("--policy", default=None,
                   help=f"{POLICY_SPEC}; several, comma-separated, side by side (default: "
                        "height, the shipped HEIGHT)")
    r.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    r.add_argument("--out", type=argtypes.out_file(*VIDEO_SUFFIXES), default="episode.gif",
                   help=".gif, .mp4 (heightnav[video]) or .png (a strip of frames)")
    r.add_argument("--fps", type=argtypes.positive, default=10, help="frames per second")
    r.add_argument("--max-steps", type=argtypes.positive, default=None,
                   help="stop after this many steps (default: the scenario's time limit)")
    r.add_argument("--set", nargs="*", default=None, metavar="SECTION.FIELD=VALUE",
                   help="scenario overrides, e.g. humans.count_max=12")
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..viz.render import record_episode, save_frames, side_by_side

    videos, records = [], []
    for spec in (args.policy or default_policy()).split(","):
        policy, env, name = policy_and_env(spec, args.scenario, args.set, args.runtime)
        frames, record = record_episode(env, policy, args.seed, args.max_steps, title=name)
        videos.append(frames)
        records.append({"policy": spec, "frames": len(frames), **record})
    frames = videos[0] if len(videos) == 1 else side_by_side(videos)
    out = save_frames(frames, args.out, fps=args.fps)
    for rec in records:
        if "outcome" in rec:
            print(f"{rec['policy']}: {rec['outcome']} after {rec['steps']} steps, path "
                  f"{rec['path_length']:.2f} m")
        else:
            print(f"{rec['policy']}: still running after {rec['frames'] - 1} steps "
                  "(--max-steps)")
    print(f"seed {args.seed}: {len(frames)} frames -> {out}")
    return 0
