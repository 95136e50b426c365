"""``heightnav report``: Table II (and seed-level statistics) from eval JSONs."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    rp = sub.add_parser("report", help="Table II from eval JSONs (Markdown, CSV, LaTeX, PNG)")
    rp.add_argument("results", nargs="+", help="JSON files written by heightnav eval --json")
    rp.add_argument("--out", default=None, help="folder for table.md/.csv/.tex and rates.png")
    rp.add_argument("--paired-against", default=None, metavar="NAME",
                    help="exact McNemar test of NAME's success against every other "
                         "run on the same episodes; if NAME is <method>-seed<k> and more "
                         "seeds of <method> are given, also <method>'s mean over its "
                         "seeds vs each other method's, with a bootstrap interval")
    rp.add_argument("--seed-level", default=None, metavar="METHOD",
                    help="compare METHOD with every other method at the seed level: "
                         "mean, sd and t interval over each method's seeds (runs named "
                         "<method>-seed<k>), Welch's test per claim, Holm-corrected "
                         "within each --family")
    rp.add_argument("--family", action="append", default=None, metavar="NAME=M1,M2,...",
                    help="with --seed-level: a family of claims 'METHOD > Mi' declared "
                         "in advance, pooled over the settings and Holm-corrected "
                         "together (repeatable; default: one family of every method)")
    rp.add_argument("--matrix", default=None, metavar="COLUMN",
                    help="methods x scenarios of one column (success_rate, collision_rate, "
                         "...) with 95%% intervals, written as COLUMN.md under --out")
    rp.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..eval.report import report

    families = {}
    for item in args.family or []:
        name, sep, members = item.partition("=")
        methods = [m.strip() for m in members.split(",") if m.strip()]
        if not sep or not name.strip() or not methods:
            raise ValueError(f"--family {item!r}: NAME=METHOD,METHOD,...")
        if name.strip() in families:
            raise ValueError(f"--family {name.strip()!r} given twice")
        families[name.strip()] = methods
    if families and not args.seed_level:
        raise ValueError("--family needs --seed-level METHOD (the reference of its claims)")
    print(report(args.results, args.out, args.paired_against, args.matrix,
                 args.seed_level, families or None), end="")
    return 0
