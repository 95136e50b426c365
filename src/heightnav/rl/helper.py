"""A helper rank of a data-parallel run: ``python -m heightnav.rl.helper FOLDER RANK
WORLD``, started by rank 0's :class:`~heightnav.rl.workers.Helpers`. It builds the
trainer from the arguments rank 0 left in FOLDER, joins the group and trains in lock
step. (Its own module, above the trainer, so that the process group does not import the
trainer that uses it.)
"""

from __future__ import annotations

import signal
import sys
import traceback
from pathlib import Path

import torch

from .config import load_train_config
from .trainer import Trainer
from .workers import join_group


def _die_with_parent() -> None:
    """Linux: SIGTERM this helper when rank 0 dies, however it dies (even SIGKILL)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # elsewhere a broken collective ends the helper


def helper_trainer(args: dict, rank: int, world: int) -> Trainer:
    """The trainer of rank ``rank`` from rank 0's start arguments (config, run folder,
    precision, state): a spawned helper's and a torchrun rank's alike."""
    cfg = load_train_config(args["cfg"])
    trainer = Trainer(cfg, args["out"], progress=False, rank=rank, world=world,
                      bf16=args["bf16"])
    trainer._restore(args["state"])
    return trainer


def launched_helper_main(rank: int, world: int, group) -> dict:
    """Rank ``rank`` > 0 of a torchrun launch: rank 0's start arguments by broadcast,
    then the same loop in lock step. Ctrl-C and SIGTERM are rank 0's to act on."""
    from .workers import broadcast_start

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        args = broadcast_start(group, None)
        if "error" in args:
            raise RuntimeError(f"rank 0 could not start the run: {args['error']}")
        trainer = helper_trainer(args, rank, world)
        trainer.group = group
        return trainer.train(max_updates=args["max_updates"])
    finally:
        group.close()


def _helper_main(folder: Path, rank: int, world: int) -> None:
    # Ctrl-C reaches the whole process group: rank 0 decides when to stop, and tells
    # the helpers at the end of the update
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    store = str(folder / "store")
    try:
        args = torch.load(folder / "args.pt", weights_only=True)
        trainer = helper_trainer(args, rank, world)
        (folder / f"worker-{rank}.ready").touch()
        trainer.group = join_group(rank, world, store)
        try:
            trainer.train(max_updates=args["max_updates"])
        finally:
            trainer.group.close()
    except BaseException:
        # rank 0 reports the last line; the whole traceback goes to stderr
        (folder / f"worker-{rank}.err").write_text(traceback.format_exc())
        traceback.print_exc()
        sys.exit(1)


if __name__ == "__main__":
    _helper_main(Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))
