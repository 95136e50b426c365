"""The PPO update of a training config, eager against ``torch.compile`` of the network's
sequence forward, as one data-parallel worker runs it (its share of the envs, one torch
thread). Each variant in a fresh process, both precisions:

    python benchmarks/compile_update.py [configs/height.yaml] [--envs 128] [--updates 6]

Prints the median update time of each (after one update that fills the buffer and, for
the compiled variant, compiles).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time


def one(config: str, envs: int, updates: int, compiled: bool, bf16: bool) -> float:
    import statistics

    import torch
    import yaml

    from heightnav.rl.config import load_train_config
    from heightnav.rl.trainer import Trainer

    torch.set_num_threads(1)
    with open(config) as f:
        data = yaml.safe_load(f)
    data.update(workers=1, num_envs=envs, bf16="on" if bf16 else "off", torch_threads=1,
                eval_every=0, checkpoint_every=10**6, total_steps=10**9)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(load_train_config(data), tmp, progress=False)
        net = trainer.ppo.net
        if compiled:
            net.forward_sequence = torch.compile(net.forward_sequence, dynamic=False)
        trainer.train(max_updates=1)  # fills the buffer (and compiles)
        times = []
        for _ in range(updates):
            t0 = time.perf_counter()
            trainer.ppo.update()
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("config", nargs="?", default="configs/height.yaml")
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--updates", type=int, default=6)
    p.add_argument("--one", nargs=2, metavar=("eager|compiled", "fp32|bf16"),
                   help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        print(one(args.config, args.envs, args.updates, args.one[0] == "compiled",
                  args.one[1] == "bf16"))
        return
    for precision in ("bf16", "fp32"):
        for variant in ("eager", "compiled"):
            out = subprocess.run([sys.executable, __file__, args.config, "--envs",
                                  str(args.envs), "--updates", str(args.updates), "--one",
                                  variant, precision], capture_output=True, text=True,
                                 check=True).stdout.split()[-1]
            print(f"{precision} {variant:8s} {float(out):.3f} s per update", flush=True)


if __name__ == "__main__":
    main()
