"""Seeded disturbances: random pushes on the trunk, and noise and latency on the published state.
Each draws from its own generator seeded by the trial seed, so a trial is reproducible."""

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from df_sim.params import SimParameters


class PushGenerator:
    """Piecewise-constant wrench on the trunk's centre of mass, world frame: each push is held for a
    random time in [push_duration_min, push_duration_max], then a new one is drawn. Nothing happens
    before push_start_time (from the trial start); then an envelope ramps the wrench from 0 to 1 over
    push_ramp_time."""

    def __init__(self, params: SimParameters):
        self.params = params
        self.reset(params.seed, 0.0)

    def reset(self, seed: int, t_start: float) -> None:
        self._rng = np.random.default_rng([int(seed), 1])
        self._t_first = t_start + self.params.push_start_time
        self._segment_end = self._t_first
        self._force = np.zeros(3)
        self._torque = np.zeros(3)
        self.pushes_drawn = 0

    def _draw(self) -> None:
        p, rng = self.params, self._rng
        duration = rng.uniform(p.push_duration_min, p.push_duration_max)
        magnitude = rng.uniform(p.push_force_min, p.push_force_max)
        if p.push_lateral_only:
            self._force = np.array([0.0, magnitude * rng.choice((-1.0, 1.0)), 0.0])
            self._torque = np.zeros(3)
        else:
            self._force = magnitude * _unit_vector(rng)
            self._torque = rng.uniform(0.0, p.push_torque_max) * _unit_vector(rng)
        self._segment_end += duration
        self.pushes_drawn += 1

    def wrench(self, t: float):
        """(force, torque) in the world frame at time t [N, N m]; t must not decrease."""
        p = self.params
        if not p.push_enabled or t < self._t_first:
            return np.zeros(3), np.zeros(3)
        while t >= self._segment_end:
            self._draw()
        ramp = 1.0 if p.push_ramp_time <= 0 else min(1.0, (t - self._t_first) / p.push_ramp_time)
        return ramp * self._force, ramp * self._torque


def _unit_vector(rng) -> np.ndarray:
    v = rng.normal(size=3)
    n = np.linalg.norm(v)
    return v / n if n > 1e-12 else np.array([0.0, 1.0, 0.0])


@dataclass
class ImuReading:
    """What an IMU rigidly mounted on the trunk reads, in the base frame."""
    t: float
    orientation: np.ndarray           # (4,) base orientation in odom, (x, y, z, w)
    angular_velocity: np.ndarray      # (3,) body frame [rad/s]
    linear_acceleration: np.ndarray   # (3,) body frame specific force (reads +g upwards at rest) [m/s^2]


class StateNoise:
    """Zero-mean Gaussian noise with the configured standard deviations; all zero: a copy."""

    def __init__(self, params: SimParameters):
        self.params = params
        self.reset(params.seed)

    @property
    def enabled(self) -> bool:
        p = self.params
        return any(v > 0 for v in (p.noise_joint_position, p.noise_joint_velocity, p.noise_base_position,
                                   p.noise_base_orientation, p.noise_base_linear_velocity,
                                   p.noise_base_angular_velocity, p.noise_imu_acceleration))

    def reset(self, seed: int) -> None:
        self._rng = np.random.default_rng([int(seed), 2])

    def _n(self, sigma, shape):
        return self._rng.normal(0.0, sigma, shape) if sigma > 0 else np.zeros(shape)

    def apply(self, state, imu: ImuReading, perturb_quaternion):
        """Noisy copies of (state, imu); perturb_quaternion(q_xyzw, rotation_vector) -> q_xyzw."""
        if not self.enabled:
            return state, imu
        p = self.params
        noisy = replace(
            state,
            position=state.position + self._n(p.noise_base_position, 3),
            quaternion=perturb_quaternion(state.quaternion, self._n(p.noise_base_orientation, 3)),
            linear_velocity=state.linear_velocity + self._n(p.noise_base_linear_velocity, 3),
            angular_velocity=state.angular_velocity + self._n(p.noise_base_angular_velocity, 3),
            joint_positions=state.joint_positions + self._n(p.noise_joint_position, 12),
            joint_velocities=state.joint_velocities + self._n(p.noise_joint_velocity, 12))
        noisy_imu = replace(
            imu,
            orientation=perturb_quaternion(imu.orientation, self._n(p.noise_base_orientation, 3)),
            angular_velocity=imu.angular_velocity + self._n(p.noise_base_angular_velocity, 3),
            linear_acceleration=imu.linear_acceleration + self._n(p.noise_imu_acceleration, 3))
        return noisy, noisy_imu


class DelayLine:
    """Holds the last `ticks` + 1 items; `push` returns the one `ticks` control ticks old (the
    oldest available right after a reset)."""

    def __init__(self, ticks: int):
        self._items = deque(maxlen=int(ticks) + 1)

    def reset(self, item) -> None:
        self._items.clear()
        self._items.append(item)

    def push(self, item):
        self._items.append(item)
        return self._items[0]
