"""CentroidalMpc: from a robot state and the planner's plan to ground-reaction forces over the
horizon, with a time budget and a fallback to the previous solution.

Time grid: the MPC's step k covers [t + k dt, t + (k+1) dt) where t is the state's time. The plan
was made at t0 <= t (the planner may run slower than the MPC), so the plan is read at the MPC's
times: reference rows (at t0 + (j+1) dt) are interpolated linearly at t + (k+1) dt, and the contact
and foot positions of step k are those of the plan step that contains t + k dt. With t = t0 this
is the plan as it stands.

Position of the body: RobotState and the plan carry the base origin; the MPC's model is the CoM
(BodyModel.com_offset, from the URDF). States and references are moved to the CoM on the way in,
predictions back to the base origin on the way out, each with its own orientation.

Linearization of step k: yaw and CoM at the start of the step (k = 0: the measured state, k >= 1:
the reference), lever arms r_i = foot_i(k) - CoM(k).
"""

import math
import time
from dataclasses import dataclass

import numpy as np

from df_common.conventions import NUM_LEGS
from df_common.rotations import matrix_to_rpy, quat_to_matrix
from df_common.types import MpcSolution, Plan, RobotState
from df_mpc.centroidal_model import BodyModel, CentroidalModel, base_to_com, com_to_base, rpy_rotations
from df_mpc.parameters import MpcParameters
from df_mpc.qp import CentroidalQp, QpResult


TWO_PI = 2.0 * math.pi
import os
WARM = os.environ.get("WARM", "plain")
LIN = os.environ.get("LIN", "ref")


class MpcInputError(ValueError):
    """A state or plan the MPC refuses (non-finite, wrong shape, wrong timing)."""


class MpcSolveError(RuntimeError):
    """No usable solution and nothing to fall back to."""


@dataclass
class Linearization:
    """What one solve is built from, in the MPC's CoM coordinates (for tests and diagnostics)."""
    x0: np.ndarray            # (13,) roll pitch yaw, CoM, world angular velocity, CoM velocity, g
    reference: np.ndarray     # (N, 12) CoM reference at t + (k+1) dt
    yaw: np.ndarray           # (N,) yaw the step's dynamics are linearized about
    lever_arms: np.ndarray    # (N, 4, 3) foot - CoM at the start of each step
    contact: np.ndarray       # (N, 4) bool
    foot_positions: np.ndarray  # (N, 4, 3)


def _finite(a) -> bool:
    return bool(np.all(np.isfinite(a)))


class CentroidalMpc:
    def __init__(self, params: MpcParameters, body: BodyModel):
        if not isinstance(params, MpcParameters):
            raise TypeError("params must be an MpcParameters")
        self.params = params
        self.body = body
        self.horizon = params.horizon
        self.dt = params.dt
        self.model = CentroidalModel(body, params.dt)
        self.qp = CentroidalQp(self.model, params.horizon, params.state_weights, params.force_weight,
                               params.mu, params.f_min, params.f_max,
                               dict(eps_abs=params.osqp_eps_abs, eps_rel=params.osqp_eps_rel,
                                    max_iter=params.osqp_max_iter,
                                    check_termination=params.osqp_check_termination,
                                    scaling=params.osqp_scaling, polishing=params.osqp_polishing))
        self._last_good = None           # (MpcSolution, z, y) of the last accepted solve
        self.fallback_count = 0
        self.solve_count = 0
        self._steps = np.arange(self.horizon, dtype=float)

    def reset(self):
        """Forget the previous solution (e.g. after a sim reset)."""
        self._last_good = None

    # --- input checks ---------------------------------------------------------------------------

    def check_inputs(self, state: RobotState, plan: Plan):
        n = self.horizon
        if not state.is_finite():
            raise MpcInputError("robot state is not finite (NaN or inf): no forces computed")
        if not np.linalg.norm(state.quaternion) > 0.5:
            raise MpcInputError(f"robot state quaternion {state.quaternion} is not a rotation")
        if not plan.valid:
            raise MpcInputError(f"plan is marked invalid ({plan.status or 'no reason given'})")
        if plan.horizon != n:
            raise MpcInputError(f"plan horizon {plan.horizon} != MPC horizon {n}")
        if not math.isfinite(plan.dt) or abs(plan.dt - self.dt) > 1e-9:
            raise MpcInputError(f"plan dt {plan.dt} != MPC step {self.dt}")
        shapes = {"contact": (n, NUM_LEGS), "body_reference": (n, 12), "foot_positions": (n, NUM_LEGS, 3)}
        for name, shape in shapes.items():
            value = np.asarray(getattr(plan, name))
            if value.shape != shape:
                raise MpcInputError(f"plan.{name} has shape {value.shape}, expected {shape}")
        if not (math.isfinite(plan.t0) and _finite(plan.body_reference) and _finite(plan.foot_positions)):
            raise MpcInputError("plan is not finite (NaN or inf in t0, body_reference or foot_positions)")
        offset = state.t - plan.t0
        if not -self.dt <= offset <= (n - 1) * self.dt:
            raise MpcInputError(f"plan t0 {plan.t0:.4f} s does not cover the state at {state.t:.4f} s "
                                f"(offset {offset:+.4f} s, allowed [{-self.dt}, {(n - 1) * self.dt:.3f}])")

    # --- the problem of one step ----------------------------------------------------------------

    def linearize(self, state: RobotState, plan: Plan) -> Linearization:
        n, dt, body = self.horizon, self.dt, self.body
        R = quat_to_matrix(state.quaternion)
        rpy = matrix_to_rpy(R)
        omega = np.asarray(state.angular_velocity, dtype=float)
        com, com_vel = base_to_com(body, R[None], np.asarray(state.position, dtype=float)[None], omega[None],
                                   np.asarray(state.linear_velocity, dtype=float)[None])
        x0 = np.concatenate((rpy, com[0], omega, com_vel[0], (body.gravity,)))

        ref = np.array(plan.body_reference, dtype=float)
        yaw = ref[:, 2]                                  # unwrapped, and within pi of the body's yaw
        d = np.diff(yaw)
        yaw[1:] = yaw[0] + np.cumsum(d - TWO_PI * np.round(d / TWO_PI))
        yaw += TWO_PI * round((rpy[2] - yaw[0]) / TWO_PI)
        offset = (state.t - plan.t0) / dt
        contact = np.asarray(plan.contact, dtype=bool)
        feet = np.asarray(plan.foot_positions, dtype=float)
        if offset != 0.0:
            # Reference rows at t0 + (j+1) dt, read at t + (k+1) dt: fractional row offset + k.
            steps = offset + self._steps
            j0 = np.minimum(np.maximum(np.floor(steps), 0), n - 1).astype(int)
            w = np.minimum(np.maximum(steps - j0, 0.0), 1.0)[:, None]
            ref = ref[j0] * (1.0 - w) + ref[np.minimum(j0 + 1, n - 1)] * w
            j = np.minimum(np.maximum(np.floor(steps + 1e-6), 0), n - 1).astype(int)
            contact, feet = contact[j], feet[j]
        ref_com, ref_com_vel = base_to_com(body, rpy_rotations(ref[:, 0:3]), ref[:, 3:6], ref[:, 6:9], ref[:, 9:12])
        ref[:, 3:6] = ref_com
        ref[:, 9:12] = ref_com_vel
        yaw_lin = np.empty(n)
        yaw_lin[0] = rpy[2]
        yaw_lin[1:] = ref[:-1, 2]
        com_lin = np.empty((n, 3))
        com_lin[0] = com[0]
        com_lin[1:] = ref_com[:-1]
        if LIN == "prev" and self._last_good is not None:
            res = self._last_good[3]
            shift = (state.t - self._last_good[0].t) / dt
            st = shift + np.arange(n) - 1.0        # predicted CoM at t + k dt: row k-1 at t_prev + k dt
            j0 = np.minimum(np.maximum(np.floor(st), 0), n - 1).astype(int)
            w = np.minimum(np.maximum(st - j0, 0.0), 1.0)[:, None]
            pred = res.states[:, 3:6]
            p = pred[j0] * (1 - w) + pred[np.minimum(j0 + 1, n - 1)] * w
            com_lin[1:] = p[1:]
        elif LIN == "extrap":
            com_lin[1:] = com[0] + com_vel[0] * (dt * np.arange(1, n))[:, None]
        return Linearization(x0, ref, yaw_lin, feet - com_lin[:, None, :], contact, feet)

    # --- solve ----------------------------------------------------------------------------------

    def solve(self, state: RobotState, plan: Plan) -> MpcSolution:
        """Forces over the horizon from the state. Raises MpcInputError on unusable inputs and
        MpcSolveError when OSQP fails with no previous solution to fall back to."""
        t_start = time.perf_counter()
        self.check_inputs(state, plan)
        lin = self.linearize(state, plan)
        self.qp.update(lin.x0, lin.reference, lin.yaw, lin.lever_arms, lin.contact)
        if self._last_good is not None:
            # OSQP's implicit warm start keeps its old slack A z, which no longer fits the new
            # bounds; starting from (z, y) recomputes it and halves the iterations.
            if WARM == "shift":
                self.qp.warm_start_shifted(self._last_good[3], (state.t - self._last_good[0].t) / self.dt)
            elif WARM == "plain":
                self.qp.warm_start(self._last_good[1], self._last_good[2])
        # The first solve has nothing to fall back to: it gets no time limit (only max_iter).
        self.qp.set_time_limit(None if self._last_good is None else self.params.max_solve_ms * 1e-3)
        res = self.qp.solve()
        self.solve_count += 1
        accepted = (res.solved or (res.inaccurate and self.params.accept_inaccurate)) \
            and _finite(res.z) and _finite(res.y)
        if accepted:
            sol = MpcSolution(t=state.t, dt=self.dt, forces=self._project(res.forces, lin.contact),
                              predicted_state=self._to_base(res.states), solve_time_ms=res.solve_time_s * 1e3,
                              iterations=res.iterations, status=res.status, fallback=False,
                              fallback_count=self.fallback_count, plan_t0=plan.t0)
            self._last_good = (sol, res.z, res.y, res)
        else:
            sol = self._fallback(state, plan, lin, res)
        sol.total_time_ms = (time.perf_counter() - t_start) * 1e3
        return sol

    def _project(self, forces, contact):
        """Clip the solution onto the constraints it satisfies to OSQP's tolerance: exact zeros on
        swing feet, f_min <= fz <= f_max and |fx|, |fy| <= mu fz on stance feet."""
        p = self.params
        fz = np.minimum(np.maximum(forces[:, :, 2], p.f_min), p.f_max) * contact
        lim = (p.mu * fz)[:, :, None]
        out = np.minimum(np.maximum(forces, -lim), lim)
        out[:, :, 2] = fz
        return out

    def _to_base(self, states):
        R = rpy_rotations(states[:, 0:3])
        pos, vel = com_to_base(self.body, R, states[:, 3:6], states[:, 6:9], states[:, 9:12])
        return np.concatenate((states[:, 0:3], pos, states[:, 6:9], vel), axis=1)

    def _fallback(self, state, plan, lin, res: QpResult) -> MpcSolution:
        reason = res.status if (_finite(res.z) and _finite(res.y)) else f"{res.status}, non-finite solution"
        if self._last_good is None:
            raise MpcSolveError(f"OSQP gave '{reason}' with no previous solution to fall back to: "
                                "no forces computed")
        last, z, y, _ = self._last_good
        shift = int(math.floor((state.t - last.t) / self.dt + 1e-6))
        if shift >= self.horizon or shift < 0:
            raise MpcSolveError(f"OSQP gave '{reason}' and the last solution ({last.t:.3f} s) does not "
                                f"cover {state.t:.3f} s: no forces computed")
        idx = np.minimum(np.arange(self.horizon) + shift, self.horizon - 1)
        # Never push with a foot the current plan has in the air.
        forces = np.where(lin.contact[:, :, None], last.forces[idx], 0.0)
        self.fallback_count += 1
        self.qp.warm_start(z, y)   # OSQP's own iterate may be unusable after a failure
        return MpcSolution(t=state.t, dt=self.dt, forces=forces, predicted_state=last.predicted_state[idx].copy(),
                           solve_time_ms=res.solve_time_s * 1e3, iterations=res.iterations,
                           status=f"fallback: {reason}", fallback=True, fallback_count=self.fallback_count,
                           plan_t0=plan.t0)
