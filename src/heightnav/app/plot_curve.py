"""``heightnav plot-curve``: learning curves of training runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import argtypes


def add_parser(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser("plot-curve", help="plot a training run's learning curve")
    c.add_argument("run", nargs="+", help="run folder or its progress.csv; several: one "
                   "figure of their success and reward curves (e.g. runs/table2/*)")
    c.add_argument("--reference", default=None, help="reference curve CSV to draw alongside")
    c.add_argument("--mean-over-seeds", action="store_true",
                   help="several runs: one line per network and size, the mean of its "
                   "seeds with a band from the lowest to the highest")
    c.add_argument("--out", type=argtypes.out_file(".png", ".pdf", ".svg"), default=None,
                   help="the figure (default: learning_curve.png beside one run's "
                        "progress.csv; for several runs, in the current folder)")
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..eval.plots import plot_learning_curve

    if len(args.run) > 1:  # several runs: one figure of all their curves
        from ..eval.plots import plot_learning_curves

        if args.reference:
            print("heightnav plot-curve: --reference goes with one run", file=sys.stderr)
            return 2
        try:
            out = plot_learning_curves(args.run, args.out or "learning_curve.png",
                                       mean_over_seeds=args.mean_over_seeds)
        except (FileNotFoundError, ValueError) as err:
            print(f"heightnav plot-curve: {err}", file=sys.stderr)
            return 2
        print(out)
        return 0
    if args.mean_over_seeds:
        print("heightnav plot-curve: --mean-over-seeds goes with several runs", file=sys.stderr)
        return 2
    run = args.run[0]
    run_csv = Path(run if run.endswith(".csv") else f"{run}/progress.csv")
    out = plot_learning_curve(run_csv, args.out or run_csv.parent / "learning_curve.png",
                              args.reference)
    print(out)
    return 0
