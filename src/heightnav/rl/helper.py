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
from .ppo import Trainer
from .workers import join_group


def _die_with_parent() -> None:
    """Linux: SIGTERM this helper when rank 0 dies, however it dies (even SIGKILL)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # elsewhere a broken collective ends the helper


def _helper_main(folder: Path, rank: int, world: int) -> None:
    # Ctrl-C reaches the whole process group: rank 0 decides when to stop, and tells
    # the helpers at the end of the update
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    store = str(folder / "store")
    try:
        args = torch.load(folder / "args.pt", weights_only=True)
        cfg = load_train_config(args["cfg"])
        trainer = Trainer(cfg, args["out"], progress=False, rank=rank, world=world,
                          bf16=args["bf16"])
        trainer._restore(args["state"])
        max_updates = args["max_updates"]
        (folder / f"worker-{rank}.ready").touch()
        trainer.group = join_group(rank, world, store)
        try:
            trainer.train(max_updates=max_updates)
        finally:
            trainer.group.close()
    except BaseException:
        # rank 0 reports the last line; the whole traceback goes to stderr
        (folder / f"worker-{rank}.err").write_text(traceback.format_exc())
        traceback.print_exc()
        sys.exit(1)


if __name__ == "__main__":
    _helper_main(Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))
