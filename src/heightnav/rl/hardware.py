"""Where the learner runs: device choice, bfloat16 choice, worker and thread counts.

Each choice is made by detection or measurement on the machine at hand, never assumed:
torch's bf16 kernels are ~1.3x faster than fp32 on CPUs with AMX but ~45x slower on
AVX2-only CPUs, and which one a machine is cannot be told from its model name.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch


def resolve_device(spec: str) -> torch.device:
    """``auto`` -> cuda when a GPU is usable, else cpu; ``cuda`` without a GPU is an
    error (never a silent fall-back to a 50x slower run)."""
    spec = spec.strip().lower()
    if spec == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if spec == "cpu":
        return torch.device("cpu")
    if spec == "cuda" or spec.startswith("cuda:"):
        if not torch.cuda.is_available():
            raise RuntimeError(f"device {spec!r}: no usable CUDA GPU here (torch "
                               f"{torch.__version__}, cuda build {torch.version.cuda}); "
                               "use --device cpu or auto")
        dev = torch.device(spec)
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise RuntimeError(f"device {spec!r}: only {torch.cuda.device_count()} GPU(s)")
        return dev
    raise ValueError(f"device {spec!r}: expected one of auto, cpu, cuda, cuda:N")


def cpu_bf16_units() -> bool | None:
    """True when the CPU reports bf16 matrix units (AMX-BF16 or AVX512-BF16), False when
    it reports neither, None when this OS does not say (no /proc/cpuinfo)."""
    info = Path("/proc/cpuinfo")
    if not info.exists():
        return None
    for line in info.read_text(errors="replace").splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            return bool(flags & {"amx_bf16", "avx512_bf16"})
    return None


def usable_cores() -> int:
    """CPU cores this process may run on: the affinity mask (not the machine's count),
    capped by ``HEIGHTNAV_CPUS`` when set (a scheduler's budget, e.g. a Ray trial's
    num_cpus, which does not pin cores)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    budget = os.environ.get("HEIGHTNAV_CPUS", "").strip()
    if budget.isdigit() and int(budget) >= 1:
        cores = min(cores, int(budget))
    return cores


def measure_bf16_gain(step, repeats: int = 3) -> float:
    """fp32 time / bf16 time of ``step(bf16: bool)`` (a training step of the real
    network), best of ``repeats`` after one warm-up of each."""
    times = {}
    for bf16 in (False, True):
        step(bf16)
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            step(bf16)
            best = min(best, time.perf_counter() - t0)
        times[bf16] = best
    return times[False] / times[True]


@contextmanager
def torch_threads(threads: int | None) -> Iterator[None]:
    """Run the block with ``threads`` intra-op torch threads, then restore the setting
    (``None``: leave torch's setting alone)."""
    if threads is None:
        yield
        return
    if int(threads) < 1:
        raise ValueError(f"threads={threads!r}: must be >= 1")
    before = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        yield
    finally:
        torch.set_num_threads(before)
