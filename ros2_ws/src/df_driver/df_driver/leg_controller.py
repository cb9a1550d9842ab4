"""The leg controller: one LegCommand per robot state, at the state rate (500 Hz).

Walking, per leg (Quad-SDK's robot driver; docs/driver.md):
- stance: tau = -J^T f + h_leg with f the MPC's ground force on the foot (world frame, forces[k] for
  the solution's step k = floor((t - t_mpc) / dt), 0 when fresh). The ground pushes the foot with f,
  so the leg must push the ground with -f: the joint torque that makes the foot exert a force F on
  the environment is J^T F. h_leg are the leg rows of Pinocchio's nonlinear effects (gravity,
  Coriolis) at the measured state. A low-gain joint PD holds the current configuration with the
  joint velocity that keeps the foot still under the measured base motion.
- swing: df_common.swing.swing_point in the world frame, taken relative to the measured base pose
  and twist, to joint targets by closed-form IK; joint PD gains diag(J^T K J) equivalent to the
  Cartesian gains; feed-forward h_leg + M_leg qdd_des (inverse dynamics of the leg).
Everything commanded is clamped to the URDF's effort, velocity and position limits and is finite.
"""

import math
from dataclasses import dataclass

import numpy as np

from df_common.conventions import NUM_JOINTS, NUM_LEGS
from df_common.go2_kinematics import go2_leg_kinematics, solve3
from df_common.go2_model import load_pinocchio_model, standing_configuration
from df_common.rotations import transpose_times_floats
from df_common.types import (ERROR, MODE_DAMPING, MODE_NAMES, MODE_PASSIVE, MODE_SIT_DOWN, MODE_STAND,
                             MODE_STAND_UP, MODE_WALK, LegCommand, MpcSolution, OK, Plan, RobotState,
                             WARN, robot_state_problem)

from df_driver.modes import ModeRequests, PoseRamp, parse_mode
from df_driver.parameters import DriverParameters
from df_driver.swing_tracking import STANCE, PlanSwings, SwingTracker
from df_driver.whole_body import WholeBodyModel



@dataclass
class DriverStatus:
    mode: int                 # effective mode of the last command
    requested: int            # requested mode
    reason: str               # why the effective mode differs, or what it waits for; "" nominal
    level: int                # OK / WARN / ERROR
    plan_age: float           # [s] at the last tick, nan without a plan
    forces_age: float         # [s]
    swing_legs: tuple         # legs following a swing (or reaching down late) at the last tick

    @property
    def mode_name(self):
        return MODE_NAMES.get(self.mode, str(self.mode))


class LegController:
    """LegController(params, model).step(state, plan, solution) -> LegCommand, solution the MPC's
    MpcSolution (its forces over the horizon)."""

    def __init__(self, params: DriverParameters = None, model=None):
        self.params = params if params is not None else DriverParameters()
        p = self.params
        model = model if model is not None else load_pinocchio_model()
        self.body = WholeBodyModel(model)
        self.legs = go2_leg_kinematics(model)
        self.lower = self.body.lower
        self.upper = self.body.upper
        self.effort_limit = self.body.effort_limit
        self.velocity_limit = self.body.velocity_limit
        self._neg_velocity_limit = -self.velocity_limit
        self._neg_effort_limit = -self.effort_limit
        self.standing_pose = standing_configuration(model)[7:].copy()
        lying = self.standing_pose.copy()
        lying[1::3] = p.lying_thigh
        lying[2::3] = p.lying_calf
        for k, name in ((1, "lying_thigh"), (2, "lying_calf")):
            lo, hi = self.lower[k::3].max(), self.upper[k::3].min()
            if not lo <= lying[k] <= hi:
                raise ValueError(f"{name} must be within the URDF limits of every leg [{lo:.4f}, {hi:.4f}], "
                                 f"got {lying[k]}")
        self.lying_pose = lying
        self.stand_kp = np.tile(p.stand_kp, NUM_LEGS)
        self.stand_kd = np.tile(p.stand_kd, NUM_LEGS)
        self.stance_kp = np.tile(p.stance_kp, NUM_LEGS)
        self.stance_kd = np.tile(p.stance_kd, NUM_LEGS)
        self.damping_kd = np.full(NUM_JOINTS, p.damping_kd)
        start = parse_mode(p.start_mode)
        self.modes = ModeRequests(start, p.auto_walk)
        self.swing = [SwingTracker(p.early_touchdown_phase, p.late_touchdown_rate,
                                   p.late_touchdown_max_depth, p.use_foot_contacts, p.touchdown_contact_ticks)
                      for _ in range(NUM_LEGS)]
        self._ramp = None            # PoseRamp of stand-up, sit-down or the return to standing
        self._last_t = None
        self._last_q_raw = self.standing_pose.copy()   # last finite measured joints (unclipped)
        self._effective = MODE_PASSIVE
        self._reason = ""
        self._level = OK
        self._plan_age = math.nan
        self._forces_age = math.nan
        self._swing_legs = ()
        self._latched_fault = ""
        self._fault_since = None     # state time the state source's fault began
        self._checked_plan = None
        self._checked_plan_problem = ""
        self._walked_since_stand = False
        self._forces_now = None
        self._forces_checked = None
        self._swings_of = None
        self._forces_validated = None
        self._forces_invalid = ""
        self._swings = None

    # --- public --------------------------------------------------------------------------------
    def request_mode(self, name_or_int):
        """(accepted, message). Takes effect at the next step()."""
        ok, message = self.modes.request(name_or_int)
        if ok and self.modes.requested != MODE_DAMPING:
            self._latched_fault = ""
        return ok, message

    @property
    def status(self) -> DriverStatus:
        return DriverStatus(self._effective, self.modes.requested, self._reason, self._level,
                            self._plan_age, self._forces_age, self._swing_legs)

    def step(self, state: RobotState, plan: Plan = None, solution: MpcSolution = None,
             state_fault: str = "") -> LegCommand:
        """state_fault: why the state is not to be walked on (df_driver.state_source: the estimator
        at ERROR; its state is the last good estimate): stand for fault_stand_time, then damp."""
        try:
            cmd = self._step(state, plan, solution, state_fault)
        except Exception as e:  # a bug or malformed input must never leave the robot uncommanded
            self.modes.request("damping")
            self._latched_fault = f"driver error ({type(e).__name__}: {e}): damping; request stand_up to recover"
            cmd = self._damping_command(self._safe_time(state))
            self._set_reason(self._latched_fault, ERROR)
        if not _command_finite(cmd):
            self.modes.request("damping")
            self._latched_fault = "non-finite command computed: damping; request stand_up to recover"
            cmd = self._damping_command(self._safe_time(state))
            self._set_reason(self._latched_fault, ERROR)
        self._effective = cmd.mode
        checked = self._forces_checked
        if (self._forces_now is not None and checked is not None and checked[0] is solution
                and checked[1] == cmd.t and cmd.mode not in (MODE_DAMPING, MODE_PASSIVE)):
            cmd.forces_t = solution.t
        return cmd

    # --- the tick --------------------------------------------------------------------------------
    def _step(self, state, plan, solution, state_fault=""):
        problem = robot_state_problem(state)
        if problem:
            return self._latch_damping(problem, self._safe_time(state))
        t = float(state.t)
        self._note_tick(t, state, plan, solution)
        modes = self.modes
        if state_fault:
            if modes.requested not in (MODE_PASSIVE, MODE_DAMPING):
                return self._state_fault(state, t, state_fault)
            self._latched_fault = self._latched_fault or f"{state_fault}: damping; request stand_up to recover"
        else:
            self._fault_since = None
        if modes.changed:
            modes.changed = False
            self._enter(modes.requested, t)
        req = modes.requested
        if req == MODE_PASSIVE:
            self._set_reason(self._latched_fault, ERROR if self._latched_fault else OK)
            return LegCommand(t=t, position=self._last_q.copy(), mode=MODE_PASSIVE)
        if req == MODE_DAMPING:
            self._set_reason(self._latched_fault, ERROR if self._latched_fault else OK)
            return self._damping_command(t)
        if req == MODE_STAND_UP:
            self._ramp.restart_if_before(t)
            if self._ramp.done(t):
                modes.stand_up_completed()
                req = modes.requested
            else:
                self._set_reason("", OK)
                return self._pose_command(state, MODE_STAND_UP, solution, weight_share=None)
        if req == MODE_SIT_DOWN:
            self._ramp.restart_if_before(t)
            self._set_reason("", OK)
            s = self._ramp.progress(t)
            return self._pose_command(state, MODE_SIT_DOWN, None, weight_share=1.0 - s)
        if req == MODE_STAND:
            self._set_reason("", OK)
            return self._stand(state, solution)
        return self._walk_or_hold_stand(state, plan, solution, t)

    def _latch_damping(self, problem, t):
        """Damping, latched with the reason until a stand-up is requested."""
        self.modes.request("damping")
        self._latched_fault = f"{problem}: damping; request stand_up to recover"
        self._set_reason(self._latched_fault, ERROR)
        return self._damping_command(t)

    def _note_tick(self, t, state, plan, solution):
        """What the tick records before choosing a command: a reset when time went back, the
        joints, the ages of the plan and the forces."""
        q = np.asarray(state.joint_positions, dtype=float)
        if self._last_t is not None and t < self._last_t - 1e-9:
            self._time_went_back(t)
        self._last_t = t
        self._last_q_raw = q.copy()
        self._plan_age = t - plan.t0 if plan is not None else math.nan
        self._forces_age = t - solution.t if solution is not None else math.nan
        self._swing_legs = ()

    def _walk_or_hold_stand(self, state, plan, solution, t):
        """Walk with fresh plan and forces; without them hold the standing pose (or, with
        stale_fallback damping after walking, damp)."""
        problem = self._walk_problem(plan, solution, t)
        if problem:
            if self.params.stale_fallback == "damping" and self._walked_since_stand:
                return self._latch_damping(problem, t)
            if self._effective == MODE_WALK or self._ramp is None:
                # walking stopped: back to the standing pose from wherever the legs are
                self._start_ramp(t, self.standing_pose, self.params.stand_transition_duration)
            # waiting for the first plan after a walk request is normal; losing it while walking is not
            level = WARN if self._walked_since_stand else OK
            self._set_reason(f"{problem}: holding stand", level)
            return self._stand(state, solution)
        self._walked_since_stand = True
        self._set_reason("", OK)
        return self._walk(state, plan, solution)

    def _state_fault(self, state, t, fault):
        """Stand (from wherever the legs are, no MPC forces) for fault_stand_time, then damp."""
        p = self.params
        if self._fault_since is None:
            self._fault_since = t
            self._start_ramp(t, self.standing_pose, p.stand_transition_duration)
            for s in self.swing:
                s.reset()
        if t - self._fault_since >= p.fault_stand_time:
            self.modes.request("damping")
            self.modes.changed = False
            self._ramp = None
            self._latched_fault = f"{fault}: damping; request stand_up to recover"
            self._set_reason(self._latched_fault, ERROR)
            return self._damping_command(t)
        self._set_reason(f"{fault}: standing for {p.fault_stand_time:.1f} s, then damping", ERROR)
        return self._stand(state, None)

    def _enter(self, mode, t):
        """Initialise a newly requested mode from the current pose."""
        p = self.params
        self._walked_since_stand = False
        if mode == MODE_STAND_UP:
            self._start_ramp(t, self.standing_pose, p.stand_up_duration,
                             gain_start=p.ramp_initial_gain_fraction,
                             gain_time=p.ramp_gain_fraction_of_duration * p.stand_up_duration)
        elif mode == MODE_SIT_DOWN:
            self._start_ramp(t, self.lying_pose, p.sit_down_duration)
        elif mode in (MODE_STAND, MODE_WALK):
            self._start_ramp(t, self.standing_pose, p.stand_transition_duration)
        else:
            self._ramp = None
        for s in self.swing:
            s.reset()

    def _start_ramp(self, t, goal, duration, gain_start=1.0, gain_time=None):
        self._ramp = PoseRamp(self._last_q, goal, t, duration, gain_start, gain_time)

    def _time_went_back(self, t):
        for s in self.swing:
            s.reset()
        if self._ramp is not None:
            self._ramp.restart_if_before(t)

    # --- commands --------------------------------------------------------------------------------
    @property
    def _last_q(self):
        """The last finite measured joint positions, within the joint limits."""
        return np.minimum(np.maximum(self._last_q_raw, self.lower), self.upper)

    def _damping_command(self, t):
        return LegCommand(t=t, position=self._last_q.copy(), kd=self.damping_kd.copy(), mode=MODE_DAMPING)

    def _stand(self, state, solution):
        return self._pose_command(state, MODE_STAND, solution, weight_share=1.0)

    def _pose_command(self, state, mode, solution, weight_share):
        """PD to the ramp's (or the standing pose's) targets, legs' h(q, v) and a weight
        feed-forward: the MPC's forces when fresh, else the body weight spread over the feet."""
        t = state.t
        if self._ramp is not None:
            position, velocity, g = self._ramp.sample(t)
        else:
            position, velocity, g = self.standing_pose.copy(), np.zeros(NUM_JOINTS), 1.0
        if weight_share is None:
            weight_share = g
        body = self.body
        body.update(state, need_feet=True)
        torque = np.array(body.leg_torques())
        f = self._fresh_forces(solution, t) if mode == MODE_STAND else None
        if f is not None:
            for leg in range(NUM_LEGS):
                i = 3 * leg
                torque[i:i + 3] -= body.leg_jacobian(leg).T @ f[leg]
        elif self.params.stand_weight_feedforward and weight_share > 0.0:
            fz = self._weight_distribution() * weight_share
            for leg in range(NUM_LEGS):
                i = 3 * leg
                torque[i:i + 3] -= body.leg_jacobian(leg)[2] * fz[leg]
        kp = self.stand_kp * g
        return self._finish(LegCommand(t=t, position=position, velocity=velocity, kp=kp,
                                       kd=self.stand_kd.copy(), torque=torque, mode=mode))

    def _weight_distribution(self):
        """Vertical foot forces carrying m g with no moment about the CoM (least norm, >= 0)."""
        body = self.body
        d = body.foot_positions[:, :2] - body.com[:2]
        A = np.vstack([np.ones(NUM_LEGS), d[:, 0], d[:, 1]])
        b = np.array([body.total_mass * body.gravity, 0.0, 0.0])
        try:
            fz = A.T @ np.linalg.solve(A @ A.T, b)
        except np.linalg.LinAlgError:
            fz = np.full(NUM_LEGS, b[0] / NUM_LEGS)
        fz = np.clip(fz, 0.0, None)
        total = fz.sum()
        if not total > 0.0 or not np.all(np.isfinite(fz)):
            return np.full(NUM_LEGS, b[0] / NUM_LEGS)
        return fz * (b[0] / total)

    def _walk(self, state, plan, solution):
        """Walking: each leg in stance or swing by the plan and its contact (module docstring)."""
        t = state.t
        body = self.body
        body.update(state)
        f_now = self._fresh_forces(solution, t)
        f_now = f_now.tolist() if f_now is not None else None
        q = state.joint_positions.tolist()
        contact = state.foot_contact.tolist()
        position = list(q)
        velocity = [0.0] * NUM_JOINTS
        accel = [0.0] * NUM_JOINTS
        kp = list(self.params.stance_kp) * NUM_LEGS
        kd = list(self.params.stance_kd) * NUM_LEGS
        force_torque = [0.0] * NUM_JOINTS
        swings = self._plan_swings(plan)
        swing_legs = []
        stance_legs = []
        unreachable = []
        for leg in range(NUM_LEGS):
            phase = self.swing[leg].phase(swings, leg, t, bool(contact[leg]))
            if phase == STANCE:
                stance_legs.append(leg)
                self._stance_leg(leg, f_now, force_torque, velocity)
            else:
                swing_legs.append(leg)
                if not self._swing_leg(leg, phase, state, q, position, velocity, kp, kd, accel):
                    unreachable.append(leg)
        torque = self._leg_torques(accel, stance_legs, force_torque)
        self._swing_legs = tuple(swing_legs)
        if unreachable:
            names = ", ".join(self.legs[k].geometry.name for k in sorted(unreachable))
            self._set_reason(f"swing target out of reach for {names}: clamped to the reach and limits",
                             WARN)
        x = np.array(position + velocity + kp + kd + torque)     # one buffer, five views
        return self._finish(LegCommand(t=t, position=x[0:12], velocity=x[12:24], kp=x[24:36], kd=x[36:48],
                                       torque=x[48:60], mode=MODE_WALK))

    def _stance_leg(self, leg, f_now, force_torque, velocity):
        """A stance leg: tau = -J^T f (the leg pushes the ground with -f), and the joint velocity
        that keeps the foot still while the base moves."""
        body = self.body
        i = 3 * leg
        J = body.leg_jacobians[leg]          # world frame, rows x y z, columns hip thigh calf
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = J
        if f_now is not None:
            f0, f1, f2 = f_now[leg]
            force_torque[i] = -(j00 * f0 + j10 * f1 + j20 * f2)
            force_torque[i + 1] = -(j01 * f0 + j11 * f1 + j21 * f2)
            force_torque[i + 2] = -(j02 * f0 + j12 * f1 + j22 * f2)
        vbx, vby, vbz = body.foot_velocity_from_base(leg)
        velocity[i:i + 3] = solve3(J, (-vbx, -vby, -vbz), self.params.velocity_damping)

    def _swing_leg(self, leg, phase, state, q, position, velocity, kp, kd, accel) -> bool:
        """A swing leg: joint targets by inverse kinematics of the swing target relative to the
        measured base, joint gains equivalent to the Cartesian ones, and the inertial feed-forward
        acceleration. False when the target was out of reach (clamped)."""
        p = self.params
        body = self.body
        i = 3 * leg
        R = body.rotation
        kin = self.legs[leg]
        lam = p.velocity_damping
        bx, by, bz = state.position.tolist()
        vx, vy, vz = state.linear_velocity.tolist()
        wx, wy, wz = state.angular_velocity.tolist()
        (px, py, pz), (ux, uy, uz), acc = self.swing[leg].target(phase, state.t)
        # target relative to the measured base: position and velocity in the base frame
        rx, ry, rz = px - bx, py - by, pz - bz
        dx = ux - vx - (wy * rz - wz * ry)
        dy = uy - vy - (wz * rx - wx * rz)
        dz = uz - vz - (wx * ry - wy * rx)
        p_b = transpose_times_floats(R, (rx, ry, rz))
        v_b = transpose_times_floats(R, (dx, dy, dz))
        q_des, ok = kin.inverse(p_b, q[i:i + 3])
        _, Jd = kin.foot_position_and_jacobian(q_des)
        position[i:i + 3] = q_des
        velocity[i:i + 3] = solve3(Jd, v_b, lam)
        # joint gains equivalent to the Cartesian ones: diag(J^T K J) = K |column|^2
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = body.leg_jacobians[leg]
        n0 = j00 * j00 + j10 * j10 + j20 * j20
        n1 = j01 * j01 + j11 * j11 + j21 * j21
        n2 = j02 * j02 + j12 * j12 + j22 * j22
        skp, skd = p.swing_cartesian_kp, p.swing_cartesian_kd
        kp_max, kd_max = p.swing_joint_kp_max, p.swing_joint_kd_max
        kp[i:i + 3] = (min(skp * n0, kp_max), min(skp * n1, kp_max), min(skp * n2, kp_max))
        kd[i:i + 3] = (min(skd * n0, kd_max), min(skd * n1, kd_max), min(skd * n2, kd_max))
        if p.swing_inertial_feedforward and acc is not None:
            accel[i:i + 3] = solve3(Jd, transpose_times_floats(R, acc), lam)
        return ok

    def _leg_torques(self, accel, stance_legs, force_torque):
        """Inverse dynamics: swing legs M qdd_des + h, stance legs h (qdd 0), then -J^T f on the
        stance legs (or -J^T f alone without stance_nonlinear_effects)."""
        torque = self.body.leg_torques(accel)
        if self.params.stance_nonlinear_effects:
            for leg in stance_legs:
                i = 3 * leg
                torque[i] += force_torque[i]
                torque[i + 1] += force_torque[i + 1]
                torque[i + 2] += force_torque[i + 2]
        else:
            for leg in stance_legs:
                i = 3 * leg
                torque[i:i + 3] = force_torque[i:i + 3]
        return torque

    def _plan_swings(self, plan):
        """The plan's swing data as plain values, converted once per plan."""
        if self._swings_of is not plan:
            self._swings_of = plan
            self._swings = PlanSwings.from_plan(plan)
        return self._swings

    def _finish(self, cmd):
        """Clamp to the URDF limits."""
        mx, mn = np.maximum, np.minimum
        mn(mx(cmd.position, self.lower, out=cmd.position), self.upper, out=cmd.position)
        mn(mx(cmd.velocity, self._neg_velocity_limit, out=cmd.velocity), self.velocity_limit, out=cmd.velocity)
        mn(mx(cmd.torque, self._neg_effort_limit, out=cmd.torque), self.effort_limit, out=cmd.torque)
        return cmd

    # --- inputs ----------------------------------------------------------------------------------
    def _fresh_forces(self, solution, t):
        """The (4, 3) forces to apply now, or None when absent, stale or malformed (checked once
        per tick)."""
        checked = self._forces_checked
        if checked is None or checked[0] is not solution or checked[1] != t:
            self._forces_problem(solution, t)
        return self._forces_now

    def _forces_problem(self, solution, t):
        self._forces_now = None
        self._forces_checked = (solution, t)
        p = self.params
        if solution is None:
            return "no MPC forces yet"
        age = t - solution.t
        problem = _age_problem("MPC forces", "are", age, p.forces_max_age, p.future_tolerance)
        if problem:
            return problem
        if solution is not self._forces_validated:      # shape and finiteness once per solution
            self._forces_validated = solution
            self._forces_invalid = _forces_malformed(solution)
        if self._forces_invalid:
            return self._forces_invalid
        fa = solution.forces
        k = 0
        if solution.dt > 0:
            k = min(max(int(math.floor(age / solution.dt)), 0), fa.shape[0] - 1)
        self._forces_now = fa[k]
        return ""

    def _walk_problem(self, plan, solution, t):
        p = self.params
        if plan is None:
            return "no plan yet"
        if not plan.valid:
            return f"plan not valid ({plan.status or 'no reason given'})"
        problem = _age_problem("plan", "is", t - plan.t0, p.plan_max_age, p.future_tolerance)
        if problem:
            return problem
        if plan is not self._checked_plan:
            self._checked_plan = plan
            self._checked_plan_problem = _plan_problem(plan)
        if self._checked_plan_problem:
            return self._checked_plan_problem
        return self._forces_problem(solution, t)

    def _set_reason(self, reason, level):
        if reason != self._reason or level != self._level:
            self._reason, self._level = reason, level

    def _safe_time(self, state):
        t = getattr(state, "t", None)
        try:
            t = float(t)
        except (TypeError, ValueError):
            t = math.nan
        if math.isfinite(t):
            return t
        return self._last_t if self._last_t is not None else 0.0


def _command_finite(cmd) -> bool:
    # a NaN or inf anywhere makes the dot product non-finite (commands are far below overflow)
    x = np.concatenate((cmd.position, cmd.velocity, cmd.kp, cmd.kd, cmd.torque))
    return math.isfinite(float(x @ x)) and math.isfinite(cmd.t)


def _age_problem(what, verb, age, max_age, future_tolerance) -> str:
    """Why an input of this age is not usable ("" if it is): a non-finite stamp, older than
    max_age, or stamped more than future_tolerance ahead of the state."""
    if not math.isfinite(age):
        return f"{what} stamp non-finite"
    if age > max_age:
        return f"{what} {verb} {age:.2f} s old (max {max_age:.2f})"
    if age < -future_tolerance:
        return f"{what} {verb} stamped {-age:.3f} s in the future"
    return ""


def _forces_malformed(solution) -> str:
    fa = solution.forces
    if not isinstance(fa, np.ndarray) or fa.ndim != 3 or fa.shape[1:] != (NUM_LEGS, 3) or fa.shape[0] < 1:
        return f"MPC forces malformed (shape {np.shape(fa)}, expected (N, 4, 3))"
    if not np.isfinite(fa).all():
        return "MPC forces non-finite"
    try:
        dt = float(solution.dt)
    except (TypeError, ValueError):
        return "MPC forces malformed (dt is not a number)"
    if not math.isfinite(dt):
        return "MPC forces malformed (dt non-finite)"
    return ""


def _plan_problem(plan) -> str:
    """Shape and finiteness of the plan's swing data (checked once per plan)."""
    try:
        for name, shape in (("liftoff_time", (NUM_LEGS,)), ("touchdown_time", (NUM_LEGS,)),
                            ("liftoff_position", (NUM_LEGS, 3)), ("foothold", (NUM_LEGS, 3))):
            a = np.asarray(getattr(plan, name), dtype=float)
            if a.shape != shape:
                return f"plan malformed ({name} has shape {a.shape}, expected {shape})"
            if name.endswith("_time"):
                # +inf: no swing within the horizon (a standing gait); NaN and -inf are errors
                if np.isnan(a).any() or (a == -np.inf).any():
                    return f"plan has non-finite {name}"
            elif not np.isfinite(a).all():
                return f"plan has non-finite {name}"
        lo = np.asarray(plan.liftoff_time, dtype=float)
        td = np.asarray(plan.touchdown_time, dtype=float)
        if (td < lo).any() or (np.isfinite(lo) & ~np.isfinite(td)).any():
            return "plan malformed (a swing ends before it starts, or never)"
        if not math.isfinite(float(plan.swing_apex_height)):
            return "plan has non-finite swing_apex_height"
    except (TypeError, ValueError, AttributeError) as e:
        return f"plan malformed ({e})"
    return ""
