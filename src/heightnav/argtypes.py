"""Argument types of the ``heightnav`` command: each checks its value when the command
line is parsed, so a bad flag is refused with argparse's one-line error before any
environment is built or any episode runs."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path

from .seeds import SEED_LIMIT


def integer(low: int | None = None, high: int | None = None,
            what: str = "") -> Callable[[str], int]:
    """An int in [low, high] (either bound optional); ``what`` says what it means."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if low is not None and value < low or high is not None and value > high:
            bounds = (f">= {low}" if high is None else f"<= {high}" if low is None
                      else f"in [{low}, {high}]")
            raise argparse.ArgumentTypeError(f"{value} must be {bounds}"
                                             + (f" ({what})" if what else ""))
        return value

    parse.__name__ = "integer"  # argparse names the type in its messages
    return parse


def number(low: float | None = None, strict: bool = True) -> Callable[[str], float]:
    """A finite float above ``low`` (at or above it when ``strict`` is False)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text} must be finite")
        if low is not None and (value <= low if strict else value < low):
            raise argparse.ArgumentTypeError(f"{value:g} must be {'>' if strict else '>='} "
                                             f"{low:g}")
        return value

    parse.__name__ = "number"
    return parse


seed = integer(0, SEED_LIMIT - 1, "episode seeds are 0 .. 2**63 - 1")
positive = integer(1)


def out_file(*suffixes: str) -> Callable[[str], str]:
    """An output path with one of ``suffixes`` (empty: any), in a folder that exists or
    can be made, not a folder itself, writable (checked with a real file: /proc and
    read-only mounts pass ``os.access`` for root); the one writability check of every
    command's output file."""

    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError("an empty path")
        path = Path(text)
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text!r}: the file must end in "
                                             f"{', '.join(suffixes)}")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
        if path.exists() and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f"{text!r}: not writable")
        parent = path.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir() or not _writable(parent):
            raise argparse.ArgumentTypeError(f"{text!r}: cannot write in {str(parent)!r}")
        return text

    parse.__name__ = "output file"
    return parse


def _writable(folder: Path) -> bool:
    import tempfile

    if not os.access(folder, os.W_OK):
        return False
    try:  # /proc and read-only mounts pass os.access for root: try a real file
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".heightnav-probe-"):
            return True
    except OSError:
        return False


def int_list(low: int = 1) -> Callable[[str], list[int]]:
    """Comma-separated ints, each >= ``low`` (e.g. batch sizes 1,16,64)."""
    each = integer(low)

    def parse(text: str) -> list[int]:
        parts = [p.strip() for p in text.split(",")]
        if not text.strip() or not all(parts):
            raise argparse.ArgumentTypeError(f"{text!r}: comma-separated integers, e.g. 1,64")
        return [each(p) for p in parts]

    parse.__name__ = "integer list"
    return parse
