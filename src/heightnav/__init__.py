"""heightnav: robot navigation in crowded and constrained spaces (HEIGHT), with a fast
batched simulator, Gymnasium adapters, baselines and deployment tools.

Importing the package registers the Gymnasium id ``heightnav/CrowdNav-v0``; the numba
kernels compile (or load from cache) on first use, not at import; the cache folder is
keyed by the package's code (:mod:`heightnav._numba_cache`).
"""

from . import _numba_cache  # noqa: F401  (first: the kernels' cache folder, keyed by code)
from ._version import __version__
from .config import ConfigError, ScenarioConfig, default_config, load_scenario
from .sim.gym import register_envs

__all__ = ["ConfigError", "ScenarioConfig", "default_config", "load_scenario", "__version__"]

register_envs()
