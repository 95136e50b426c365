"""``heightnav export``: a checkpoint as an ONNX / torch.export graph or a model file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import argtypes


def add_parser(sub: argparse._SubParsersAction) -> None:
    x = sub.add_parser("export", help="a checkpoint as an ONNX / torch.export graph or a "
                       "model file (.npz, no torch needed to run it)")
    x.add_argument("checkpoint", help="a training checkpoint, a run folder (its latest) or "
                   "a shipped model's name")
    x.add_argument("--format", choices=["onnx", "pt2"], default=None,
                   help="export one recurrent step, GRU state as explicit input/output: "
                        "onnx (onnxruntime, the ROS node) or pt2 (torch.export program; "
                        "TorchScript is gone from PyTorch 2.16)")
    x.add_argument("--out", default=None, help="--format: output file (default: next to "
                   "the checkpoint, .onnx or .pt2)")
    x.add_argument("--weights", type=argtypes.out_file(".npz"), default=None,
                   help="write the network as a model file here (config, scenario, "
                        "weights; what ships and what the NumPy runtime runs)")
    x.add_argument("--numpy", default=None, help=argparse.SUPPRESS)  # gone: --weights
    x.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..core.checkpoint import write_model_file

    if args.numpy:
        print("heightnav export: --numpy is gone: a model file (--weights NAME.npz) is what "
              "the NumPy runtime reads (heightnav.load, --runtime numpy, the ROS node)",
              file=sys.stderr)
        return 2
    if args.weights:
        print(write_model_file(args.checkpoint, args.weights))
    if args.format:
        from ..deploy.graph import SUFFIXES, export_graph

        out = args.out or str(Path(args.checkpoint).with_suffix(SUFFIXES[args.format]))
        print(export_graph(args.checkpoint, out, args.format))
    if not (args.weights or args.numpy or args.format):
        print("heightnav export: give --format and/or --weights", file=sys.stderr)
        return 2
    return 0
