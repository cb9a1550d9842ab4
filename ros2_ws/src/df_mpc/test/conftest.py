import numpy as np
import pytest

from df_mpc.centroidal_model import body_model_from_urdf


@pytest.fixture(scope="session")
def body():
    return body_model_from_urdf()


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)
