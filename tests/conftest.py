import numpy as np
import pytest

import flapwing_pin as fp

PROTOTYPES = ("daedalus", "larus", "icarus")


@pytest.fixture(scope="session", params=PROTOTYPES)
def model(request):
    return fp.load_prototype(request.param)


@pytest.fixture(scope="session")
def models():
    return {name: fp.load_prototype(name) for name in PROTOTYPES}


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def random_state(model, rng, speed=3.0):
    """A random configuration within the joint limits and a random velocity [rad/s, m/s]."""
    q = model.random_configuration(rng)
    v = rng.uniform(-speed, speed, model.nv)
    return q, v
