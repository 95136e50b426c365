"""The batched simulator. ``BatchedNavEnv`` is the engine and ``World`` the compiled
scenario it takes; ``heightnav.gym`` holds the Gymnasium adapters."""
