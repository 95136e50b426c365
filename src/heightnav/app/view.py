"""``heightnav view``: recorded episodes in one self-contained HTML page."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import argtypes
from ..extras import RUNTIMES
from .common import POLICY_SPEC, RUNTIME_HELP


def add_parser(sub: argparse._SubParsersAction) -> None:
    v = sub.add_parser("view", help="recorded episodes in one self-contained HTML page "
                       "(scrub steps, rays, attention, side by side)")
    v.add_argument("sources", nargs="*", metavar="RESULTS.json|RUN_DIR",
                   help="an eval results JSON (its episodes replayed by seed) or a "
                        "training run folder (its latest checkpoint)")
    v.add_argument("--policy", default=None,
                   help=f"{POLICY_SPEC}; several, comma-separated")
    v.add_argument("--scenario", default=None, help="with --policy or a run folder "
                   "(default: train, or the run's own scenario)")
    v.add_argument("--seeds", default="0-9", help="with --policy or a run folder: "
                   "e.g. 0-9 or 3,7,12")
    v.add_argument("--outcome", default="all",
                   choices=["all", "success", "failure", "collision", "timeout"],
                   help="keep only these episodes")
    v.add_argument("--limit", type=argtypes.positive, default=50,
                   help="with a results JSON: at most this many episodes per scenario")
    v.add_argument("--set", nargs="*", default=None, metavar="SECTION.FIELD=VALUE",
                   help="scenario overrides (with --policy)")
    v.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    v.add_argument("--title", default="heightnav episodes", help="the page's title")
    v.add_argument("--out", type=argtypes.out_file(".html"), default="episodes.html",
                   help="the page (one self-contained HTML file)")
    v.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..viz import viewer

    episodes = []
    for source in args.sources:
        path = Path(source)
        if path.is_dir():
            ckpt = viewer.run_checkpoint(path)
            own = path / "scenario.yaml"  # the run's resolved training scenario
            scenario = args.scenario or (str(own) if own.exists() else "train")
            print(f"{source}: {ckpt.name} on {Path(scenario).stem}")
            episodes += viewer.record(str(ckpt), scenario, viewer.parse_seeds(args.seeds),
                                      label=f"{path.name}:{ckpt.stem}", progress=True,
                                      runtime=args.runtime)
        elif path.is_file():
            print(f"{source}: replaying its {args.outcome} episodes (at most {args.limit} "
                  "per scenario)")
            episodes += viewer.from_results(path, args.outcome, args.limit, progress=True)
        else:
            print(f"heightnav view: {source}: no such results file or run folder",
                  file=sys.stderr)
            return 2
    if args.policy:
        for spec in args.policy.split(","):
            episodes += viewer.record(spec, args.scenario or "train",
                                      viewer.parse_seeds(args.seeds), args.set, progress=True,
                                      runtime=args.runtime)
    if not args.sources and not args.policy:
        print("heightnav view: give a results JSON, a run folder or --policy",
              file=sys.stderr)
        return 2
    if args.outcome != "all":
        keep = viewer.OUTCOME_FILTERS[args.outcome]
        episodes = [ep for ep in episodes if keep(ep["outcome"])]
    out = viewer.write_page(episodes, args.out, args.title)
    size = out.stat().st_size / 1e6
    print(f"{len(episodes)} episodes -> {out} ({size:.1f} MB); open it in a browser")
    return 0
