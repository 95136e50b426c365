"""``heightnav eval``: a policy on held-out test seeds, per scenario."""

from __future__ import annotations

import argparse
import sys

from .. import argtypes
from ..extras import RUNTIMES
from .common import POLICY_SPEC, RUNTIME_HELP


def add_parser(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("eval", help="evaluate a policy or checkpoint on held-out test seeds")
    e.add_argument("--policy", default=None, help=POLICY_SPEC)
    e.add_argument("--checkpoints", default=None, metavar="RUN_DIR",
                   help="pick the best of the run's last checkpoints (validation seeds)")
    e.add_argument("--last", type=argtypes.positive, default=5,
                   help="with --checkpoints: how many")
    e.add_argument("--select", default="success", choices=["success", "return"],
                   help="with --checkpoints: what picks the best one")
    e.add_argument("--select-episodes", type=argtypes.positive, default=200,
                   help="with --checkpoints: validation episodes per checkpoint")
    e.add_argument("--save-failures", default=None, metavar="DIR",
                   help="render failed episodes into DIR: a GIF each and one viewer page "
                        "(failures.html)")
    e.add_argument("--max-failures", type=argtypes.positive, default=20, help="per scenario")
    e.add_argument("--scenario", default="train",
                   help="scenario name or YAML path, several comma-separated, 'all' (Table "
                        "II's five) or 'generalization' (other crowds, recorded people)")
    e.add_argument("--episodes", type=argtypes.positive, default=500,
                   help="test episodes per scenario")
    e.add_argument("--seed-offset", type=argtypes.integer(0), default=0,
                   help="test seeds are TEST_SEED_BASE + offset + k (never used in training)")
    e.add_argument("--split", default="test", choices=["test", "validation"],
                   help="which seeds: test (reported numbers) or validation (the seeds "
                        "training validates on: choose recipes and checkpoints there)")
    e.add_argument("--num-envs", type=argtypes.positive, default=50,
                   help="episodes run in parallel")
    e.add_argument("--threads", type=argtypes.positive, default=None,
                   help="torch threads (default heightnav.eval.evaluate.EVAL_THREADS = 1: "
                        "with a training beside it, 2 threads ran 40x slower on 2 cores)")
    e.add_argument("--json", type=argtypes.out_file(".json"), default=None,
                   help="write metrics + per-episode records")
    e.add_argument("--name", default=None,
                   help="the results' name in reports (default: the JSON file's name)")
    e.add_argument("--csv", type=argtypes.out_file(".csv"), default=None,
                   help="write per-episode records")
    e.add_argument("--no-progress", action="store_true", help="no progress bars")
    e.add_argument("--allow-fallbacks", action="store_true",
                   help="evaluate a scenario even when over 1%% of its test episodes "
                        "cannot be generated as written (start/goal or crowd placement "
                        "fell back); the summary counts them")
    e.add_argument("--device", default="cpu", choices=["auto", "cpu", "cuda"],
                   help="where a network runs (the simulator is on the CPU)")
    e.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    e.add_argument("--set", nargs="*", default=None, metavar="SECTION.FIELD=VALUE",
                   help="scenario overrides for every scenario, e.g. "
                        "drift.moved_fraction=0.3 (recorded in --json)")
    e.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..eval.evaluate import (
        EVAL_THREADS,
        evaluate,
        format_summary,
        select_checkpoint,
        write_results,
    )
    from ..viz.failures import save_failures

    threads = EVAL_THREADS if args.threads is None else args.threads
    policy = args.policy
    if args.checkpoints:
        best, scores = select_checkpoint(args.checkpoints, args.last, args.select,
                                         args.select_episodes, num_envs=args.num_envs,
                                         threads=threads)
        print(f"selected {best} (best {args.select} of the last {len(scores)} checkpoints "
              "on validation seeds)")
        policy = str(best)
    elif policy is None:
        print("heightnav eval: give --policy or --checkpoints", file=sys.stderr)
        return 2
    def partial(results):  # after each scenario: nothing is lost to a later failure
        write_results({**results, "partial": True}, args.json, None)

    results = evaluate(policy, args.scenario, args.episodes, args.seed_offset,
                       num_envs=args.num_envs, progress=not args.no_progress,
                       on_scenario=partial if args.json else None, device=args.device,
                       threads=threads, allow_fallbacks=args.allow_fallbacks,
                       runtime=args.runtime, overrides=args.set, split=args.split)
    if args.checkpoints:
        results["selection"] = scores
    if args.name:
        results["name"] = args.name
    results["partial"] = bool(results.get("interrupted"))
    write_results(results, args.json, args.csv)
    print(format_summary(results))
    if args.save_failures:
        paths = save_failures(results, args.save_failures, args.max_failures)
        gifs = [p for p in paths if p.suffix == ".gif"]
        print(f"{len(gifs)} failed episodes rendered to {args.save_failures}"
              + (f" (GIFs, and all in {args.save_failures}/failures.html)" if gifs else ""))
    return 0
