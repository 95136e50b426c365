import numpy as np
import pytest


@pytest.fixture(scope="session")
def train_env_factory():
    from heightnav.sim.env import BatchedNavEnv

    def make(num_envs=1, scenario="train", **kw):
        return BatchedNavEnv(scenario, num_envs=num_envs, **kw)

    return make


def random_actions(seed, steps, batch):
    return np.random.default_rng(seed).integers(0, 9, size=(steps, batch))
