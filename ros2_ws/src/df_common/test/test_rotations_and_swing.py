import numpy as np
import pytest

from df_common.rotations import (matrix_to_rpy, quat_to_matrix, quat_to_rpy, rpy_to_matrix, rpy_to_quat,
                                 wxyz_to_xyzw, xyzw_to_wxyz)
from df_common.swing import swing_point


def test_rpy_quaternion_and_matrix_agree():
    rng = np.random.default_rng(0)
    for _ in range(200):
        rpy = rng.uniform([-1, -1.2, -3], [1, 1.2, 3])
        q = rpy_to_quat(rpy)
        np.testing.assert_allclose(quat_to_matrix(q), rpy_to_matrix(rpy), atol=1e-12)
        np.testing.assert_allclose(quat_to_rpy(q), rpy, atol=1e-9)
        np.testing.assert_allclose(matrix_to_rpy(rpy_to_matrix(rpy)), rpy, atol=1e-9)
        np.testing.assert_allclose(wxyz_to_xyzw(xyzw_to_wxyz(q)), q)


def test_swing_starts_and_lands_at_rest_and_reaches_apex():
    p0, p1 = np.array([0.0, 0.05, 0.3]), np.array([0.1, 0.04, 0.3])
    pos, vel = swing_point(p0, p1, 0.07, 1.0, 1.15, 1.0)
    np.testing.assert_allclose(pos, p0), np.testing.assert_allclose(vel, 0)
    pos, vel = swing_point(p0, p1, 0.07, 1.0, 1.15, 1.15)
    np.testing.assert_allclose(pos, p1), np.testing.assert_allclose(vel, 0)
    pos, _ = swing_point(p0, p1, 0.07, 1.0, 1.15, 1.075)
    assert pos[2] == pytest.approx(0.37)
    # velocity is the derivative of position
    t, h = 1.04, 1e-6
    pa, va = swing_point(p0, p1, 0.07, 1.0, 1.15, t)
    pb, _ = swing_point(p0, p1, 0.07, 1.0, 1.15, t + h)
    np.testing.assert_allclose((pb - pa) / h, va, rtol=1e-4, atol=1e-4)
