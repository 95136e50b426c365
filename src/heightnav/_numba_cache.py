"""Where numba caches heightnav's compiled kernels: a folder keyed by the package's code.

Numba validates a cached function against its *own* source file only. A kernel such as
``sim.env._step_kernel`` compiles the ORCA, dynamics and sensor code of other files into
itself, so after an edit of ``sim/world.py`` alone (or an upgrade that leaves ``env.py``
unchanged) it would silently keep running the old world. Keying the cache folder by a
hash of every module of the package makes any code change a fresh cache.

The folder is ``$NUMBA_CACHE_DIR/heightnav-<hash>`` when ``NUMBA_CACHE_DIR`` is set, else
``~/.cache/heightnav/numba/<hash>`` (``$XDG_CACHE_HOME`` respected). It must be set before
the first ``@njit(cache=True)`` decorator runs: ``heightnav/__init__.py`` imports this
module first.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba


def code_hash() -> str:
    """Hash of the package's Python sources (paths and contents)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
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
