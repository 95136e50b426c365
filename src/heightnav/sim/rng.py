"""Per-environment random streams for numba kernels.

Why not ``numpy.random.Generator`` inside the step: the hot loops are numba
kernels over B environments, and each environment needs its *own* stream so that an
episode is a pure function of its seed, whatever the batch size or the order of
envs. A stream here is one ``uint64`` (SplitMix64, Steele et al. 2014), stored in
the batched state next to the positions. Python-side code that needs randomness
(e.g. seeding) uses ``numpy.random.Generator``; there is no global RNG state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True, inline="always")
def next_u64(state: np.ndarray, i: int) -> np.uint64:
    """Advance stream ``i`` of ``state`` (uint64 array) and return 64 random bits."""
    s = state[i] + _GOLDEN
    state[i] = s
    z = (s ^ (s >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def uniform(state: np.ndarray, i: int) -> float:
    """Uniform float in [0, 1)."""
    return float(next_u64(state, i) >> _S11) * _INV53


@njit(cache=True, inline="always")
def uniform_range(state: np.ndarray, i: int, low: float, high: float) -> float:
    return low + (high - low) * uniform(state, i)


@njit(cache=True, inline="always")
def randint(state: np.ndarray, i: int, low: int, high_inclusive: int) -> int:
    """Uniform integer in [low, high_inclusive]."""
    n = high_inclusive - low + 1
    return low + min(int(uniform(state, i) * n), n - 1)


@njit(cache=True, inline="always")
def normal(state: np.ndarray, i: int) -> float:
    """Standard normal deviate (Box-Muller, one value per call: no hidden cache)."""
    u1 = 1.0 - uniform(state, i)  # (0, 1]
    u2 = uniform(state, i)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def seed_state(seeds: np.ndarray) -> np.ndarray:
    """Initial stream states for episode seeds (any int64 values).

    The seed is scrambled once so that neighbouring seeds give unrelated streams.
    """
    seeds = np.asarray(seeds, dtype=np.int64).astype(np.uint64)
    state = np.empty(seeds.shape, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = seeds * _MIX2 + _GOLDEN
        z = (z ^ (z >> _S30)) * _MIX1
        z = (z ^ (z >> _S27)) * _MIX2
        state[:] = z ^ (z >> _S31)
    return state
