import numpy as np
import pytest

from mfi.model import default_model


@pytest.fixture(scope="session")
def model():
    """The reference model of docs/spec.md (preset mfi, all terms on, default numerics)."""
    return default_model()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session", autouse=True)
def _private_cache_dir(tmp_path_factory):
    """Keep the identified-model cache of the test run out of the user's home."""
    import os

    old = os.environ.get("MFI_CACHE_DIR")
    os.environ["MFI_CACHE_DIR"] = str(tmp_path_factory.mktemp("mfi-cache"))
    yield
    if old is None:
        os.environ.pop("MFI_CACHE_DIR", None)
    else:
        os.environ["MFI_CACHE_DIR"] = old


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels(model):
    """Compile (or load) the flight kernels before any test: a cold numba cache makes the CLI
    print its one-time compile notice, which the one-line-error tests would count as a line."""
    from mfi.body import hover_state
    from mfi.sim import simulate

    simulate(model, hover_state(), schedule=np.array([[0.0, 0.0, 0.0, 130.0]]))
