"""Where numba caches heightnav's compiled kernels: a folder keyed by the package's code.

Numba validates a cached function against its *own* source file only. A kernel such as
``sim.env._step_kernel`` compiles the ORCA, dynamics and sensor code of other files into
itself, so after an edit of ``sim/placement.py`` alone (or an upgrade that leaves ``env.py``
unchanged) it would silently keep running the old world. Keying the cache folder by a
hash of the modules kernels are compiled from makes any change of them a fresh cache
(editing, say, ``cli.py`` keeps it).

The folder is ``$NUMBA_CACHE_DIR/heightnav-<hash>`` when ``NUMBA_CACHE_DIR`` is set, else
``~/.cache/heightnav/numba/<hash>`` (``$XDG_CACHE_HOME`` respected). It must be set before
the first ``@njit(cache=True)`` decorator runs: ``heightnav/__init__.py`` imports this
module first.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from pathlib import Path

import numba


def code_hash() -> str:
    """Hash of the code compiled kernels can contain: every module of ``sim/`` (kernels,
    and the constants they compile in) and every module that imports numba."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        source = path.read_bytes()
        if path.parent.name == "sim" or b"from numba import" in source or \
                b"import numba" in source:
            digest.update(str(path.relative_to(root)).encode())
            digest.update(source)
    return digest.hexdigest()[:16]


def configure() -> Path:
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        folder = Path(user) / f"heightnav-{code_hash()}"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        folder = base / "heightnav" / "numba" / code_hash()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:  # read-only home: numba then compiles without a cache
        return folder
    numba.config.CACHE_DIR = str(folder)
    return folder


CACHE_DIR = configure()
COMPILE_NOTICE_AFTER_S = 2.0
"""A first kernel call still running after this long is compiling: it is announced."""


@contextlib.contextmanager
def compile_notice(what: str) -> Iterator[None]:
    """Around a first call of the simulator's kernels for a kind of world: if it is still
    running after :data:`COMPILE_NOTICE_AFTER_S`, numba is compiling a kernel set this
    machine has not cached (a new version, a map scenario's read-only arrays, another
    observation mode): say so on stderr, once per call, instead of a silent minute."""
    import sys
    import threading

    def say() -> None:
        print(f"heightnav: compiling the simulator's kernels for {what} (once for each "
              "kind of world; cached afterwards; a minute or two)...", file=sys.stderr,
              flush=True)

    timer = threading.Timer(COMPILE_NOTICE_AFTER_S, say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
