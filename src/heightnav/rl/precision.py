"""The update's precision (fp32 or bf16 autocast): chosen on the machine at hand, kept on
resume, and recorded per stretch of updates for the model card."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import torch

from . import hardware


def choose_bf16(mode: str, device: torch.device, timed_step: Callable[[bool], None]) -> bool:
    """The ``bf16`` setting (``on`` / ``off`` / ``auto``) resolved on this machine (rank
    0; helpers are told): ``auto`` times ``timed_step`` both ways where the device has
    bf16 units and takes bf16 at a >= 10% gain."""
    if mode != "auto":
        return mode == "on"
    if device.type == "cpu" and not hardware.cpu_bf16_units():
        return False  # no bf16 units: torch's bf16 is many times slower, no need to time
    return hardware.measure_bf16_gain(timed_step) >= 1.10


def resumed_bf16(saved: bool, device: torch.device) -> bool:
    """The precision a resumed ``auto`` run keeps: the saved one (a re-timed choice
    could flip on noise and make a resume differ from an unbroken run), unless the run
    was saved in bf16 and moved to a CPU without bf16 units, where torch's bf16 update is
    ~20x slower (measured: 14 s vs 0.7 s an update on an AVX2 EPYC)."""
    if saved and device.type == "cpu" and hardware.cpu_bf16_units() is False:
        print("resume: this CPU has no bf16 units (AMX / AVX512-BF16); the run "
              "continues in fp32", file=sys.stderr, flush=True)
        return False
    return saved


def history(ckpt: dict[str, Any] | None, first_update: int, bf16: bool) -> list[list[Any]]:
    """Which precision ran which updates, as ``[first update, bf16]`` per change, for
    the model card: a run resumed on another machine can change precision. A run saved
    before this was recorded starts with ``[1, None]`` (not recorded)."""
    runtime = (ckpt or {}).get("runtime", {})
    out = [list(p) for p in runtime.get("precision_history", [])]
    if ckpt is not None and not out:
        out = [[1, None]]
    if out and out[-1][0] == first_update:
        out.pop()  # a resume that ran no update before this one
    if not out or out[-1][1] != bf16:
        out.append([first_update, bool(bf16)])
    return out
