"""Kinematically exact Go2 motions with known answers for the state estimator's tests: the base at
a constant world velocity and fixed yaw, point feet fixed on flat ground (z = 0) while in stance,
swing feet on a smooth arc to the next foothold, joint angles from df_driver's closed-form IK,
joint velocities by central differences of that IK, the IMU and foot sensors as a Go2 reports them
(with noise and bias where asked)."""

import math
from types import SimpleNamespace

import numpy as np

from df_common.conventions import NUM_LEGS
from df_common.gait import make_gait
from df_common.go2_model import standing_configuration
from df_common.rotations import rpy_to_quat, yaw_matrices

from df_common.go2_kinematics import go2_leg_kinematics

WEIGHT = 16.085 * 9.81     # [N] the URDF's total mass


class SyntheticGo2:
    def __init__(self, model, velocity=(0.0, 0.0, 0.0), yaw=0.0, gait="stand", duty_factor=0.75,
                 swing_time=0.15, swing_height=0.08, seed=0, gyro_std=0.0, gyro_bias=(0.0, 0.0, 0.0),
                 accel_std=0.0, accel_bias=(0.0, 0.0, 0.0), tilt_std=0.0, joint_position_std=0.0,
                 joint_velocity_std=0.0, force_std=0.0, start=(0.0, 0.0, 0.0), walk_start=0.0, ramp=0.5,
                 stand_turn=(0.0, 0.0)):
        """stand_turn (rate [rad/s], duration [s]): standing ("stand" gait), the base turns about the
        vertical at that rate for that long from t = 0 while the feet stay where they stood, as a
        robot settling after its stand-up does."""
        self.legs = go2_leg_kinematics(model)
        q0 = standing_configuration(model)[7:]
        self.nominal = np.array([self.legs[i].foot_position(q0[3 * i:3 * i + 3]) for i in range(NUM_LEGS)])
        self.velocity = np.asarray(velocity, dtype=float)
        self.yaw = float(yaw)
        self.R = yaw_matrices(self.yaw)
        self.quaternion = rpy_to_quat((0.0, 0.0, self.yaw))
        # base height with the (point) feet of the standing pose on z = 0
        self.p0 = np.array([start[0], start[1], -float(self.nominal[:, 2].mean())])
        self.gait = None if gait == "stand" else make_gait(gait, duty_factor, swing_time)
        self.swing_height = swing_height
        self.turn_rate, self.turn_time = (float(v) for v in stand_turn)
        if self.turn_rate and self.gait is not None:
            raise ValueError("stand_turn: only for the stand gait")
        self.rng = np.random.default_rng(seed)
        self.gyro_std, self.accel_std, self.tilt_std = gyro_std, accel_std, tilt_std
        self.gyro_bias, self.accel_bias = np.asarray(gyro_bias, float), np.asarray(accel_bias, float)
        self.qstd, self.dqstd, self.fstd = joint_position_std, joint_velocity_std, force_std
        self.walk_start, self.ramp = float(walk_start), float(ramp)
        self.slips = []          # (leg, t_start, t_end, world velocity) of a foot sliding in stance
        self._q_prev = None

    # -------------------------------------------------------------------------- ground truth
    def _speed_fraction(self, t):
        """(s, integral of s, ds/dt): the velocity ramps linearly from 0 at walk_start to 1 after ramp."""
        tau = t - self.walk_start
        if tau <= 0.0:
            return 0.0, 0.0, 0.0
        if tau < self.ramp:
            return tau / self.ramp, 0.5 * tau * tau / self.ramp, 1.0 / self.ramp
        return 1.0, tau - 0.5 * self.ramp, 0.0

    def base_position(self, t):
        return self.p0 + self.velocity * self._speed_fraction(t)[1]

    def base_velocity(self, t):
        return self.velocity * self._speed_fraction(t)[0]

    def base_acceleration(self, t):
        return self.velocity * self._speed_fraction(t)[2]

    def _turn(self, t):
        """(yaw, yaw rate) at t."""
        if not self.turn_rate or t <= 0.0:
            return self.yaw, 0.0
        if t < self.turn_time:
            return self.yaw + self.turn_rate * t, self.turn_rate
        return self.yaw + self.turn_rate * self.turn_time, 0.0

    def _phase(self, leg, t):
        g = self.gait
        return ((t - self.walk_start) / g.period - g.phase_offsets[leg]) % 1.0

    def _foothold(self, t_stance):
        """Feet of the stance that begins at t_stance: under the hips at its middle (the start
        footholds for stances begun before the walk)."""
        t_mid = (t_stance + 0.5 * self.gait.duty_factor * self.gait.period
                 if t_stance > self.walk_start + 1e-6 else 0.0)
        return self.base_position(t_mid)[None, :] + self.nominal @ self.R.T

    def foot_position(self, leg, t):
        """World position of the foot, its stance/swing state and (liftoff, touchdown) times."""
        if self.gait is None or t < self.walk_start:
            f = self.base_position(0.0) + self.R @ self.nominal[leg]
            lift, down, stance = math.inf, math.inf, True
        else:
            g = self.gait
            T, d = g.period, g.duty_factor
            phi = self._phase(leg, t)
            t_stance = t - phi * T                       # start of this (or the last) stance
            if phi < d:
                f = self._foothold(t_stance)[leg]
                lift, down, stance = t_stance + d * T, t_stance + T, True
            else:
                tau = (phi - d) / (1.0 - d)
                a, b = self._foothold(t_stance)[leg], self._foothold(t_stance + T)[leg]
                s = tau * tau * (3.0 - 2.0 * tau)
                f = a + s * (b - a)
                f[2] += self.swing_height * math.sin(math.pi * tau)
                lift, down, stance = t_stance + d * T, t_stance + T, False
        f = np.array(f, dtype=float)
        for slip_leg, t0, t1, v in self.slips:
            if slip_leg == leg and t > t0:
                f += np.asarray(v) * (min(t, t1) - t0)
        return f, stance, lift, down

    def joints(self, t):
        q = np.zeros(12)
        stance = np.zeros(NUM_LEGS, dtype=bool)
        lift, down = np.zeros(NUM_LEGS), np.zeros(NUM_LEGS)
        p = self.base_position(t)
        for i, leg in enumerate(self.legs):
            f, stance[i], lift[i], down[i] = self.foot_position(i, t)
            hint = None if self._q_prev is None else self._q_prev[3 * i:3 * i + 3]
            sol, ok = leg.inverse(yaw_matrices(self._turn(t)[0]).T @ (f - p), hint)
            assert ok, f"synthetic foot target out of reach for leg {i} at t={t}"
            q[3 * i:3 * i + 3] = sol
        return q, stance, lift, down

    # ------------------------------------------------------------------------------ sensors
    def sample(self, t):
        """(truth, inputs) at t: truth = (position, velocity, quaternion); inputs = the
        estimator's update arguments after t."""
        h = 1e-5
        q, stance, lift, down = self.joints(t)
        self._q_prev = q
        dq = (self.joints(t + h)[0] - self.joints(t - h)[0]) / (2 * h)
        self._q_prev = q
        n = int(stance.sum())
        forces = np.where(stance, WEIGHT / max(n, 1), 0.0)
        rng = self.rng
        yaw, yaw_rate = self._turn(t)
        gyro = self.gyro_bias + np.array([0.0, 0.0, yaw_rate])
        if self.gyro_std:
            gyro = gyro + rng.normal(0.0, self.gyro_std, 3)
        accel = self.R.T @ (self.base_acceleration(t) + np.array([0.0, 0.0, 9.81])) + self.accel_bias
        if self.accel_std:
            accel = accel + rng.normal(0.0, self.accel_std, 3)
        quaternion = rpy_to_quat((0.0, 0.0, yaw))
        imu_q = quaternion.copy()
        if self.tilt_std:
            imu_q = rpy_to_quat(np.array([0.0, 0.0, yaw]) + np.r_[rng.normal(0.0, self.tilt_std, 2), 0.0])
        if self.qstd:
            q = q + rng.normal(0.0, self.qstd, 12)
        if self.dqstd:
            dq = dq + rng.normal(0.0, self.dqstd, 12)
        if self.fstd:
            forces = forces + rng.normal(0.0, self.fstd, NUM_LEGS)
        plan = SimpleNamespace(liftoff_time=lift, touchdown_time=down)
        truth = (self.base_position(t), self.base_velocity(t), quaternion)
        return truth, (t, imu_q, gyro, accel, q, dq, forces, plan)


GO2_NOISE = dict(gyro_std=0.004, gyro_bias=(0.003, -0.004, 0.005), accel_std=0.03, accel_bias=(0.05, -0.08, 0.1),
                 tilt_std=0.0035, joint_position_std=5e-4, joint_velocity_std=0.05, force_std=5.0)
"""The sensor levels of docs/driver.md's estimator section (MEMS IMU class, Go2 encoders and foot
sensors), as the benchmark uses them."""
