"""The core layer: what the simulator, the policies, training and evaluation share, with
no dependency on any of them.

- :mod:`~heightnav.core.protocols`: the ``Policy`` and ``VectorEnv`` interfaces;
- :mod:`~heightnav.core.runner`: seeded episodes of any ``VectorEnv`` driven by any
  ``Policy`` (evaluation, validation during training, recordings);
- :mod:`~heightnav.core.metrics`: the one metrics module;
- :mod:`~heightnav.core.checkpoint`: the checkpoint format (torch; imported on use).
"""
