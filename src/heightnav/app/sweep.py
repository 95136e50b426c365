"""``heightnav sweep``: a grid of training runs, evaluated and reported."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import argtypes


def add_parser(sub: argparse._SubParsersAction) -> None:
    sw = sub.add_parser("sweep", help="a grid of training runs: resumable, evaluated, "
                        "reported")
    sw.add_argument("target", help="sweep spec YAML (with --out), or a sweep folder")
    sw.add_argument("--out", default=None, help="folder of the sweep (one run folder per trial)")
    sw.add_argument("--status", action="store_true", help="print the trials' table and exit")
    sw.add_argument("--backend", default="local", choices=["local", "ray"],
                    help="local: subprocesses on this machine; ray: a Ray cluster")
    sw.add_argument("--address", default=None, help="ray: address of a running cluster")
    sw.add_argument("--max-parallel", type=argtypes.positive, default=1,
                    help="trials at once")
    sw.add_argument("--cpus-per-run", type=argtypes.positive, default=None,
                    help="cores pinned to each trial (default: the cores / max-parallel)")
    sw.add_argument("--ship", default=None, metavar="TRIAL",
                    help="write a finished trial as a shipped model (with --as NAME): "
                         "weights-only checkpoint, model card, curves")
    sw.add_argument("--as", dest="ship_as", default=None, metavar="NAME",
                    help="--ship: the model's name (--policy NAME)")
    sw.add_argument("--models", default="models", help="--ship: folder of model folders")
    sw.add_argument("--weights", default=None,
                    help="--ship: where the weights go (default MODELS/NAME/NAME.npz; the "
                         "package's src/heightnav/models/NAME.pt makes --policy NAME work)")
    sw.add_argument("--force", action="store_true",
                    help="--ship: replace an existing model card and weights")
    sw.add_argument("--only", default=None, metavar="PATTERNS",
                    help="comma-separated glob patterns of trial names: run just those, "
                         "in the grid's order (e.g. 'height-seed*,homogat-seed*'); the "
                         "test evaluation runs when they have all finished")
    sw.add_argument("--pack", default=None, metavar="DEST",
                    help="copy the sweep to DEST with only what going on needs (latest "
                         "checkpoints, weights only when finished; curves; test records "
                         "gzipped), to commit or move it; `heightnav sweep DEST` goes on")
    sw.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..sweep import run_sweep, status

    target = Path(args.target)
    if args.ship or args.ship_as:
        from ..ship import ShipError
        from ..sweep import SweepError, ship_trial

        if not (args.ship and args.ship_as):
            print("heightnav sweep: --ship TRIAL and --as NAME go together", file=sys.stderr)
            return 2
        try:
            dest = ship_trial(target, args.ship, args.ship_as, args.models, args.weights,
                              overwrite=args.force)
        except (ShipError, SweepError) as err:
            print(f"heightnav sweep --ship: {err}", file=sys.stderr)
            return 2
        print(dest)
        return 0
    if args.status:
        print(status(target), end="")
        return 0
    if args.pack:
        from ..sweep import SweepError, pack_sweep

        try:
            for line in pack_sweep(target, args.pack):
                print(f"  {line}")
        except SweepError as err:
            print(f"heightnav sweep --pack: {err}", file=sys.stderr)
            return 2
        return 0
    only = [p for p in (args.only or "").split(",") if p.strip()] or None
    if target.is_dir():  # heightnav sweep OUT: continue the sweep stored there
        return run_sweep(None, target, args.max_parallel, args.cpus_per_run, args.backend,
                         args.address, only)
    if args.out is None:
        print("heightnav sweep: give --out DIR for a new sweep", file=sys.stderr)
        return 2
    return run_sweep(target, args.out, args.max_parallel, args.cpus_per_run, args.backend,
                     args.address, only)
