"""``heightnav train``: recurrent PPO, new or resumed."""

from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("train", help="train a network with recurrent PPO")
    t.add_argument("--config", default=None,
                   help="training YAML or a shipped config's name (height, reference_ppo)")
    t.add_argument("--policy", default=None, help="registered network (default: the config's)")
    t.add_argument("--scenario", default=None, help="scenario name or YAML (default: config's)")
    t.add_argument("--out", default="runs/height", help="run folder (CSV, TensorBoard, ckpts)")
    t.add_argument("--resume", default=None, metavar="RUN_DIR",
                   help="continue the run in RUN_DIR from its latest checkpoint")
    t.add_argument("--init", default=None, metavar="CHECKPOINT",
                   help="start from these weights (fine-tuning), fresh optimizer and schedule")
    t.add_argument("--set", nargs="*", default=None, metavar="FIELD=VALUE",
                   help="config overrides, e.g. ppo.learning_rate=1e-4 total_steps=1e6")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--device", default=None, choices=["auto", "cpu", "cuda"],
                   help="networks and update on a GPU or the CPU (default: the config's, "
                        "auto)")
    t.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..rl.launch import train

    if args.resume:
        if args.config or args.policy or args.scenario or args.init:
            print("heightnav train: --resume continues the stored config; amend it with "
                  "--set only", file=sys.stderr)
            return 2
        overrides = [*(args.set or []), *([f"device={args.device}"] if args.device else [])]
        result = train(out=args.resume, overrides=overrides, resume=True,
                       progress=not args.no_progress)
    else:
        overrides = [*(args.set or []), *([f"device={args.device}"] if args.device else [])]
        if args.policy:
            overrides.append(f"policy={args.policy}")
        if args.scenario:
            overrides.append(f"scenario={args.scenario}")
        result = train(args.config, out=args.out, overrides=overrides, init=args.init,
                       progress=not args.no_progress)
    print(json.dumps({k: result[k] for k in ("update", "timesteps", "stopped_by_signal",
                                             "success_rate", "fps") if k in result},
                     default=str))
    if result.get("stopped_by_signal"):
        # interrupted (checkpoint written, --resume continues): not a finished run
        return 128 + int(result["stopped_by_signal"])
    return 0
