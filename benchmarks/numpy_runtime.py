"""The NumPy runtime against the torch networks: one forward step per shipped network at
batch 1 (a robot) and 50 (``heightnav eval``), measured side by side on one thread (torch's
and BLAS's, as ``heightnav eval`` runs them: ``eval.evaluate.eval_threads``;
``--blas-threads 0`` leaves BLAS on its own thread count).

    python benchmarks/numpy_runtime.py [--repeats 200] [--blas-threads 0]

Prints milliseconds per step (median of the repeats) and the ratio torch / NumPy.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from functools import partial

import numpy as np
import torch

from heightnav.modelfile import shipped_names
from heightnav.policies.astar import PlannerObservations
from heightnav.policies.base import obs_to_tensors
from heightnav.policies.numpy_nets import load_numpy_network
from heightnav.policies.spec import resolve


def median_ms(step, repeats: int) -> float:
    step()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--names", default="height,homogat,dsrnn,astar_cnn,drl_vo")
    ap.add_argument("--blas-threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with contextlib.ExitStack() as stack:
        if args.blas_threads > 0:
            from threadpoolctl import threadpool_limits

            stack.enter_context(threadpool_limits(args.blas_threads, user_api="blas"))
        table(args)


def table(args: argparse.Namespace) -> None:
    print(f"{'model':<12} {'batch':>5} {'torch ms':>9} {'numpy ms':>9} {'torch/numpy':>11}")
    for name in args.names.split(","):
        assert name in shipped_names(), name
        for batch in (1, 50):
            r = resolve(name, "train", num_envs=batch, runtime="torch")
            net, (runtime, _) = r.policy, load_numpy_network(name)
            for model in (net, runtime):
                if hasattr(model, "fit_scenario"):
                    model.fit_scenario(r.scenario)
            env = PlannerObservations.for_policy(r.env, net)
            obs, _ = env.reset(seeds=np.arange(batch))
            start = np.zeros(batch, bool)
            h_t, h_n = net.initial_state(batch), runtime.initial_state(batch)
            tensors = obs_to_tensors(obs, net.obs_keys)

            starts = torch.from_numpy(start)
            with torch.no_grad():
                t = median_ms(partial(net, tensors, h_t, starts), args.repeats)
            n = median_ms(partial(runtime.step, obs, h_n, start), args.repeats)
            print(f"{name:<12} {batch:>5} {t:>9.2f} {n:>9.2f} {t / n:>11.2f}")


if __name__ == "__main__":
    main()
