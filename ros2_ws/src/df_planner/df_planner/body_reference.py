"""The body reference over the MPC horizon from the commanded twist.

The twist (vx, vy, wz) is in the base frame (geometry_msgs/Twist on /cmd_vel, REP-105). The
reference starts at the measured base position and the planner's yaw reference, integrates the
clamped twist exactly (constant body twist: a circular arc), keeps roll and pitch at 0, and near a
beam pulls its lateral position onto the beam's axis (with the beam weight of df_planner.beams),
zeroing the lateral velocity there. Height is set by the planner from the terrain under the feet.
Rows follow df_common.conventions.BODY_STATE_FIELDS; angular velocity is in the world frame.
"""

import math

import numpy as np

from df_common.conventions import BODY_STATE_FIELDS

F = {name: i for i, name in enumerate(BODY_STATE_FIELDS)}


class TwistError(ValueError):
    pass


def validate_twist(twist) -> np.ndarray:
    """(vx, vy, wz) as a float array; TwistError for a wrong size or a NaN/infinite entry."""
    try:
        values = [float(v) for v in twist]
    except (TypeError, ValueError) as e:
        raise TwistError(f"twist must be three numbers (vx, vy, wz), got {twist!r}") from e
    if len(values) != 3:
        raise TwistError(f"twist must be three numbers (vx, vy, wz), got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise TwistError(f"twist (vx, vy, wz) = {tuple(values)} has a NaN or infinite entry: refused")
    return np.array(values)


def clamp_twist(twist, max_forward_speed: float, max_lateral_speed: float, max_yaw_rate: float):
    """The validated twist with each entry clamped to +-its limit; also whether anything was clamped."""
    v = validate_twist(twist)
    out = [min(max(float(x), -lim), lim)
           for x, lim in zip(v, (max_forward_speed, max_lateral_speed, max_yaw_rate))]
    return np.array(out), out != v.tolist()


class ReferencePath:
    """x, y, yaw and world velocities as functions of time from (t0, xy0, yaw0) under a constant
    body twist, then blended onto a beam's axis by `beams` (BeamGeometry or None)."""

    def __init__(self, t0: float, xy0, yaw0: float, twist, beams=None):
        self.t0 = float(t0)
        self.xy0 = np.asarray(xy0, dtype=float)[:2]
        self.yaw0 = float(yaw0)
        self.vx, self.vy, self.wz = (float(v) for v in twist)
        self.beams = beams

    def free_pose(self, t):
        """Integrated pose without the beam pull: (x, y, yaw) arrays."""
        tau = np.asarray(t, dtype=float) - self.t0
        c0, s0 = math.cos(self.yaw0), math.sin(self.yaw0)
        x0, y0 = float(self.xy0[0]), float(self.xy0[1])
        if abs(self.wz) < 1e-9:
            # Integrals of cos(yaw), sin(yaw) over [0, tau] with a constant yaw.
            yaw = np.full(tau.shape, self.yaw0)
            dx, dy = (self.vx * c0 - self.vy * s0), (self.vx * s0 + self.vy * c0)
            return x0 + dx * tau, y0 + dy * tau, yaw
        yaw = self.yaw0 + self.wz * tau
        ic = (np.sin(yaw) - s0) / self.wz
        is_ = (c0 - np.cos(yaw)) / self.wz
        return x0 + self.vx * ic - self.vy * is_, y0 + self.vx * is_ + self.vy * ic, yaw

    def sample(self, t):
        """(x, y, yaw, vx_world, vy_world) arrays at times t."""
        x, y, yaw = self.free_pose(t)
        if abs(self.wz) < 1e-9:
            c, s = math.cos(self.yaw0), math.sin(self.yaw0)
            vxw = np.full(x.shape, c * self.vx - s * self.vy)
            vyw = np.full(x.shape, s * self.vx + c * self.vy)
        else:
            c, s = np.cos(yaw), np.sin(yaw)
            vxw = c * self.vx - s * self.vy
            vyw = s * self.vx + c * self.vy
        if self.beams is not None and self.beams.beams:
            w, axis = self.beams.weight(x, y)
            y = y + w * (axis - y)
            vyw = (1.0 - w) * vyw
        return x, y, yaw, vxw, vyw

    def sample_at(self, t: float):
        """`sample` at one time, as floats (the per-foothold path)."""
        tau = t - self.t0
        yaw = self.yaw0 + self.wz * tau
        c0, s0 = math.cos(self.yaw0), math.sin(self.yaw0)
        c, s = math.cos(yaw), math.sin(yaw)
        if abs(self.wz) < 1e-9:
            ic, is_ = tau * c0, tau * s0
        else:
            ic, is_ = (s - s0) / self.wz, (c0 - c) / self.wz
        x = self.xy0[0] + self.vx * ic - self.vy * is_
        y = self.xy0[1] + self.vx * is_ + self.vy * ic
        vxw = c * self.vx - s * self.vy
        vyw = s * self.vx + c * self.vy
        if self.beams is not None and self.beams.beams:
            w, axis = self.beams.weight_at(x, y)
            y = w * axis + (1.0 - w) * y
            vyw = (1.0 - w) * vyw
        return float(x), float(y), yaw, vxw, vyw


def reference_rows(path: ReferencePath, times, z) -> np.ndarray:
    """(len(times), 12) BODY_STATE_FIELDS rows along `path`, with heights z (array)."""
    times = np.asarray(times, dtype=float)
    x, y, yaw, vxw, vyw = path.sample(times)
    rows = np.zeros((len(BODY_STATE_FIELDS), times.size))
    rows[F["yaw"]] = yaw
    rows[F["x"]] = x
    rows[F["y"]] = y
    rows[F["z"]] = z
    rows[F["wz"]] = path.wz
    rows[F["vx"]] = vxw
    rows[F["vy"]] = vyw
    return rows.T.copy()
