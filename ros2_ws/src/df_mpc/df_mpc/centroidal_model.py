"""Single-rigid-body (centroidal) model of the Go2 used by the MPC, and its exact discretization.

State (13): [roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz, g]: Z-Y-X Euler angles, the CoM
position, the world angular velocity, the CoM velocity, and the gravity magnitude g as a constant
state (so the affine gravity term is part of A). Input (12): the four world-frame foot forces
(FL, FR, RL, RR), acting from the ground on the feet.

Linearized about a yaw and foot lever arms r_i = foot_i - CoM per step:
    d/dt rpy = Rz(yaw)^T w             (exact at roll = pitch = 0)
    d/dt p   = v
    d/dt w   = I_w^-1 sum_i r_i x f_i,  I_w = Rz(yaw) I_com Rz(yaw)^T  (gyroscopic term dropped)
    d/dt v   = sum_i f_i / m - g e_z
    d/dt g   = 0
Zero-order hold over dt is the matrix exponential of Z = [A B; 0 0] dt. Here Z^3 = 0 (A^2 has
only the column of g, whose row of B is zero, and no row of A reads p), so the series stops and
    Ad = I + A dt + A^2 dt^2 / 2,   Bd = B dt + A B dt^2 / 2
is the exponential exactly, not an approximation (test_centroidal_model checks it against expm).
"""

from dataclasses import dataclass

import numpy as np

from df_common.conventions import NUM_LEGS
from df_common.rotations import rotate_by_rpy, yaw_matrices

NX = 13           # model states (with g)
NU = 12           # four 3D foot forces
I_RPY, I_POS, I_OMEGA, I_VEL, I_G = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), 12


@dataclass(frozen=True)
class BodyModel:
    """Mass properties of the robot as one rigid body, from the URDF at the SRDF standing pose."""
    mass: float                 # [kg]
    inertia: np.ndarray         # (3, 3) rotational inertia about the CoM, base axes [kg m^2] (INERTIA_MODELS)
    com_offset: np.ndarray      # (3,) CoM in the base frame [m]
    nominal_feet: np.ndarray    # (4, 3) foot frame origins in the base frame at the standing pose [m]
    gravity: float = 9.81       # [m/s^2]

    @property
    def weight(self) -> float:
        return self.mass * self.gravity


# Which links the body's rotational inertia is taken over (MpcParameters.inertia_model, docs/mpc.md
# "Robot numbers"): every link as if the legs were welded to the trunk, or the trunk and the hips
# only, the links that turn with the trunk when the feet stand on the ground (thighs and calves
# pivot about the planted feet). Mass and CoM are always the whole robot's.
INERTIA_MODELS = ("trunk_and_hips", "whole_robot")
_TURNING_WITH_THE_TRUNK = ("root_joint", "FL_hip_joint", "FR_hip_joint", "RL_hip_joint", "RR_hip_joint")


def body_model_from_urdf(pinocchio_model=None, gravity: float = 9.81, inertia: str = "whole_robot") -> BodyModel:
    """The Go2 at the SRDF 'standing' joint angles: total mass, CoM offset and a rotational inertia
    about the CoM in the base frame: inertia "whole_robot", the composite of every link
    (pinocchio.ccrba); "trunk_and_hips", the trunk's and the hips' links alone, each moved to the
    whole robot's CoM (parallel axes)."""
    import pinocchio as pin

    from df_common.go2_kinematics import Go2Kinematics
    from df_common.go2_model import load_pinocchio_model, standing_configuration

    if inertia not in INERTIA_MODELS:
        raise ValueError(f"inertia must be one of {INERTIA_MODELS}, got {inertia!r}")
    model = pinocchio_model if pinocchio_model is not None else load_pinocchio_model()
    data = model.createData()
    q = standing_configuration(model)
    q[:3] = 0.0
    q[3:7] = (0.0, 0.0, 0.0, 1.0)       # base at the origin, identity orientation: world = base axes
    com = pin.centerOfMass(model, data, q)
    pin.ccrba(model, data, q, np.zeros(model.nv))
    rotational = np.array(data.Ig.inertia, dtype=float)        # about the CoM (Ig.lever is zero)
    if inertia == "trunk_and_hips":
        pin.forwardKinematics(model, data, q)
        rotational = np.zeros((3, 3))
        for name in _TURNING_WITH_THE_TRUNK:
            j = model.getJointId(name)
            link, placement = model.inertias[j], data.oMi[j]
            r = placement.rotation @ link.lever + placement.translation - com
            rotational += (placement.rotation @ link.inertia @ placement.rotation.T
                           + link.mass * (np.dot(r, r) * np.eye(3) - np.outer(r, r)))
    feet = Go2Kinematics(model).foot_positions(q[:3], q[3:7], q[7:])
    return BodyModel(mass=float(data.Ig.mass), inertia=0.5 * (rotational + rotational.T),
                     com_offset=np.array(com, dtype=float), nominal_feet=feet, gravity=gravity)


def skew(v):
    """Cross-product matrices of (..., 3) vectors: skew(a) @ b = a x b."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def continuous_dynamics(body: BodyModel, yaw, lever_arms):
    """Continuous A (N, 13, 13) and B (N, 13, 12) for yaws (N,) and lever arms (N, 4, 3)."""
    yaw = np.atleast_1d(np.asarray(yaw, dtype=float))
    lever_arms = np.asarray(lever_arms, dtype=float).reshape(yaw.shape[0], NUM_LEGS, 3)
    n = yaw.shape[0]
    Rz = yaw_matrices(yaw)
    inertia_inv_world = Rz @ np.linalg.inv(body.inertia) @ np.swapaxes(Rz, 1, 2)
    A = np.zeros((n, NX, NX))
    A[:, I_RPY, I_OMEGA] = np.swapaxes(Rz, 1, 2)
    A[:, I_POS, I_VEL] = np.eye(3)
    A[:, 11, I_G] = -1.0
    B = np.zeros((n, NX, NU))
    torque = inertia_inv_world[:, None] @ skew(lever_arms)            # (N, 4, 3, 3)
    B[:, I_OMEGA, :] = np.swapaxes(torque, 1, 2).reshape(n, 3, NU)
    B[:, I_VEL, :] = np.tile(np.eye(3) / body.mass, (1, NUM_LEGS))
    return A, B


class CentroidalModel:
    """The discretized model at step dt, split into what is constant and what changes per step.

    Ad = Ad_const + [rows rpy, columns w: Rz(yaw)^T dt]
    Bd = Bd_const + [rows rpy: Rz^T M dt^2 / 2; rows w: M dt],  M = I_w^-1 [r_i]x per foot
    where Ad_const, Bd_const hold the position, velocity and gravity terms."""

    def __init__(self, body: BodyModel, dt: float):
        self.body = body
        self.dt = float(dt)
        self.inertia_inv = np.linalg.inv(body.inertia)
        A, B = continuous_dynamics(body, [0.0], np.zeros((1, NUM_LEGS, 3)))
        A[0, I_RPY, I_OMEGA] = 0.0               # the yaw-dependent block is added per step
        A_dt = A[0] * dt
        self.Ad_const = np.eye(NX) + A_dt + (A_dt @ A_dt) * 0.5
        self.Bd_const = B[0] * dt + (A_dt @ B[0]) * (0.5 * dt)
        # I^-1 [r]x = sum_j r_j I^-1 [e_j]x: row j of a (3, 9) matrix, so K = r @ _inertia_skew.
        self._inertia_skew = np.stack([(self.inertia_inv @ skew(e)).reshape(9) for e in np.eye(3)])

    def blocks(self, yaw, lever_arms):
        """Per-step parts of Ad and Bd for yaws (N,) and lever arms (N, 4, 3):
            rot (N, 3, 3)            = Rz^T dt, Ad's rpy <- w block
            b_rpy (N, 4, 3, 3)       b_rpy[k, i, a, c]   = Bd[k, rpy a, force 3i + c] = (Rz^T M_i)[a, c] dt^2 / 2
            b_omega_t (N, 4, 3, 3)   b_omega_t[k, i, c, a] = Bd[k, w a, force 3i + c] = M_i[a, c] dt (transposed)
        With r_b = Rz^T r (the lever arm in the yaw frame) and K = I^-1 [r_b]x, M = Rz K Rz^T, so
        Rz^T M = K Rz^T and M^T = (K Rz^T)^T Rz^T. K is linear in r_b (one product with a
        constant matrix); every product is a batch of 3-column matrices, which numpy does fast."""
        yaw = np.asarray(yaw, dtype=float)
        n = yaw.shape[0]
        Rz = yaw_matrices(yaw)
        RzT = np.ascontiguousarray(Rz.transpose(0, 2, 1))
        r_b = np.asarray(lever_arms, dtype=float) @ Rz                   # rows r_i^T Rz = (Rz^T r_i)^T
        K = (r_b.reshape(-1, 3) @ self._inertia_skew).reshape(n, 3 * NUM_LEGS, 3)
        KRt = K @ RzT                                                     # rows (i, a): K_i Rz^T
        b_rpy = (KRt * (0.5 * self.dt * self.dt)).reshape(n, NUM_LEGS, 3, 3)
        KRt_t = KRt.reshape(n, NUM_LEGS, 3, 3).transpose(0, 1, 3, 2).reshape(n, 3 * NUM_LEGS, 3)
        b_omega_t = (KRt_t @ RzT).reshape(n, NUM_LEGS, 3, 3)
        b_omega_t *= self.dt
        return RzT * self.dt, b_rpy, b_omega_t

    def discrete(self, yaw, lever_arms):
        """Zero-order-hold Ad (N, 13, 13), Bd (N, 13, 12) for yaws (N,) and lever arms (N, 4, 3)."""
        rot, b_rpy, b_omega_t = self.blocks(np.atleast_1d(yaw), lever_arms)
        n = rot.shape[0]
        Ad = np.repeat(self.Ad_const[None], n, axis=0)
        Ad[:, I_RPY, I_OMEGA] += rot
        Bd = np.repeat(self.Bd_const[None], n, axis=0)
        Bd[:, I_RPY] += b_rpy.transpose(0, 2, 1, 3).reshape(n, 3, NU)
        Bd[:, I_OMEGA] += b_omega_t.transpose(0, 3, 1, 2).reshape(n, 3, NU)
        return Ad, Bd


def discrete_dynamics(body: BodyModel, yaw, lever_arms, dt: float):
    """Ad (N, 13, 13), Bd (N, 13, 12) by the series I + Z + Z^2 / 2 of the continuous model, which
    is the exact exponential since Z^3 = 0 (CentroidalModel.discrete gives the same, faster)."""
    A, B = continuous_dynamics(body, yaw, lever_arms)
    A_dt = A * dt
    Ad = np.eye(NX) + A_dt + (A_dt @ A_dt) * 0.5
    Bd = B * dt + (A_dt @ B) * (0.5 * dt)
    return Ad, Bd


def cross_rows(a, b):
    """Row-wise cross products of (N, 3) arrays (np.cross is slow for small arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def base_to_com(body: BodyModel, rotation, position, angular_velocity, linear_velocity):
    """CoM position and velocity from the base origin's, for rotations (N, 3, 3) and (N, 3) rows."""
    offset = rotation @ body.com_offset
    return position + offset, linear_velocity + cross_rows(angular_velocity, offset)


def com_to_base(body: BodyModel, rotation, com_position, angular_velocity, com_velocity):
    """Inverse of base_to_com."""
    offset = rotation @ body.com_offset
    return com_position - offset, com_velocity - cross_rows(angular_velocity, offset)


def shift_to_point(states, rpy_cols, offset, sign):
    """states (N, 12) in BODY_STATE_FIELDS layout, moved in place to the point at `offset` (body
    frame) from the one they describe (sign +1) or back (sign -1): p += s R o, v += s w x R o."""
    ox, oy, oz = rotate_by_rpy(offset, rpy_cols)
    if sign < 0:
        ox, oy, oz = -ox, -oy, -oz
    wx, wy, wz = states[:, 6], states[:, 7], states[:, 8]
    states[:, 3] += ox
    states[:, 4] += oy
    states[:, 5] += oz
    states[:, 9] += wy * oz - wz * oy
    states[:, 10] += wz * ox - wx * oz
    states[:, 11] += wx * oy - wy * ox
    return states

