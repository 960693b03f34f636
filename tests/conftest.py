import numpy as np
import pytest

from mfi.model import default_model


@pytest.fixture(scope="session")
def model():
    """The reference model of MODEL.md (preset mfi, all terms on, default numerics)."""
    return default_model()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
