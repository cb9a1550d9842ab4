"""WrenchObserver: an estimate of the external wrench on the body (a push, a payload, what the
model misses), from the body's momentum, for the MPC to plan against as a known disturbance.

Between two MPC ticks t_prev and t the body's linear and angular momentum change by what the feet
and gravity did plus what acted from outside:

    m (v_t - v_prev)      = (sum_i f_i - m g e_z + F_ext) (t - t_prev)
    I_w (w_t - w_prev)    = (sum_i r_i x f_i + tau_ext) (t - t_prev)       (gyroscopic term dropped,
                                                                            as in the MPC's model)

with f_i the forces the feet were asked for over [t_prev, t) and r_i their lever arms foot - CoM,
v the CoM velocity and w the world angular velocity from the state estimate. A solve's forces act
on the measured state `delay` after the stamp of the state it solved from (the driver applies them
latency_ticks after that state, and the state itself is older than the robot: docs/mpc.md "The
external wrench"), and until the next solve's take over: the sum over [t_prev, t) is the
time-weighted mean of the solves whose forces were acting then, not the last solve's alone (that
one, for a delay of most of an MPC period, had hardly acted yet, and the observer read the change
of the commanded force as an external wrench). Each tick's residual (F_ext, tau_ext) is low-passed
with time constant `disturbance_time_constant` (a first-order momentum observer) and clamped to
`disturbance_max_force` / `disturbance_max_torque`. Only the state the MPC already takes is used:
no contact force sensing.

`offsets` turns the estimate into the constant term it adds to each step of the MPC's discrete
dynamics (zero-order hold, exact for a wrench held over the step)."""

import math

import numpy as np

from df_mpc.centroidal_model import I_OMEGA, I_POS, I_VEL, BodyModel


class WrenchObserver:
    def __init__(self, body: BodyModel, time_constant: float, max_force: float, max_torque: float,
                 max_gap: float = 0.1, delay: float = 0.0):
        self.body = body
        self.delay = float(delay)             # a solve's forces act from its state's stamp + delay [s]
        self.time_constant = float(time_constant)
        self.max_force = float(max_force)
        self.max_torque = float(max_torque)
        self.max_gap = float(max_gap)         # ticks further apart than this restart the estimate [s]
        self._inertia_base = np.asarray(body.inertia, dtype=float)
        self._inertia_inv_rows = tuple(tuple(float(v) for v in row) for row in np.linalg.inv(self._inertia_base))
        self.reset()

    def reset(self):
        self.force = np.zeros(3)              # world frame [N]
        self.torque = np.zeros(3)             # world frame, about the CoM [N m]
        self._prev = None                     # (t, x0) of the last solve recorded
        self._solves = []                     # (t, total force (3,), moment about the CoM (3,)), oldest first

    def forces_not_applied(self):
        """The robot was not driven by the recorded solves (the driver standing up on its own PD and
        weight share, damping): the momentum balance above no longer holds, so the estimate and
        what it was built from are dropped, and it starts again from zero with the next solve.
        Without this the MPC's open loop during the stand-up wound the estimate up to its clamp
        (about 60 N upward when walking started: docs/mpc.md "The external wrench")."""
        if self._prev is not None or self.force.any() or self.torque.any():
            self.reset()

    @property
    def wrench(self) -> np.ndarray:
        return np.concatenate([self.force, self.torque])

    def update(self, t: float, x0: np.ndarray) -> np.ndarray:
        """The estimate at time t from the CoM state x0 (13,) (MPC coordinates), given what was
        recorded at the previous tick (`record`). Returns the wrench (6,)."""
        prev = self._prev
        if prev is None:
            return self.wrench
        t_prev, x_prev = prev
        gap = t - t_prev
        if not 0.0 < gap <= self.max_gap:
            self.reset()
            return self.wrench
        f_sum, moment = self._applied(t_prev, t)
        m = self.body.mass
        force = (m / gap) * (x0[I_VEL] - x_prev[I_VEL]) - f_sum
        force[2] += m * self.body.gravity
        # I_w dw = Rz I Rz^T dw, with Rz the yaw at the previous tick.
        c, s = math.cos(x_prev[2]), math.sin(x_prev[2])
        dw = (x0[I_OMEGA] - x_prev[I_OMEGA]) / gap
        dw_body = np.array((c * dw[0] + s * dw[1], c * dw[1] - s * dw[0], dw[2]))
        h = self._inertia_base @ dw_body
        torque = np.array((c * h[0] - s * h[1], s * h[0] + c * h[1], h[2])) - moment
        a = gap / (self.time_constant + gap)
        self.force = _clamp_norm(self.force + a * (force - self.force), self.max_force)
        self.torque = _clamp_norm(self.torque + a * (torque - self.torque), self.max_torque)
        return self.wrench

    def _applied(self, t0: float, t1: float, prune: bool = True):
        """(total force, moment) acting on average over [t0, t1): solve i's from t_i + delay until
        the next solve's t + delay (the oldest kept also before its start: the one acting then)."""
        solves, delay = self._solves, self.delay
        f_sum, moment = np.zeros(3), np.zeros(3)
        for i, (ti, fi, mi) in enumerate(solves):
            start = -math.inf if i == 0 else ti + delay
            end = solves[i + 1][0] + delay if i + 1 < len(solves) else math.inf
            w = min(end, t1) - max(start, t0)
            if w > 0.0:
                f_sum += w * fi
                moment += w * mi
        span = t1 - t0
        # forget the solves that stopped acting before t1 (the next window starts there)
        while prune and len(solves) > 1 and solves[1][0] + delay <= t1:
            solves.pop(0)
        return f_sum / span, moment / span

    def record(self, t: float, x0: np.ndarray, forces: np.ndarray, lever_arms: np.ndarray):
        """The state at t and what the feet were asked for by the solve from it (acting from
        t + delay until the next solve's forces take over)."""
        forces = np.asarray(forces, dtype=float)
        levers = np.asarray(lever_arms, dtype=float)
        fx, fy, fz = forces[:, 0], forces[:, 1], forces[:, 2]
        rx, ry, rz = levers[:, 0], levers[:, 1], levers[:, 2]
        moment = np.array((float((ry * fz - rz * fy).sum()), float((rz * fx - rx * fz).sum()),
                           float((rx * fy - ry * fx).sum())))
        self._prev = (float(t), np.array(x0, dtype=float))
        self._solves.append((float(t), forces.sum(axis=0), moment))

    def predict(self, t: float, x0: np.ndarray) -> np.ndarray:
        """x0 (13,) at t carried forward over `delay` under the forces acting until then (the
        solves recorded) and the estimated wrench: the state the next solve's forces first act on."""
        delay = self.delay
        if delay <= 0.0 or not self._solves:
            return x0
        f_sum, moment = self._applied(t, t + delay, prune=False)
        m = self.body.mass
        acc = (f_sum + self.force) / m
        acc[2] -= self.body.gravity
        c, s = math.cos(x0[2]), math.sin(x0[2])
        tau = moment + self.torque
        tb = np.array((c * tau[0] + s * tau[1], c * tau[1] - s * tau[0], tau[2]))
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = self._inertia_inv_rows
        ab = np.array((i00 * tb[0] + i01 * tb[1] + i02 * tb[2], i10 * tb[0] + i11 * tb[1] + i12 * tb[2],
                       i20 * tb[0] + i21 * tb[1] + i22 * tb[2]))
        alpha = np.array((c * ab[0] - s * ab[1], s * ab[0] + c * ab[1], ab[2]))
        x = np.array(x0, dtype=float)
        w_mid = x[I_OMEGA] + 0.5 * delay * alpha
        x[0:3] += delay * np.array((c * w_mid[0] + s * w_mid[1], c * w_mid[1] - s * w_mid[0], w_mid[2]))
        x[I_POS] += delay * x[I_VEL] + (0.5 * delay * delay) * acc
        x[I_OMEGA] += delay * alpha
        x[I_VEL] += delay * acc
        return x

    def offsets(self, yaw: np.ndarray, dt: float) -> np.ndarray:
        """(N, 12) constant term of each step's discrete dynamics for the current estimate held over
        the horizon, the steps linearized about `yaw` (N,): exact zero-order hold of
        d/dt v = F/m, d/dt w = I_w^-1 tau, d/dt p = v, d/dt rpy = Rz^T w."""
        n = len(yaw)
        out = np.zeros((n, 12))
        acc = self.force / self.body.mass
        out[:, I_VEL] = acc * dt
        out[:, I_POS] = acc * (0.5 * dt * dt)
        if self.torque.any():
            yaw = np.asarray(yaw, dtype=float)
            c, s = np.cos(yaw), np.sin(yaw)
            tx, ty, tz = (float(v) for v in self.torque)
            bx, by = c * tx + s * ty, c * ty - s * tx                          # Rz^T tau (z: tz)
            (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = self._inertia_inv_rows
            ax = i00 * bx + i01 * by + i02 * tz                                 # alpha = I^-1 Rz^T tau
            ay = i10 * bx + i11 * by + i12 * tz
            az = i20 * bx + i21 * by + i22 * tz
            h = 0.5 * dt * dt
            out[:, 0], out[:, 1], out[:, 2] = ax * h, ay * h, az * h           # Rz^T I_w^-1 tau dt^2 / 2
            out[:, 6] = (c * ax - s * ay) * dt                                  # I_w^-1 tau dt = Rz alpha dt
            out[:, 7] = (s * ax + c * ay) * dt
            out[:, 8] = az * dt
        return out


def _clamp_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v * (limit / n) if n > limit else v
