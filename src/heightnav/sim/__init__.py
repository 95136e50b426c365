"""The batched simulator. ``BatchedNavEnv`` is the engine; ``gym`` holds the adapters."""
