"""``heightnav bench``: simulator, network, planner and trainer throughput."""

from __future__ import annotations

import argparse

from .. import argtypes


def add_parser(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("bench", help="benchmarks: simulator, networks, planners, trainer")
    b.add_argument("what", choices=["sim", "policy", "planners", "train"],
                   help="sim: env-steps/s; policy: network latency; planners: cost per "
                        "env-step; train: trainer env-steps/s")
    b.add_argument("--config", default=None,
                   help="train: training YAML or shipped name (default: height)")
    b.add_argument("--updates", type=argtypes.positive, default=8,
                   help="train: timed PPO updates")
    b.add_argument("--names", default=None, help="policy: comma-separated networks (all)")
    b.add_argument("--scenario", default="train", help="the world benchmarked")
    b.add_argument("--batch-sizes", type=argtypes.int_list(1), default="1,16,64,256",
                   help="sim: env batch sizes; policy: forward batch sizes (e.g. 1,64,256)")
    b.add_argument("--steps", type=argtypes.positive, default=60000,
                   help="env-steps to time per batch size (at least 20 batch steps)")
    b.add_argument("--no-reference", action="store_true",
                   help="skip the reference-style (pyrvo + PyBullet) stepping")
    b.add_argument("--reference-steps", type=argtypes.positive, default=300,
                   help="sim: env-steps of the reference-style stepping")
    b.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.what == "planners":
        from ..bench import bench_planners

        bench_planners(args.scenario, args.batch_sizes[0]
                       if args.batch_sizes != [1, 16, 64, 256] else 64,
                       names=args.names.split(",") if args.names else None)
        return 0
    if args.what == "policy":
        from ..bench import bench_policy

        bench_policy(args.scenario, args.batch_sizes,
                     names=args.names.split(",") if args.names else None)
        return 0
    if args.what == "train":
        from ..bench import bench_train

        bench_train(args.config, args.updates)
        return 0
    from ..bench import bench_sim

    sizes = args.batch_sizes
    bench_sim(args.scenario, sizes, args.steps, reference=not args.no_reference,
              reference_steps=args.reference_steps)
    return 0
