"""Fixtures the df_driver tests share."""

import pytest

from df_common.go2_model import load_pinocchio_model


@pytest.fixture(scope="module")
def model():
    """The Go2's Pinocchio model (URDF and SRDF of example-robot-data)."""
    return load_pinocchio_model()
