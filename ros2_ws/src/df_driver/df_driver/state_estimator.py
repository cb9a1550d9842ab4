"""Onboard state estimation of the Go2 at the driver's 2 ms tick, without motion capture.

    estimator = StateEstimator(StateEstimatorParameters(), model)     # model: Pinocchio Go2
    estimator.reset(t, position=p0, quaternion=q0)                    # e.g. the start pose, or None
    estimate = estimator.update(t, imu_quaternion, gyro, accel, q, dq, foot_forces, plan)
    estimator.status  -> EstimatorStatus(level, message, faults)      # ERROR: stand, then damp

- Orientation: the bias-corrected body gyro integrated as a quaternion; roll and pitch are pulled
  towards the IMU's own (gravity-referenced) orientation with time constant `tilt_correction_time`
  (a complementary filter); yaw is the gyro's alone (nothing onboard observes it). Gyro bias: roll
  and pitch rates by the tilt correction's integral over `tilt_bias_time` (Mahony); the yaw rate
  while the robot stands still (four feet loaded, joints and body at rest) by a scalar Kalman
  filter on the gyro's z reading, yaw held meanwhile (a zero angular-rate update); the slow turn
  of a body settling on its planted feet, which that update would take as bias, is measured by
  the feet's kinematics and taken out of the bias and into the yaw (df_driver.still_rotation).
- Base position and velocity: a linear Kalman filter in the world frame (the MIT Cheetah /
  legged_control structure, written here from the equations): state x = [p, v, b, f_FL, f_FR, f_RL,
  f_RR] (21: base position, base velocity, accelerometer bias in the world frame, foot-sphere
  centres), input the IMU's specific force rotated to the world with gravity (and b) removed,
  measurements per foot f_i - p = R r_i(q) (leg kinematics), v = -R (w x r_i + J_i dq_i) + rolling
  (the foot sphere rolls: its centre moves
  with r_foot (w_calf x z)), and on flat ground f_i,z = the ground height at reset + r_foot. A
  foot's measurement standard deviations are divided by its contact trust (trust 0: ignored), its
  anchor's process noise blends from stance to swing with it.
- Stance: trust = force ramp (between `contact_force_low` and `contact_force_high`) x a ramp over
  `trust_ramp_time` after touchdown and before the plan's lift-off; a contact the plan does not
  schedule is trusted `unscheduled_contact_trust` at most. A foot whose velocity measurement fails
  a chi-square gate against the prediction is taken as slipping and ignored that tick (while at
  least one other foot passes), so its stance anchor is re-made once it holds again.
- Faults (EstimatorStatus, levels as the driver's): non-finite or frozen IMU or encoder input,
  velocity covariance or normalised innovation out of bounds, no foot in stance for too long:
  ERROR, latched until reset (the caller stands, then damps). The estimate is never NaN: on a
  non-finite input the last good estimate is returned.

Leg kinematics are df_common.go2_kinematics' closed form (equal to Pinocchio's to 1e-12), the
gravity Pinocchio's. Every tick's arithmetic runs compiled (numba) in df_driver.estimator_kernel,
compiled or loaded from numba's cache when the estimator is built (docs/driver.md, "State
estimation"); this class checks inputs, words the faults and builds the RobotState. No ROS here.
"""

import math
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

from df_common.conventions import NUM_JOINTS, NUM_LEGS, LEG_NAMES
from df_common.go2_kinematics import go2_leg_kinematics
from df_common.rotations import unit_quat_to_matrix_floats
from df_common.types import ERROR, OK, WARN, RobotState
from df_common.validation import check_bool, check_number

from df_driver import estimator_kernel as kernel
from df_driver.still_rotation import PlantedTurn


# The filter is exact per axis: A, H, Q and R do not couple x, y and z (the rotation enters the
# measurements, not H), so the 21-state filter is three 7-state ones [p, v, b, f_FL, f_FR, f_RL, f_RR]
# of one axis each; x and y share H, Q, R and so one covariance and one gain. Group 0: x and y,
# group 1: z (with the foot-height rows). Per group 12 measurement rows: f_i - p (4), v (4), f_i (4).
# The arithmetic of a tick is compiled: df_driver.estimator_kernel.
_F = kernel.F                # first foot column: p, v, b (accelerometer bias), f_1..4
_KNOWN_BIAS_VARIANCE = 1e-12  # [(rad/s)^2] of a gyro bias given to reset (known; still a random walk)


@dataclass
class StateEstimatorParameters:
    """Tunables of StateEstimator; defaults mirrored in config/df_driver.yaml (key state_estimator)."""

    # --- orientation ----------------------------------------------------------------------------
    tilt_correction_time: float = 1.0       # [s] roll/pitch pulled towards the IMU's orientation
    tilt_bias_time: float = 2.0             # [s] roll/pitch rate biases: the tilt correction integrated over this
    initial_gyro_bias_std: float = 0.01     # [rad/s] yaw-rate bias before the first still sample
    gyro_noise: float = 0.004               # [rad/s] white noise of one gyro sample (2 ms)
    gyro_bias_noise: float = 1e-4           # [rad/s/sqrt(s)] random walk of the gyro bias
    max_gyro_bias: float = 0.1              # [rad/s] the learnt bias is clamped to this per axis
    still_gyro_rate: float = 0.05           # [rad/s] "still" (reported): |gyro - bias| below this ...
    still_joint_speed: float = 0.3          # [rad/s] ... and the RMS joint speed below this, four feet loaded
    # --- Kalman filter ----------------------------------------------------------------------------
    acceleration_noise: float = 0.5         # [m/s^2/sqrt(Hz)] process noise of the base velocity
    position_noise: float = 0.002           # [m/sqrt(Hz)] of the base position
    stance_foot_noise: float = 0.002        # [m/sqrt(Hz)] a stance foot's centre (small slips)
    swing_foot_noise: float = 10.0          # [m/sqrt(Hz)] an untrusted foot's centre (free)
    kinematic_position_std: float = 0.005   # [m] f_i - p from the leg kinematics
    kinematic_velocity_std: float = 0.05    # [m/s] base velocity from one stance leg
    foot_height_std: float = 0.005          # [m] stance foot height on flat ground
    use_foot_height: bool = True            # stance feet at the ground height of the reset (flat ground)
    foot_radius: float = 0.022              # [m] the Go2's rubber foot sphere (rolls in stance); 0: point feet
    initial_velocity_std: float = 0.1       # [m/s] at reset
    accel_bias_noise: float = 0.01          # [m/s^2/sqrt(s)] random walk of the accelerometer bias (world frame)
    initial_accel_bias_std: float = 0.2     # [m/s^2] at reset
    # --- stance --------------------------------------------------------------------------------------
    contact_force_low: float = 10.0         # [N] foot force: no trust below ...
    contact_force_high: float = 40.0        # [N] ... full trust above
    trust_ramp_time: float = 0.02           # [s] trust ramps in after touchdown, out before the plan's lift-off
    unscheduled_contact_trust: float = 0.3  # trust of a loaded foot the plan has in swing
    slip_gate: float = 16.27                # chi-square (3 dof, 0.1 %) of a foot's velocity innovation
    # --- faults ----------------------------------------------------------------------------------------
    frozen_input_time: float = 0.05         # [s] bit-identical IMU or encoder readings this long: frozen (0: off)
    max_velocity_std: float = 0.5           # [m/s] velocity covariance bound
    max_position_std: float = 1.0           # [m] position covariance bound
    divergence_nis: float = 30.0            # mean normalised velocity innovation (per axis, low-passed) bound
    divergence_time: float = 0.2            # [s] time constant of that low-pass
    max_flight_time: float = 0.5            # [s] no trusted foot this long: ERROR
    contact_mismatch_time: float = 0.2      # [s] force contact and plan disagree this long: WARN
    max_tick_gap: float = 0.05              # [s] longer gaps between updates: WARN, prediction capped

    def __post_init__(self):
        self.validate()

    def validate(self):
        check_bool("use_foot_height", self.use_foot_height)
        ranges = {
            "tilt_correction_time": (0.01, 1000.0), "tilt_bias_time": (0.01, 1e4),
            "initial_gyro_bias_std": (1e-6, 1.0),
            "gyro_noise": (1e-6, 1.0), "gyro_bias_noise": (0.0, 1.0),
            "max_gyro_bias": (0.0, 1.0), "still_gyro_rate": (0.0, 1.0), "still_joint_speed": (0.0, 10.0),
            "acceleration_noise": (1e-4, 100.0), "position_noise": (1e-6, 1.0),
            "stance_foot_noise": (1e-6, 1.0), "swing_foot_noise": (1e-3, 1000.0),
            "kinematic_position_std": (1e-5, 1.0), "kinematic_velocity_std": (1e-4, 10.0),
            "foot_height_std": (1e-5, 1.0),
            "initial_velocity_std": (1e-4, 10.0),
            "accel_bias_noise": (0.0, 10.0), "initial_accel_bias_std": (0.0, 10.0), "contact_force_low": (0.0, 1000.0),
            "contact_force_high": (0.0, 1000.0), "trust_ramp_time": (0.0, 1.0),
            "unscheduled_contact_trust": (0.0, 1.0), "slip_gate": (0.1, 1e6),
            "frozen_input_time": (0.0, 10.0), "max_velocity_std": (0.0, 100.0),
            "max_position_std": (0.0, 1000.0), "divergence_nis": (1.0, 1e6),
            "divergence_time": (0.002, 100.0), "max_flight_time": (0.0, 100.0),
            "contact_mismatch_time": (0.0, 100.0), "max_tick_gap": (0.001, 10.0),
        }
        open_low = {"tilt_correction_time", "tilt_bias_time", "max_velocity_std", "max_position_std",
                    "max_flight_time", "contact_mismatch_time"}
        for name, (lo, hi) in ranges.items():
            check_number(name, getattr(self, name), lo, hi, lo_open=name in open_low)
            setattr(self, name, float(getattr(self, name)))
        check_number("foot_radius", self.foot_radius, 0.0, 0.1)
        self.foot_radius = float(self.foot_radius)
        if not self.contact_force_high > self.contact_force_low:
            raise ValueError(f"contact_force_high ({self.contact_force_high}) must be above "
                             f"contact_force_low ({self.contact_force_low})")

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class EstimatorStatus:
    level: int              # OK / WARN / ERROR (df_driver.leg_controller)
    message: str            # what happened and what to do; "" when nominal
    faults: tuple = ()      # every active finding, most severe first


_NOMINAL = EstimatorStatus(OK, "")


class StateEstimator:
    """StateEstimator(params, model).update(t, ...) -> RobotState (position, velocity in odom;
    angular velocity expressed in odom), `status`, `reset(...)`."""

    def __init__(self, params: StateEstimatorParameters = None, model=None, history_ticks: int = 0):
        """history_ticks: keep this many past estimates (position, yaw) for absolute_pose's latency.
        Loads (or, without numba's cache, compiles) the tick and runs it once, so that the first
        real update is as fast as any other."""
        self.params = params if params is not None else StateEstimatorParameters()
        self._history = deque(maxlen=history_ticks) if history_ticks > 0 else None
        if model is None:
            from df_common.go2_model import load_pinocchio_model
            model = load_pinocchio_model()
        self.legs = go2_leg_kinematics(model)
        self.gravity = np.array(model.gravity.linear, dtype=float)     # (0, 0, -9.81)
        self._k = kernel.constants(self.params, self.legs, self.gravity)
        self._buf = kernel.new_buffer()
        v = kernel.views(self._buf)
        self._X, self._P, self._quat, self._bias = v["X"], v["P"], v["quat"], v["bias"]
        self._trust, self._slipping, self._s, self._o = v["trust"], v["slipping"], v["s"], v["out"]
        self._omega_world, self._forces, self._rel = v["omega_world"], v["forces"], v["rel"]
        self._planted = PlantedTurn()
        self._onset, self._mismatch, self._state = v["onset"], v["mismatch"], v["state"]
        self._s[kernel.S_YAW_BIAS_VAR] = self.params.initial_gyro_bias_std ** 2
        self._contact = np.zeros(NUM_LEGS, dtype=bool)
        self._no_plan = np.zeros(NUM_LEGS)
        self._tick = kernel.tick
        self._ds = np.arange(kernel.NS)
        self._warm_up()
        self.reset()

    def _warm_up(self):
        """One tick in a scratch buffer: numba loads or compiles `tick` for the argument types of
        every update. Its foot positions and leg velocities are checked against
        df_common.go2_kinematics and df_common.rotations (numba's cache sees edits of
        estimator_kernel.py only, not of the functions it compiles from those files): on a
        mismatch the tick is compiled afresh."""
        imu_q = np.array([0.1, -0.05, 0.2, 0.97])
        q = np.tile([0.1, 0.8, -1.6], NUM_LEGS)
        dq = np.tile([0.3, -0.2, 0.5], NUM_LEGS)
        k = self._k.copy()
        k[kernel.K_FOOT_RADIUS] = 0.0          # point feet: vel = -R J dq (no rolling, no rotation)
        R = np.array(unit_quat_to_matrix_floats((imu_q / np.linalg.norm(imu_q)).tolist()))
        rel, vel = np.empty((NUM_LEGS, 3)), np.empty((NUM_LEGS, 3))
        for i, leg in enumerate(self.legs):
            r, J = leg.foot_position_and_jacobian(q[3 * i:3 * i + 3])
            rel[i], vel[i] = R @ r, -(R @ (np.array(J) @ dq[3 * i:3 * i + 3]))
        for attempt in range(2):
            buf = kernel.new_buffer()
            v = kernel.views(buf)
            v["P"][:, self._ds, self._ds] = 1.0
            v["s"][kernel.S_T] = math.nan
            kernel.tick(0.0, imu_q, np.zeros(3), np.array([0.0, 0.0, 9.81]), q, dq, np.full(NUM_LEGS, 50.0), False,
                        self._no_plan, self._no_plan, k, buf, np.zeros(NUM_LEGS, dtype=bool))
            if np.allclose(v["rel"], rel, rtol=0.0, atol=1e-12) and np.allclose(v["vel"], vel, rtol=0.0, atol=1e-12):
                if hasattr(kernel.tick, "disable_compile"):        # (not when numba is off: NUMBA_DISABLE_JIT)
                    kernel.tick.disable_compile()    # other argument types: TypeError, converted by update
                return
            if attempt == 0:
                kernel.compile_afresh()
        raise RuntimeError("df_driver.estimator_kernel: the compiled leg kinematics differ from "
                           "df_common.go2_kinematics; delete numba's cache (docs/driver.md, 'Compiled tick')")

    # ------------------------------------------------------------------------------------- reset
    def reset(self, t: float = None, position=None, quaternion=None, velocity=None, gyro_bias=None,
              ground_xy=(0.0, 0.0)):
        """Start again. position: the base in odom now (default: at ground_xy, on the ground below the
        robot: the base height from the loaded feet's kinematics); quaternion (x y z w):
        the orientation now (default: the IMU's at the first update, yaw included); velocity (default
        zero); gyro_bias: a known bias (default: keep the learnt one). Foot anchors and the ground
        height are taken from the first update's kinematics. Clears latched faults."""
        p = self.params
        for name, v, n in (("position", position, 3), ("quaternion", quaternion, 4),
                           ("velocity", velocity, 3), ("gyro_bias", gyro_bias, 3)):
            if v is not None and (np.shape(v) != (n,) or not np.all(np.isfinite(v))):
                raise ValueError(f"reset: {name} must be {n} finite numbers, got {v!r}")
        if quaternion is not None and not np.linalg.norm(quaternion) > 0.5:
            raise ValueError(f"reset: quaternion must be a unit quaternion (x y z w), got {quaternion!r}")
        s, X, P = self._s, self._X, self._P
        bias, bias_var = self._bias.copy(), s[kernel.S_YAW_BIAS_VAR]
        self._buf[:] = 0.0
        s[kernel.S_T] = math.nan if t is None else float(t)
        s[kernel.S_HEIGHT_FROM_LEGS] = 1.0 if position is None else 0.0
        if self._history is not None:
            self._history.clear()
        if position is None:
            X[0:2, 0] = ground_xy
        else:
            X[:, 0] = position
        if velocity is not None:
            X[:, 1] = velocity
        P[:, self._ds, self._ds] = 1e-6
        P[:, 1, 1] = p.initial_velocity_std ** 2
        P[:, 2, 2] = p.initial_accel_bias_std ** 2
        if quaternion is not None:
            q = np.asarray(quaternion, dtype=float)
            self._quat[:] = q / np.linalg.norm(q)
            s[kernel.S_HAVE_Q] = 1.0
        if gyro_bias is not None:                                          # a known bias
            self._bias[:] = gyro_bias
            s[kernel.S_YAW_BIAS_VAR] = _KNOWN_BIAS_VARIANCE
        else:                                                              # keep the learnt one
            self._bias[:] = bias
            s[kernel.S_YAW_BIAS_VAR] = bias_var
        for i in (kernel.S_FLIGHT_SINCE, kernel.S_IMU_SINCE, kernel.S_ENC_SINCE):
            s[i] = math.nan
        self._onset[:] = math.nan
        self._mismatch[:] = math.nan
        self._planted.end()                         # a window open at the reset is dropped (no correction)
        self._bias_variance_before = s[kernel.S_YAW_BIAS_VAR]
        self._latched = []            # ERROR findings, kept until reset
        self._latched_kinds = set()
        self._warnings = []
        self._status = _NOMINAL
        self._out = None

    # ------------------------------------------------------------------------------------ status
    @property
    def status(self) -> EstimatorStatus:
        return self._status

    @property
    def contact_trust(self) -> np.ndarray:
        """Per leg, the weight its kinematics got at the last update (0 swing ... 1 stance)."""
        return self._trust.copy()

    @property
    def gyro_bias(self) -> np.ndarray:
        return self._bias.copy()

    @property
    def yaw_rate_bias_std(self) -> float:
        """The standard deviation of the learnt yaw-rate (body z) gyro bias [rad/s]."""
        return math.sqrt(self._s[kernel.S_YAW_BIAS_VAR])

    @property
    def still(self) -> bool:
        """Standing still at the last update (four feet loaded, body and joints at rest)."""
        return bool(self._s[kernel.S_STILL])

    @property
    def slipping(self) -> np.ndarray:
        """Per leg, whether its velocity failed the slip gate at the last update."""
        return self._slipping > 0.5

    @property
    def position_std(self) -> np.ndarray:
        s = np.sqrt(self._P[:, 0, 0])
        return np.array([s[0], s[0], s[1]])

    @property
    def velocity_std(self) -> np.ndarray:
        s = np.sqrt(self._P[:, 1, 1])
        return np.array([s[0], s[0], s[1]])

    @property
    def foot_positions(self) -> np.ndarray:
        """(4, 3) the filter's foot-centre anchors, odom."""
        return self._X[:, _F:].T.copy()

    def _error(self, kind, message):
        """Latch an ERROR of this kind (first wording kept) until reset."""
        if kind not in self._latched_kinds:
            self._latched_kinds.add(kind)
            self._latched.append(message)

    def _publish_status(self):
        if self._latched:
            level = ERROR
            message = self._latched[0] + "; stand, then damp; reset the estimator with the robot still"
        elif self._warnings:
            level, message = WARN, self._warnings[0]
        else:
            self._status = _NOMINAL
            return
        faults = tuple(self._latched) + tuple(self._warnings)
        if (level, message, faults) != (self._status.level, self._status.message, self._status.faults):
            self._status = EstimatorStatus(level, message, faults)

    # ------------------------------------------------------------------------------------ update
    def update(self, t, imu_quaternion, gyro, accel, joint_positions, joint_velocities, foot_forces,
               plan=None) -> RobotState:
        """One tick. imu_quaternion (4, x y z w: the IMU's own orientation, used for roll and
        pitch), gyro (3, body rad/s), accel (3, body specific force, +g up at rest), joint
        positions and velocities (12, JOINT_NAMES order), foot_forces (4, N: the foot sensors'
        normal force), plan (df_common.types.Plan or None: its liftoff_time / touchdown_time give
        the contact schedule). Returns the estimate at t (a new RobotState).

        float64 numpy arrays go to the compiled tick as they are; anything else (lists, read-only
        or strided arrays, other dtypes) is refused by it (numba compiles nothing in the loop) and
        converted here first."""
        t = float(t)
        if plan is not None:
            lift, down = plan.liftoff_time, plan.touchdown_time
        else:
            lift = down = self._no_plan
        args = [imu_quaternion, gyro, accel, joint_positions, joint_velocities, foot_forces, plan is not None,
                lift, down]
        try:
            code = self._tick(t, *args, self._k, self._buf, self._contact)
        except TypeError:
            for j in (0, 1, 2, 3, 4, 5, 7, 8):
                args[j] = np.array(args[j], dtype=float).ravel() if np.ndim(args[j]) == 1 else np.zeros(0)
            code = self._tick(t, *args, self._k, self._buf, self._contact)
        if code != kernel.HELD:
            self._track_still(t)
        if code == kernel.NOMINAL and not self._latched:
            # the common tick: nothing to report
            self._warnings = []
            s = self._state.copy()
            self._out = RobotState(
                t, s[kernel.ST_POSITION], s[kernel.ST_QUATERNION], s[kernel.ST_VELOCITY],
                s[kernel.ST_ANGULAR_VELOCITY], s[kernel.ST_JOINT_POSITIONS], s[kernel.ST_JOINT_VELOCITIES],
                self._contact.copy(), s[kernel.ST_FOOT_FORCES].reshape(NUM_LEGS, 3))
            if self._history is not None:
                self._history.append((t, s[0], s[1], s[2], s[kernel.ST_YAW]))
            if self._status is not _NOMINAL:
                self._publish_status()
            return self._out
        return self._report(t, code)

    def _track_still(self, t):
        """The body's turn while it stood (df_driver.still_rotation): the kernel fused each still
        tick's gyro z reading as bias alone and held the yaw; the feet measure how fast the body
        turned meanwhile, block by block, and the share of the bias those ticks gave, and the yaw
        they held, are corrected by it."""
        s, planted = self._s, self._planted
        variance, still, dt = s[kernel.S_YAW_BIAS_VAR], s[kernel.S_STILL] == 1.0, s[kernel.S_DT]
        f0, f1, f2, f3 = self._forces.tolist()
        if min(f0, f1, f2, f3) >= self.params.contact_force_low:
            before = self._bias_variance_before
            kept = min(variance / before, 1.0) if still and before > 0.0 else 1.0
            self._correct_turn(*planted.add(t, self._rel.tolist(), float(self._o[kernel.O_YAW]), kept,
                                            dt if still else 0.0))
        elif planted.active:
            self._correct_turn(*planted.end())
        self._bias_variance_before = float(variance)

    def _correct_turn(self, bias_correction, turn):
        if bias_correction:
            m = self.params.max_gyro_bias
            self._bias[2] = min(max(self._bias[2] - bias_correction, -m), m)
        if turn:
            # the orientation turned about the world's vertical: q <- q_z(turn) q (x y z w)
            x, y, z, w = self._quat.tolist()
            sz, cz = math.sin(0.5 * turn), math.cos(0.5 * turn)
            self._quat[:] = (cz * x - sz * y, cz * y + sz * x, cz * z + sz * w, cz * w - sz * z)

    def _report(self, t, code) -> RobotState:
        """A tick with something to say: the kernel's flags and figures worded as warnings and
        latched errors, the estimate held where nothing was integrated."""
        p = self.params
        self._warnings = []
        (bad, imu_frozen, enc_frozen, force_nan, repeat, gap, late, _still, _any_trusted, vstd, pstd, x_sum,
         flight, _yaw) = self._o[:kernel.O_YAW + 1].tolist()
        if bad:
            bad = int(bad)
            if bad & 4:
                self._error("input", "malformed estimator input (shapes: quaternion 4, gyro 3, accel 3, joints 12, "
                            "forces 4, plan times 4)")
            if bad & 1:
                self._error("imu", "IMU reading is not finite (or a zero quaternion): estimate held")
            if bad & 2:
                self._error("encoder", "joint encoder reading is not finite: estimate held")
            return self._finish(t, False)
        for kind, frozen in (("IMU", imu_frozen), ("joint encoder", enc_frozen)):
            if frozen >= 0.0:
                self._error(kind + " frozen", f"{kind} reading frozen for {frozen:.3f} s "
                            f"(max {p.frozen_input_time:.3f})")
        if force_nan:
            self._warnings.append("foot force reading is not finite: taken as no load")
        if repeat:
            return self._finish(t, False, repeat=True)
        if gap >= 0.0:
            self._warnings.append(f"{gap:.3f} s since the last estimator update (max {p.max_tick_gap:.3f}): "
                                  "prediction capped")
        if late:
            legs = ", ".join(name for i, name in enumerate(LEG_NAMES) if int(late) >> i & 1)
            self._warnings.append(f"foot contacts disagree with the plan for {legs} "
                                  f"for more than {p.contact_mismatch_time:.2f} s")
        self._check_bounds(vstd, pstd, x_sum, flight)
        if self._history is not None and not self._latched:
            self._history.append((t, *self._state[0:3].tolist(), self._state[kernel.ST_YAW]))
        return self._finish(t, code != kernel.HELD)

    def absolute_pose(self, t, position, quaternion, position_std: float, yaw_gain: float) -> bool:
        """Fuse an absolute measurement of the base (motion capture) taken at time t (in the past:
        its latency): position as a Kalman measurement of p with `position_std` per axis, yaw pulled
        towards it by `yaw_gain` of the error. Both innovations are taken against the estimate at t
        (from the history kept with history_ticks), applied to the estimate now. False (nothing
        done) before the first update, on a non-finite sample, or without history of t."""
        if not self._s[kernel.S_INITIALISED] or self._latched:
            return False
        pos = np.asarray(position, dtype=float)
        quat = np.asarray(quaternion, dtype=float)
        if pos.shape != (3,) or quat.shape != (4,) or not (np.isfinite(pos).all() and np.isfinite(quat).all()):
            return False
        past = None
        for entry in reversed(self._history or ()):
            if entry[0] <= t + 1e-9:
                past = entry
                break
        if past is None:
            return False
        _, px, py, pz, past_yaw = past
        X, P = self._X, self._P
        r = position_std * position_std
        for g, rows, innovations in ((0, (0, 1), (pos[0] - px, pos[1] - py)), (1, (2,), (pos[2] - pz,))):
            Pg = P[g]
            gain = Pg[:, 0] / (Pg[0, 0] + r)
            for row, e in zip(rows, innovations):
                X[row] += gain * e
            Pg -= np.outer(gain, Pg[0])
            Pg += Pg.T.copy()
            Pg *= 0.5
        x, y, z, w = (float(c) for c in quat / np.linalg.norm(quat))
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        d = yaw_gain * ((yaw - past_yaw + math.pi) % (2.0 * math.pi) - math.pi)
        if d != 0.0:
            cz, sz = math.cos(0.5 * d), math.sin(0.5 * d)
            x, y, z, w = self._quat.tolist()            # q <- rotation about world z by d, then q
            self._quat[:] = (cz * x - sz * y, cz * y + sz * x, cz * z + sz * w, cz * w - sz * z)
        return True

    # --------------------------------------------------------------------------------- pieces
    def _check_bounds(self, vstd, pstd, x_sum, flight):
        """The tick's figures (estimator_kernel) against their bounds: latched ERRORs."""
        p = self.params
        if not (math.isfinite(vstd) and math.isfinite(pstd) and math.isfinite(x_sum)):
            self._error("nan", "estimate became non-finite: held at the last good one")
        if vstd > p.max_velocity_std:
            self._error("velocity std", f"velocity uncertainty {vstd:.2f} m/s > {p.max_velocity_std:.2f}: "
                        "estimate diverging")
        if pstd > p.max_position_std:
            self._error("position std", f"position uncertainty {pstd:.2f} m > {p.max_position_std:.2f}: "
                        "estimate diverging")
        nis = self._s[kernel.S_NIS]
        if nis > p.divergence_nis:
            self._error("innovation", f"leg kinematics disagree with the IMU (normalised innovation "
                        f"{nis:.1f} > {p.divergence_nis:.1f}): estimate diverging")
        if flight >= 0.0:
            self._error("flight", f"no foot in stance for {flight:.2f} s "
                        f"(max {p.max_flight_time:.2f}): position and velocity unobserved")

    def _finish(self, t, integrated, repeat=False):
        """The estimate as a RobotState: the new one if it is finite, else the last good one."""
        X = self._X
        good = (integrated and self._s[kernel.S_INITIALISED] and "nan" not in self._latched_kinds
                and np.isfinite(self._quat).all())
        if good and not repeat:
            st = self._state.copy()
            self._out = RobotState(
                t, st[kernel.ST_POSITION], st[kernel.ST_QUATERNION], st[kernel.ST_VELOCITY],
                st[kernel.ST_ANGULAR_VELOCITY], st[kernel.ST_JOINT_POSITIONS], st[kernel.ST_JOINT_VELOCITIES],
                self._contact.copy(), st[kernel.ST_FOOT_FORCES].reshape(NUM_LEGS, 3))
        elif self._out is None:
            position = X[:, 0].copy() if np.isfinite(X[:, 0]).all() else np.zeros(3)
            have_q = self._s[kernel.S_HAVE_Q] and np.isfinite(self._quat).all()
            self._out = RobotState(t=t, position=position,
                                   quaternion=self._quat.copy() if have_q else np.array([0.0, 0.0, 0.0, 1.0]),
                                   linear_velocity=np.zeros(3), angular_velocity=np.zeros(3),
                                   joint_positions=np.zeros(NUM_JOINTS), joint_velocities=np.zeros(NUM_JOINTS))
        self._publish_status()
        return self._out
