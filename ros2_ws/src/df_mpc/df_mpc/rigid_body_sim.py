"""A rigid-body simulator of the MPC's body (BodyModel) for tests and the benchmark: the full
nonlinear single-body dynamics (rotation matrix, gyroscopic term, lever arms that follow the body),
point forces at world-fixed feet, gravity, and pushes. No legs, no ground: the caller decides
which feet push."""

from dataclasses import dataclass

import numpy as np

from df_common.conventions import NUM_JOINTS, NUM_LEGS
from df_common.rotations import matrix_to_rpy, rpy_to_matrix, rpy_to_quat
from df_common.types import RobotState
from df_mpc.centroidal_model import BodyModel


def _rotation_exp(phi):
    """exp(skew(phi)) by Rodrigues' formula."""
    angle = float(np.linalg.norm(phi))
    if angle < 1e-12:
        return np.eye(3)
    k = phi / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@dataclass
class Push:
    """A force on the CoM [N], world frame, during [t, t + duration)."""
    t: float
    duration: float
    force: np.ndarray

    def active(self, t: float) -> bool:
        return self.t <= t < self.t + self.duration


class RigidBodySim:
    def __init__(self, body: BodyModel, substep: float = 0.0005):
        if not 0 < substep <= 0.005:
            raise ValueError(f"substep {substep} s must be within (0, 0.005] s")
        self.body = body
        self.substep = substep
        self._inertia_inv = np.linalg.inv(body.inertia)
        self.reset(np.zeros(3))

    def reset(self, base_position, rpy=(0.0, 0.0, 0.0), linear_velocity=(0.0, 0.0, 0.0),
              angular_velocity=(0.0, 0.0, 0.0), t: float = 0.0):
        self.t = float(t)
        self.R = rpy_to_matrix(np.asarray(rpy, dtype=float))
        self.com = np.asarray(base_position, dtype=float) + self.R @ self.body.com_offset
        self.omega = np.array(angular_velocity, dtype=float)
        self.com_velocity = np.array(linear_velocity, dtype=float) + np.cross(self.omega, self.R @ self.body.com_offset)

    def kick(self, delta_velocity):
        """An impulsive push: the CoM velocity changes by delta_velocity [m/s] at once."""
        self.com_velocity = self.com_velocity + np.asarray(delta_velocity, dtype=float)

    @property
    def base_position(self):
        return self.com - self.R @ self.body.com_offset

    @property
    def rpy(self):
        return matrix_to_rpy(self.R)

    def state(self, foot_contact=None) -> RobotState:
        offset = self.R @ self.body.com_offset
        return RobotState(
            t=self.t, position=self.com - offset, quaternion=rpy_to_quat(matrix_to_rpy(self.R)),
            linear_velocity=self.com_velocity - np.cross(self.omega, offset),
            angular_velocity=self.omega.copy(), joint_positions=np.zeros(NUM_JOINTS),
            joint_velocities=np.zeros(NUM_JOINTS),
            foot_contact=np.ones(NUM_LEGS, dtype=bool) if foot_contact is None else np.asarray(foot_contact, bool))

    def step(self, duration: float, foot_forces, foot_positions, external_force=(0.0, 0.0, 0.0)):
        """Advance by duration with constant foot forces (4, 3) at world points (4, 3)."""
        f = np.asarray(foot_forces, dtype=float).reshape(NUM_LEGS, 3)
        feet = np.asarray(foot_positions, dtype=float).reshape(NUM_LEGS, 3)
        ext = np.asarray(external_force, dtype=float)
        m, g = self.body.mass, self.body.gravity
        total = f.sum(axis=0) + ext + np.array([0.0, 0.0, -m * g])
        steps = max(1, int(round(duration / self.substep)))
        h = duration / steps
        for _ in range(steps):
            torque = np.cross(feet - self.com, f).sum(axis=0)
            inertia_world = self.R @ self.body.inertia @ self.R.T
            omega_dot = np.linalg.solve(inertia_world, torque - np.cross(self.omega, inertia_world @ self.omega))
            self.com_velocity = self.com_velocity + total / m * h
            self.omega = self.omega + omega_dot * h
            self.com = self.com + self.com_velocity * h
            self.R = _rotation_exp(self.omega * h) @ self.R
        self.t += duration
