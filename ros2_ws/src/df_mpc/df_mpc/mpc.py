"""CentroidalMpc: from a robot state and the planner's plan to ground-reaction forces over the
horizon, with a time budget and a fallback to the previous solution.

Time grid: the MPC's step k covers [t + k dt, t + (k+1) dt) where t is the state's time. In the
stack the plan is made from the same state (t0 = t, df_common.loop_timing); an older plan (a
planner on its own clock, hardware) is read at the MPC's times: reference rows (at t0 + (j+1) dt)
are interpolated linearly at t + (k+1) dt, the contact and foot positions of step k are those of
the plan step that contains t + k dt, the last row held. A plan may cover more steps than the MPC
(df_planner's default is 16): the extra rows serve that reading. plan.dt must equal the MPC's.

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
from df_common.rotations import matrix_to_rpy_floats, quat_to_matrix_floats
from df_common.types import MpcSolution, Plan, RobotState, robot_state_problem
from df_common.validation import all_finite
from df_mpc.centroidal_model import BodyModel, CentroidalModel, shift_to_point
from df_mpc.disturbance import WrenchObserver
from df_mpc.parameters import MpcParameters
from df_mpc.qp import CentroidalQp, QpResult


TWO_PI = 2.0 * math.pi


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
    return bool(np.isfinite(a).all())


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
        self._com_offset = tuple(float(v) for v in body.com_offset)
        self.observer = (WrenchObserver(body, params.disturbance_time_constant, params.disturbance_max_force,
                                        params.disturbance_max_torque, delay=params.force_delay)
                         if params.disturbance_observer else None)

    def reset(self):
        """Forget the previous solution and the wrench estimate (e.g. after a sim reset)."""
        self._last_good = None
        if self.observer is not None:
            self.observer.reset()

    def forces_not_applied(self):
        """The driver's commands did not apply this MPC's forces (stand-up, damping, no fresh
        forces): the wrench observer restarts (WrenchObserver.forces_not_applied). `solve` calls it
        itself for a state whose `mpc_forces_applied` is false (df_msgs/RobotState: the driver says
        so in every /robot_state, on every path)."""
        if self.observer is not None:
            self.observer.forces_not_applied()

    # --- input checks ---------------------------------------------------------------------------

    def check_inputs(self, state: RobotState, plan: Plan):
        n = self.horizon
        problem = robot_state_problem(state)
        if problem:
            raise MpcInputError(f"{problem}: no forces computed")
        if not plan.valid:
            raise MpcInputError(f"plan is marked invalid ({plan.status or 'no reason given'})")
        m = np.shape(plan.contact)[0] if np.ndim(plan.contact) == 2 else -1
        if m < n:
            raise MpcInputError(f"plan covers {m} steps, the MPC horizon is {n}: plan.contact has shape "
                                f"{np.shape(plan.contact)}, expected ({n} or more, {NUM_LEGS})")
        shapes = (("contact", (m, NUM_LEGS)), ("body_reference", (m, 12)), ("foot_positions", (m, NUM_LEGS, 3)))
        for name, shape in shapes:
            got = np.shape(getattr(plan, name))
            if got != shape:
                raise MpcInputError(f"plan.{name} has shape {got}, expected {shape}")
        if not math.isfinite(plan.dt) or abs(plan.dt - self.dt) > 1e-9:
            raise MpcInputError(f"plan dt {plan.dt} != MPC step {self.dt}")
        if not (math.isfinite(plan.t0) and all_finite(plan.body_reference, plan.foot_positions)):
            raise MpcInputError("plan is not finite (NaN or inf in t0, body_reference or foot_positions)")
        offset = state.t - plan.t0
        if not -self.dt <= offset <= (m - 1) * self.dt:
            raise MpcInputError(f"plan t0 {plan.t0:.4f} s does not cover the state at {state.t:.4f} s "
                                f"(offset {offset:+.4f} s, allowed [{-self.dt}, {(m - 1) * self.dt:.3f}])")

    # --- the problem of one step ----------------------------------------------------------------

    def linearize(self, state: RobotState, plan: Plan) -> Linearization:
        """The QP's data in CoM coordinates (see the module docstring for the time grid)."""
        n, dt, body = self.horizon, self.dt, self.body
        R = quat_to_matrix_floats(state.quaternion)
        rpy = matrix_to_rpy_floats(R)
        cx, cy, cz = self._com_offset
        ox, oy, oz = (r[0] * cx + r[1] * cy + r[2] * cz for r in R)
        wx, wy, wz = (float(v) for v in state.angular_velocity)
        px, py, pz = (float(v) for v in state.position)
        vx, vy, vz = (float(v) for v in state.linear_velocity)
        x0 = np.array((rpy[0], rpy[1], rpy[2], px + ox, py + oy, pz + oz, wx, wy, wz,
                       vx + wy * oz - wz * oy, vy + wz * ox - wx * oz, vz + wx * oy - wy * ox, body.gravity))

        m = plan.contact.shape[0]                # plan steps (>= n)
        ref = np.array(plan.body_reference, dtype=float)
        yaw = ref[:, 2]                          # unwrapped, and the first within pi of the body's yaw
        d = np.diff(yaw)
        if np.abs(d).max() > np.pi:
            yaw[1:] = yaw[0] + np.cumsum(d - TWO_PI * np.round(d / TWO_PI))
        turns = round((rpy[2] - yaw[0]) / TWO_PI)
        if turns:
            yaw += TWO_PI * turns
        offset = (state.t - plan.t0) / dt
        contact = np.asarray(plan.contact, dtype=bool)
        feet = np.asarray(plan.foot_positions, dtype=float)
        if offset != 0.0:
            # Reference rows at t0 + (j+1) dt, read at t + (k+1) dt: fractional row offset + k.
            steps = offset + self._steps
            j0 = np.minimum(np.maximum(np.floor(steps), 0), m - 1).astype(int)
            w = np.minimum(np.maximum(steps - j0, 0.0), 1.0)[:, None]
            ref = ref[j0] * (1.0 - w) + ref[np.minimum(j0 + 1, m - 1)] * w
            j = np.minimum(np.maximum(np.floor(steps + 1e-6), 0), m - 1).astype(int)
            contact, feet = contact[j], feet[j]
        elif m > n:
            ref, contact, feet = ref[:n], contact[:n], feet[:n]
        shift_to_point(ref, ref[:, 0:3], body.com_offset, +1)
        yaw_lin = np.empty(n)
        yaw_lin[0] = rpy[2]
        yaw_lin[1:] = ref[:-1, 2]
        com_lin = np.empty((n, 3))
        com_lin[0] = x0[3:6]
        com_lin[1:] = ref[:-1, 3:6]
        return Linearization(x0, ref, yaw_lin, feet - com_lin[:, None, :], contact, feet)

    # --- solve ----------------------------------------------------------------------------------

    def solve(self, state: RobotState, plan: Plan) -> MpcSolution:
        """Forces over the horizon from the state. Raises MpcInputError on unusable inputs and
        MpcSolveError when OSQP fails with no previous solution to fall back to."""
        t_start = time.perf_counter()
        self.check_inputs(state, plan)
        lin = self.linearize(state, plan)
        offsets = None
        if self.observer is not None:
            if not state.mpc_forces_applied:
                # the driver's commands since the last state did not apply this MPC's forces
                self.observer.forces_not_applied()
            self.observer.update(state.t, lin.x0)
            offsets = self.observer.offsets(lin.yaw, self.dt)
        x0 = lin.x0
        if self.observer is not None:
            # the first force of this solve acts force_delay after the state: plan from the state then
            x0 = self.observer.predict(state.t, lin.x0)
        self.qp.update(x0, lin.reference, lin.yaw, lin.lever_arms, lin.contact, offsets)
        if self._last_good is not None:
            # Start from the last accepted solution, not OSQP's own last iterate: that one may be
            # a failed solve's, and its slack A z no longer fits the new bounds (warm_start
            # recomputes it).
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
            self._last_good = (sol, res.z, res.y)
        else:
            sol = self._fallback(state, plan, lin, res)
        if self.observer is not None:
            self.observer.record(state.t, lin.x0, sol.forces[0], lin.lever_arms[0])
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
        out = states.copy()
        return shift_to_point(out, states[:, 0:3], self.body.com_offset, -1)

    def _fallback(self, state, plan, lin, res: QpResult) -> MpcSolution:
        reason = res.status if (_finite(res.z) and _finite(res.y)) else f"{res.status}, non-finite solution"
        if self._last_good is None:
            raise MpcSolveError(f"OSQP gave '{reason}' with no previous solution to fall back to: "
                                "no forces computed")
        last = self._last_good[0]
        shift = int(math.floor((state.t - last.t) / self.dt + 1e-6))
        if shift >= self.horizon or shift < 0:
            raise MpcSolveError(f"OSQP gave '{reason}' and the last solution ({last.t:.3f} s) does not "
                                f"cover {state.t:.3f} s: no forces computed")
        idx = np.minimum(np.arange(self.horizon) + shift, self.horizon - 1)
        # Never push with a foot the current plan has in the air.
        forces = np.where(lin.contact[:, :, None], last.forces[idx], 0.0)
        self.fallback_count += 1
        return MpcSolution(t=state.t, dt=self.dt, forces=forces, predicted_state=last.predicted_state[idx].copy(),
                           solve_time_ms=res.solve_time_s * 1e3, iterations=res.iterations,
                           status=f"fallback: {reason}", fallback=True, fallback_count=self.fallback_count,
                           plan_t0=plan.t0)
