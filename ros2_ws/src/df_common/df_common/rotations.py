"""Rotations: the one home for quaternions, rotation matrices and Euler angles in the stack.

Quaternions are (x, y, z, w) everywhere in the stack (ROS, Pinocchio); MuJoCo's (w, x, y, z) is
converted only at the simulator boundary with the two helpers below. Euler angles are Z-Y-X:
R = Rz(yaw) Ry(pitch) Rx(roll) (docs/conventions.md).

Two versions side by side, as df_common.swing does: `*_floats` functions on plain floats for one
rotation at every tick of the driver and the MPC (numpy costs several times more on a 3x3), and
numpy functions for arrays and batches (..., 3) of angles. A quaternion is a rotation when it is
finite and its norm is within QUATERNION_NORM_RANGE (`is_rotation_quaternion`); every package
that accepts one uses that rule."""

import math

import numpy as np

# A quaternion whose norm is within (0.5, 1.5) is taken as a rotation (it is normalized before
# use); further from 1 it is a corrupted or uninitialized value, not a rounding error.
QUATERNION_NORM_RANGE = (0.5, 1.5)
_NORM2_LO, _NORM2_HI = QUATERNION_NORM_RANGE[0] ** 2, QUATERNION_NORM_RANGE[1] ** 2


def wrap_angle(a: float) -> float:
    """An angle [rad] brought into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def is_rotation_quaternion(q) -> bool:
    """True when q is four finite numbers with a norm within QUATERNION_NORM_RANGE."""
    try:
        x, y, z, w = (float(v) for v in q)
    except (TypeError, ValueError):
        return False
    n2 = x * x + y * y + z * z + w * w
    return _NORM2_LO < n2 < _NORM2_HI       # False for NaN; inf is above


# --- plain floats, one rotation --------------------------------------------------------------

def unit_quaternion_floats(q):
    """(x, y, z, w) of q divided by its norm, as floats."""
    x, y, z, w = (float(v) for v in q)
    k = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
    return x * k, y * k, z * k, w * k


def unit_quat_to_matrix_floats(q_unit):
    """Rows of the rotation matrix of a unit (x, y, z, w) quaternion (not normalized here)."""
    x, y, z, w = q_unit
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


def quat_to_matrix_floats(q_xyzw):
    """Rows of the rotation matrix of an (x, y, z, w) quaternion of any non-zero norm."""
    return unit_quat_to_matrix_floats(unit_quaternion_floats(q_xyzw))


def matrix_to_rpy_floats(R):
    """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll), from the rows of R."""
    (r00, _, _), (r10, _, _), (r20, r21, r22) = R
    return math.atan2(r21, r22), -math.asin(min(max(r20, -1.0), 1.0)), math.atan2(r10, r00)


def quat_to_yaw_floats(q_xyzw) -> float:
    """Yaw of R = Rz(yaw) Ry(pitch) Rx(roll) from an (x, y, z, w) quaternion of any non-zero norm."""
    x, y, z, w = (float(v) for v in q_xyzw)
    n2 = x * x + y * y + z * z + w * w
    return math.atan2(2.0 * (w * z + x * y) / n2, 1.0 - 2.0 * (y * y + z * z) / n2)


def transpose_times_floats(R, v):
    """R^T v for the rows of R and a 3-vector v: a world vector in the frame R describes."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    vx, vy, vz = v
    return (r00 * vx + r10 * vy + r20 * vz, r01 * vx + r11 * vy + r21 * vz, r02 * vx + r12 * vy + r22 * vz)


# --- numpy -------------------------------------------------------------------------------------


def xyzw_to_wxyz(q):
    q = np.asarray(q, dtype=float)
    return np.array([q[3], q[0], q[1], q[2]])


def wxyz_to_xyzw(q):
    q = np.asarray(q, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def quat_to_matrix(q_xyzw):
    x, y, z, w = np.asarray(q_xyzw, dtype=float) / np.linalg.norm(q_xyzw)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_rpy(R):
    """Z-Y-X Euler angles (roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    R = np.asarray(R, dtype=float)
    pitch = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def rpy_to_matrix(rpy):
    """R = Rz(yaw) Ry(pitch) Rx(roll) for Euler angles (..., 3), shape (..., 3, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    if rpy.shape == (3,) and np.isfinite(rpy).all():
        # one rotation, every tick of the state assembly: the same products in floats
        r, p, y = rpy.tolist()
        cr, cp, cy, sr, sp, sy = math.cos(r), math.cos(p), math.cos(y), math.sin(r), math.sin(p), math.sin(y)
        cysp, sysp = cy * sp, sy * sp
        return np.array(((cy * cp, cysp * sr - sy * cr, cysp * cr + sy * sr),
                         (sy * cp, sysp * sr + cy * cr, sysp * cr - cy * sr),
                         (-sp, cp * sr, cp * cr)))
    c, s = np.cos(rpy), np.sin(rpy)
    cr, cp, cy = c[..., 0], c[..., 1], c[..., 2]
    sr, sp, sy = s[..., 0], s[..., 1], s[..., 2]
    cysp, sysp = cy * sp, sy * sp
    R = np.empty(rpy.shape + (3,))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cysp * sr - sy * cr
    R[..., 0, 2] = cysp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sysp * sr + cy * cr
    R[..., 1, 2] = sysp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def yaw_matrices(yaw):
    """Rz(yaw) for a yaw or an array of yaws (...), shape (..., 3, 3)."""
    yaw = np.asarray(yaw, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(yaw.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1] = c, -s, s, c
    R[..., 2, 2] = 1.0
    return R


def rotate_by_rpy(v, rpy):
    """Columns (x, y, z) of Rz(yaw) Ry(pitch) Rx(roll) v for a constant 3-vector v and (N, 3)
    Euler angles: three plane rotations, fewer numpy calls than building the matrices."""
    c, s = np.cos(rpy), np.sin(rpy)
    cr, cp, cy, sr, sp, sy = c[:, 0], c[:, 1], c[:, 2], s[:, 0], s[:, 1], s[:, 2]
    y1 = cr * v[1] - sr * v[2]
    z1 = sr * v[1] + cr * v[2]
    x2 = cp * v[0] + sp * z1
    z2 = cp * z1 - sp * v[0]
    return cy * x2 - sy * y1, sy * x2 + cy * y1, z2


def quat_to_rpy(q_xyzw):
    """matrix_to_rpy(quat_to_matrix(q)): the same arithmetic on the five entries it reads, in floats
    (math's and numpy's sin, cos, asin and atan2 agree to the bit on the machines measured in
    docs/benchmarks.md; test_rotations checks both ways agree)."""
    q = np.asarray(q_xyzw, dtype=float)
    x, y, z, w = (q / math.sqrt(float(q.dot(q)))).tolist()     # np.linalg.norm's own dot, then sqrt
    r20 = 2 * (x * z - y * w)
    return np.array((math.atan2(2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
                     -math.asin(min(max(r20, -1.0), 1.0)),
                     math.atan2(2 * (x * y + z * w), 1 - 2 * (y * y + z * z))))


def rpy_to_quat(rpy):
    """(x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    half = np.asarray(rpy, dtype=float) / 2.0
    r, p, y = half.tolist()
    if math.isinf(r) or math.isinf(p) or math.isinf(y):        # math.cos(inf) raises: numpy's NaN
        cr, sr, cp, sp, cy, sy = (f(a) for a in half for f in (np.cos, np.sin))
    else:                                   # floats: the same numbers as numpy's, a fifth of the time
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])

