"""Data-parallel PPO on the CPU cores: the process group of one training run.

Why processes: torch's per-op threading scales ~1.6x on two cores for this network's
small matrices, and Python threads serialize on the GIL; W single-threaded processes,
each stepping num_envs / W envs and computing the gradient of its share of every
minibatch, keep every core busy (the simulator included) with no policy lag.

Rank 0 is the process the user started: it alone writes files, logs, evaluates and
handles signals. Ranks 1..W-1 are spawned helpers that run the same loop on their own
envs. Collectives (gloo, over a file store in a temp folder; or, when torchrun started
every rank, over its env:// rendezvous, on any number of machines):

* each rollout step: the moments of the discounted return (the reward normalizer is
  the one of all envs);
* each minibatch: the advantage moments (normalization over the whole minibatch), then
  one all-reduce of the flat gradient with the loss statistics appended;
* each update: the finished episodes and the stop flag (gathered to everyone).

Every rank starts from the same weights (same torch seed) and applies the same averaged
gradient with the same Adam: the weights stay bit-identical (checked at every
checkpoint). If a helper dies, the others' next collective fails at once (the peer's
socket closes) and rank 0 stops the rest; no checkpoint is written from a broken group.
"""

from __future__ import annotations

import datetime
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist

# generous: rank 0 evaluates (tens of seconds) while the others wait in a collective
COLLECTIVE_TIMEOUT = datetime.timedelta(minutes=30)


class Group:
    """The collectives a trainer uses; each is a no-op for a single process."""

    def __init__(self, rank: int = 0, world: int = 1) -> None:
        self.rank, self.world = rank, world

    def sum_(self, tensor: torch.Tensor) -> torch.Tensor:
        """In-place sum over the ranks (CPU tensors)."""
        if self.world > 1:
            dist.all_reduce(tensor)
        return tensor

    def gather(self, obj: Any) -> list[Any]:
        """Every rank's ``obj``, in rank order, on every rank."""
        if self.world == 1:
            return [obj]
        out: list[Any] = [None] * self.world
        dist.all_gather_object(out, obj)
        return out

    def close(self) -> None:
        if self.world > 1 and dist.is_initialized():
            dist.destroy_process_group()


def join_group(rank: int, world: int, store: str) -> Group:
    dist.init_process_group("gloo", init_method=f"file://{store}", rank=rank,
                            world_size=world, timeout=COLLECTIVE_TIMEOUT)
    return Group(rank, world)


def launched_rank() -> tuple[int, int] | None:
    """(rank, world size) when this process was started by torchrun (or any launcher
    that sets ``RANK``, ``WORLD_SIZE``, ``MASTER_ADDR`` and ``MASTER_PORT``), else None."""
    import os

    keys = ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT")
    if not all(k in os.environ for k in keys):
        return None
    try:
        rank, world = int(os.environ["RANK"]), int(os.environ["WORLD_SIZE"])
    except ValueError:
        raise ValueError(f"RANK={os.environ['RANK']!r}, WORLD_SIZE="
                         f"{os.environ['WORLD_SIZE']!r}: integers expected") from None
    if not 0 <= rank < world:
        raise ValueError(f"RANK={rank} must lie in [0, WORLD_SIZE={world})")
    return rank, world


def join_launched_group(rank: int, world: int) -> Group:
    """Join the group of a torchrun launch (env:// rendezvous: MASTER_ADDR / MASTER_PORT,
    any number of nodes)."""
    dist.init_process_group("gloo", init_method="env://", rank=rank, world_size=world,
                            timeout=COLLECTIVE_TIMEOUT)
    return Group(rank, world)


def broadcast_start(group: Group, args: dict[str, Any] | None) -> dict[str, Any]:
    """Rank 0's start arguments (config, run folder, precision, state) to every rank of
    a launched group: the other ranks, on other machines too, train what rank 0 resolved
    (its config, its checkpoint when resuming) whatever they were given themselves."""
    box = [args if group.rank == 0 else None]
    dist.broadcast_object_list(box, src=0)
    return box[0]


class Helpers:
    """Ranks 1..W-1 of a run, started by rank 0 (``start``) and reaped (``stop``).

    Each helper is ``python -m heightnav.rl.helper FOLDER RANK WORLD``: a fresh
    interpreter (no fork of a process holding torch's threads, and unlike
    multiprocessing's spawn it never re-runs the caller's main script).
    """

    def __init__(self, world: int, trainer_args: dict[str, Any]) -> None:
        self.world = world
        self.tmp = Path(tempfile.mkdtemp(prefix="heightnav-group-"))
        self.store = str(self.tmp / "store")
        torch.save(trainer_args, self.tmp / "args.pt")
        self.procs: list[subprocess.Popen] = []

    def start(self) -> Group:
        """Start the helpers, wait until each has built its trainer (the step that can
        fail on bad input), then join the group. A helper that dies first is reported
        with its error instead of leaving rank 0 waiting for it."""
        for r in range(1, self.world):
            self.procs.append(subprocess.Popen(
                [sys.executable, "-m", "heightnav.rl.helper", str(self.tmp), str(r),
                 str(self.world)]))
        while True:
            failed = self.failed()
            if failed:
                raise RuntimeError("training worker failed to start: " + "; ".join(failed))
            ready = [(self.tmp / f"worker-{r}.ready").exists() for r in range(1, self.world)]
            if all(ready):
                break
            time.sleep(0.05)
        return join_group(0, self.world, self.store)

    def failed(self, wait_s: float = 0.0) -> list[str]:
        """'worker R exited with CODE: its error' for each helper that died. With
        ``wait_s``, wait up to that long for one to be seen dead: a killed helper's
        sockets close (and rank 0's collective fails) a moment before its exit status
        can be read."""
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and all(p.poll() is None for p in self.procs):
            time.sleep(0.02)
        out = []
        for r, p in enumerate(self.procs, start=1):
            code = p.poll()
            if code not in (None, 0):
                err = self.tmp / f"worker-{r}.err"
                why = err.read_text().strip().splitlines()[-1] if err.exists() else ""
                out.append(f"worker {r} exited with {code}" + (f": {why}" if why else ""))
        return out

    def stop(self, graceful: bool) -> None:
        """Wait for the helpers (they finish with rank 0), or end them at once."""
        for p in self.procs:
            if graceful:
                try:
                    p.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    pass
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        shutil.rmtree(self.tmp, ignore_errors=True)
