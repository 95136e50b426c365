"""heightnav: robot navigation in crowded and constrained spaces (HEIGHT), with a fast
batched simulator, Gymnasium adapters, baselines and deployment tools.

Importing the package registers the Gymnasium id ``heightnav/CrowdNav-v0``; the numba
kernels compile (or load from cache) on first use, not at import; the cache folder is
keyed by the package's code (:mod:`heightnav._numba_cache`). ``heightnav.load(name)``
and ``heightnav.make_env`` are the Python API (:mod:`heightnav.api`); neither needs torch.
"""

from . import _numba_cache  # noqa: F401  (first: the kernels' cache folder, keyed by code)
from ._version import __version__
from .api import LoadedPolicy, load, make_env
from .config import ConfigError, ScenarioConfig, default_config, load_scenario
from .gym import register_envs

__all__ = ["ConfigError", "LoadedPolicy", "ScenarioConfig", "default_config", "load",
           "load_scenario", "make_env", "__version__"]

register_envs()
