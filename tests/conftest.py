"""Test-wide settings.

One torch thread per test process: the suite's networks are small, and torch's thread
pool on a machine whose cores are busy (a training run, a parallel job) spins and waits
for descheduled workers, which once made the tiny PPO test take 24 min instead of 40 s.
Subprocesses started by tests inherit the environment variables.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import torch  # noqa: E402

torch.set_num_threads(1)
