"""Where numba caches heightnav's compiled kernels: a folder keyed by the package's code.

Numba validates a cached function against its *own* source file only. A kernel such as
``sim.env._step_kernel`` compiles the ORCA, dynamics and sensor code of other files into
itself, so after an edit of ``sim/world.py`` alone (or an upgrade that leaves ``env.py``
unchanged) it would silently keep running the old world. Keying the cache folder by a
hash of the modules kernels are compiled from makes any change of them a fresh cache
(editing, say, ``cli.py`` keeps it).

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
FIRST_RUN = not any(CACHE_DIR.iterdir()) if CACHE_DIR.is_dir() else True
"""No kernel of this code is cached yet: the first simulator call compiles (~40 s)."""
_told = False


def notice_first_compile() -> None:
    """Say once, on stderr, why the first run is silent for a while."""
    global _told
    if FIRST_RUN and not _told:
        import sys

        print("heightnav: compiling the simulator's kernels (first run of this version "
              "only, about a minute)...", file=sys.stderr, flush=True)
        _told = True
