"""Compilation settings shared by the simulator's kernels.

``leaf`` compiles a helper that allocates nothing (it only reads and writes arrays it is
given) with numba's reference counting off. Numba otherwise increments and decrements
an atomic reference count for every array argument and array view at every call; in
helpers called per agent, per edge or per env this costs more than their arithmetic
(measured: ORCA 9.7 -> 8.3 us per env-step). A helper that allocated would fail to
compile, so the setting cannot silently leak memory.
"""

from __future__ import annotations

from numba import njit


def _probe() -> dict:
    # ``_nrt`` is a long-standing numba option without a public name: fall back to plain
    # compilation if a numba version rejects it
    try:
        @njit(_nrt=False)
        def _f(x):
            return x[0]

        import numpy as np

        _f(np.zeros(1))
        return {"_nrt": False}
    except Exception:  # pragma: no cover - depends on the numba version
        return {}


LEAF_OPTIONS = _probe()


def leaf(*args, **kwargs):
    """``@leaf`` / ``@leaf(inline=...)``: ``njit(cache=True)`` without reference counting."""
    options = {"cache": True, **LEAF_OPTIONS, **kwargs}
    if args and callable(args[0]):
        return njit(**options)(args[0])
    return njit(**options)
