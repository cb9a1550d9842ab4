"""The Go2 bridge without ROS: LowState -> measured state in stack order, LegCommand -> LowCmd,
and the safety rules between them.

Safety, in the order they apply (docs/hardware.md has the operator's view):
1. Nothing is sent before the first valid LowState has arrived AND a stand-up has been requested
   (a LegCommand with mode MODE_STAND_UP from the driver, i.e. /driver/set_mode "stand_up").
   Until then the bridge is silent: it never commands a robot it has not heard from, and sends
   no zero-gain "passive" frames either (the Go2 then keeps whatever its own firmware does).
2. Armed, it forwards leg commands with: gains ramped from 0 over `gain_ramp_time` (also the
   feed-forward torque), position targets clamped inside the URDF joint limits (minus a margin)
   and moved at most at the URDF velocity limit (x `position_rate_scale`), velocity targets
   clamped to the URDF velocity limits, feed-forward torques to the URDF effort limits, kp and kd
   to [0, kp_max] and [0, kd_max].
3. Watchdog: no valid leg command for `watchdog_timeout` (50 ms), or no LowState for
   `state_timeout` -> damping (kp 0, kd `damping_kd`, no torque) on every motor. With
   `watchdog_latch` the damping holds until a new stand-up is requested; else it ends with the
   next valid leg command.
4. Soft e-stop (`e_stop()`): damping, latched until the bridge is restarted. Before the link ever
   sent a command it stays silent instead (and can no longer arm): damping frames would take
   control of a robot the stack never commanded, from whatever holds it now.
Non-finite or mis-sized leg commands and LowStates with a bad CRC or non-finite values are
ignored and counted.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from df_common.conventions import NUM_JOINTS
from df_common.rotations import is_rotation_quaternion
from df_common.types import MODE_STAND_UP, LegCommand
from df_common.validation import all_finite, check_bool, check_number
from df_go2 import motor_order
from df_go2.codec import DecodeError, low_state_codec
from df_go2.crc import SampleCrc
from df_go2.layout import LOW_STATE
from df_go2.dds import DdsParameters
from df_go2.frames import LowCmdWriter

# Bridge states (BridgeStatus.state).
WAITING_FOR_STATE = "waiting_for_state"
WAITING_FOR_STAND_UP = "waiting_for_stand_up"
ACTIVE = "active"
DAMPING = "damping"
E_STOP = "e_stop"


@dataclass(frozen=True)
class BridgeParameters:
    dds: DdsParameters = field(default_factory=DdsParameters)
    rate_hz: float = 500.0                  # LowCmd rate [Hz]
    state_rate_hz: float = 50.0             # /joint_states, /foot_contacts, /leg_command (/imu/data) rate [Hz] for
                                            # viewers and TF; bags take every LowState and LowCmd from the
                                            # recorder's tap (df_bringup/go2_tap.py)
    watchdog_timeout: float = 0.05          # no leg command for this long -> damping [s]
    watchdog_latch: bool = True             # damping holds until a new stand-up request
    state_timeout: float = 0.1              # no LowState for this long (while armed) -> damping [s]
    damping_kd: float = 2.0                 # kd of the damping command [N m s/rad]
    gain_ramp_time: float = 1.0             # kp, kd and tau_ff rise from 0 over this after arming [s]
    position_rate_scale: float = 1.0        # target position moves at most this x URDF velocity limit
    joint_limit_margin: float = 0.02        # position targets stay this far inside the URDF limits [rad]
    kp_max: float = 100.0                   # [N m/rad]
    kd_max: float = 10.0                    # [N m s/rad]
    contact_force_threshold: float = 20.0   # foot_force above this -> in contact (sensor units; N in df_sim)
    foot_force_scale: float = 1.0           # newtons per foot_force unit, for /foot_contacts force z
    use_foot_force_est: bool = False        # use LowState.foot_force_est instead of foot_force
    check_lowstate_crc: bool = True         # ignore LowStates whose CRC does not match

    def __post_init__(self):
        if not isinstance(self.dds, DdsParameters):
            raise ValueError(f"dds must be DdsParameters, got {type(self.dds).__name__}")
        check_number("rate_hz", self.rate_hz, 50.0, 2000.0)
        check_number("state_rate_hz", self.state_rate_hz, 10.0, 2000.0)
        check_number("watchdog_timeout", self.watchdog_timeout, 0.002, 1.0)
        if self.watchdog_timeout < 2.0 / self.rate_hz:
            raise ValueError(f"watchdog_timeout ({self.watchdog_timeout} s) must be at least two command "
                             f"periods (2 / rate_hz = {2.0 / self.rate_hz} s)")
        check_number("state_timeout", self.state_timeout, 0.002, 1.0)
        check_number("damping_kd", self.damping_kd, 0.0, 20.0)
        check_number("gain_ramp_time", self.gain_ramp_time, 0.0, 10.0)
        check_number("position_rate_scale", self.position_rate_scale, 0.01, 1.0)
        check_number("joint_limit_margin", self.joint_limit_margin, 0.0, 0.3)
        check_number("kp_max", self.kp_max, 0.0, 500.0)
        check_number("kd_max", self.kd_max, 0.0, 50.0)
        check_number("contact_force_threshold", self.contact_force_threshold, 0.0, 10000.0)
        check_number("foot_force_scale", self.foot_force_scale, 0.0, 100.0)
        for name in ("watchdog_latch", "use_foot_force_est", "check_lowstate_crc"):
            check_bool(name, getattr(self, name))


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits in stack order, from the Go2 URDF."""
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    @classmethod
    def from_urdf(cls, model=None):
        from df_common.go2_model import load_pinocchio_model
        model = model if model is not None else load_pinocchio_model()
        limits = cls(lower=np.array(model.lowerPositionLimit[7:], dtype=float),
                     upper=np.array(model.upperPositionLimit[7:], dtype=float),
                     velocity=np.array(model.velocityLimit[6:], dtype=float),
                     effort=np.array(model.effortLimit[6:], dtype=float))
        for name in ("lower", "upper", "velocity", "effort"):
            a = getattr(limits, name)
            if a.shape != (NUM_JOINTS,) or not np.all(np.isfinite(a)):
                raise ValueError(f"URDF joint {name} limits are missing or not finite: {a}")
        if not np.all(limits.upper > limits.lower) or not np.all(limits.velocity > 0) or not np.all(limits.effort > 0):
            raise ValueError("URDF joint limits are inconsistent (upper <= lower or non-positive velocity/effort)")
        return limits


@dataclass
class MeasuredState:
    """What one LowState says, in stack order (legs FL, FR, RL, RR)."""
    t: float                          # receive time (the bridge's clock) [s]
    tick: int                         # the robot's own millisecond counter
    joint_positions: np.ndarray       # (12,) [rad]
    joint_velocities: np.ndarray      # (12,) [rad/s]
    joint_torques: np.ndarray         # (12,) estimated [N m]
    quaternion: np.ndarray            # (4,) base orientation (x, y, z, w) (Unitree sends w, x, y, z)
    gyroscope: np.ndarray             # (3,) body-frame angular velocity [rad/s]
    accelerometer: np.ndarray         # (3,) body-frame specific force [m/s^2]
    foot_force: np.ndarray            # (4,) foot sensor readings (sensor units)
    foot_contact: np.ndarray          # (4,) bool


class LowStateReader:
    """LowState samples as MeasuredState: decoded, CRC-checked, in stack order, contacts from the
    foot sensors; the one reading of a LowState (the link's safety core, the recorder's tap)."""

    def __init__(self, contact_force_threshold: float = 20.0, use_foot_force_est: bool = False,
                 check_crc: bool = True):
        self.contact_force_threshold = contact_force_threshold
        self.force_key = "foot_force_est" if use_foot_force_est else "foot_force"
        self.check_crc = check_crc
        self._codec = low_state_codec()
        self._crc = SampleCrc(LOW_STATE)
        view = self._codec.view
        self._fields = tuple(view(k) for k in (
            "motor_state.q", "motor_state.dq", "motor_state.tau_est", "imu_state.quaternion",
            "imu_state.gyroscope", "imu_state.accelerometer", self.force_key, "tick"))

    def read(self, t: float, sample):
        """(MeasuredState, "") or (None, why it was rejected)."""
        try:
            self._codec.load(sample)          # the fields' views now hold this sample's values
        except DecodeError as e:
            return None, str(e)
        if self.check_crc and not self._crc.check(sample):
            return None, ("LowState CRC mismatch (set check_lowstate_crc false only if the robot's firmware "
                          "does not fill it)")
        q, dq, tau, quat_wxyz, gyro, accel, force, tick = self._fields
        quat = quat_wxyz[[1, 2, 3, 0]].astype(float)
        foot_force = motor_order.unitree_legs_to_stack(force).astype(float)
        state = MeasuredState(
            t=float(t), tick=int(tick),
            joint_positions=motor_order.slots_to_joints(q).astype(float),
            joint_velocities=motor_order.slots_to_joints(dq).astype(float),
            joint_torques=motor_order.slots_to_joints(tau).astype(float),
            quaternion=quat,
            gyroscope=gyro.astype(float),
            accelerometer=accel.astype(float),
            foot_force=foot_force,
            foot_contact=foot_force > self.contact_force_threshold)
        finite = all_finite(state.joint_positions, state.joint_velocities, state.joint_torques, state.quaternion,
                            state.gyroscope, state.accelerometer)
        if not finite or not is_rotation_quaternion(quat):
            return None, "LowState with non-finite joint/IMU values or no valid quaternion"
        return state, ""


@dataclass
class BridgeStatus:
    state: str
    message: str
    low_states: int = 0
    rejected_low_states: int = 0
    leg_commands: int = 0
    rejected_leg_commands: int = 0
    low_cmds_sent: int = 0
    watchdog_trips: int = 0
    last_rejection: str = ""


class Go2Bridge:
    """Built once from parameters and joint limits; `on_low_state`, `on_leg_command`,
    `request_stand_up` and `e_stop` feed it, `step(t)` returns the LowCmd sample to send now
    (bytes) or None. Times are one monotonic clock in seconds. Not thread-safe: callers serialize."""

    def __init__(self, params: BridgeParameters, limits: JointLimits):
        self.params = params
        self.limits = limits
        self._q_lo = limits.lower + params.joint_limit_margin
        self._q_hi = limits.upper - params.joint_limit_margin
        if not np.all(self._q_hi > self._q_lo):
            raise ValueError(f"joint_limit_margin {params.joint_limit_margin} rad leaves no joint range")
        self._reader = LowStateReader(params.contact_force_threshold, params.use_foot_force_est,
                                      params.check_lowstate_crc)
        self._writer = LowCmdWriter()
        self.status = BridgeStatus(state=WAITING_FOR_STATE, message="waiting for the first LowState")
        self.measured = None                 # last MeasuredState
        self._last_command = None            # last valid LegCommand
        self._last_command_time = -math.inf
        self._stand_up_pending = False
        self._armed_time = None              # when the current ramp started (None: not ramping)
        self._last_step_time = None
        self._q_sent = None                  # last position targets sent (stack order)

    # --- inputs -----------------------------------------------------------------------------

    def on_low_state(self, t, sample) -> MeasuredState:
        """Decode a LowState sample received at time t; returns the measured state, or None if it was
        rejected. t None: the LowState's own tick is the clock (lockstep simulation, where the robot's
        clock is the simulation's and nothing happens between its states: docs/interfaces.md)."""
        state, why = self._reader.read(math.nan if t is None else t, sample)
        if state is None:
            return self._reject_state(why)
        if t is None:
            state.t = state.tick * 1e-3
        self.measured = state
        self.status.low_states += 1
        if self.status.state == WAITING_FOR_STATE:
            self._set(WAITING_FOR_STAND_UP, "LowState received; waiting for a stand-up request "
                      "(/driver/set_mode stand_up) before sending any command")
        return state

    def on_leg_command(self, t: float, cmd: LegCommand) -> bool:
        """Take a leg command (stack order) received at time t; False if it was rejected."""
        arrays = (cmd.position, cmd.velocity, cmd.kp, cmd.kd, cmd.torque)
        if any(np.shape(a) != (NUM_JOINTS,) for a in arrays):
            return self._reject_command(f"leg command arrays must have {NUM_JOINTS} entries")
        if not all_finite(*arrays):
            return self._reject_command("leg command with non-finite values")
        if np.any(np.asarray(cmd.kp) < 0) or np.any(np.asarray(cmd.kd) < 0):
            return self._reject_command("leg command with negative gains")
        self._last_command = cmd
        self._last_command_time = float(t)
        self.status.leg_commands += 1
        if cmd.mode == MODE_STAND_UP:
            self._stand_up_pending = True
        return True

    def request_stand_up(self):
        """The same as receiving a stand-up leg command: arms once LowState is there."""
        self._stand_up_pending = True

    def e_stop(self, reason: str = "soft e-stop"):
        """Damping on every motor, latched until the bridge is restarted."""
        if self.status.state != E_STOP:
            self._set(E_STOP, f"{reason}: damping on all motors, latched until the bridge restarts")
        self._armed_time = None

    # --- output -----------------------------------------------------------------------------

    def step(self, t: float):
        """The LowCmd sample (bytes) to send at time t, or None to send nothing."""
        p = self.params
        dt = 1.0 / p.rate_hz if self._last_step_time is None else min(max(t - self._last_step_time, 0.0),
                                                                      2.0 / p.rate_hz)
        self._last_step_time = t
        state = self.status.state
        if self.measured is None:
            return None                      # never heard from the robot: send nothing, e-stop or not
        if state == E_STOP:
            # A robot this link never commanded is left to whatever holds it (its firmware, the
            # operator): the e-stop latches, so it can never be armed, but sends nothing.
            return self._damping() if self.status.low_cmds_sent else None
        state_fresh = t - self.measured.t <= p.state_timeout
        command_fresh = self._last_command is not None and t - self._last_command_time <= p.watchdog_timeout

        if state == WAITING_FOR_STAND_UP:
            if not (self._stand_up_pending and state_fresh and command_fresh):
                return None
            self._arm(t, "stand-up requested: armed, ramping gains over "
                         f"{p.gain_ramp_time:.2f} s")
        elif state == ACTIVE:
            if not state_fresh:
                self._trip(f"no LowState for {t - self.measured.t:.3f} s (max {p.state_timeout}): damping")
                return self._damping()
            if not command_fresh:
                age = t - self._last_command_time
                self._trip(f"no leg command for {age:.3f} s (max {p.watchdog_timeout}): damping"
                           + ("; request stand-up to resume" if p.watchdog_latch else ""))
                return self._damping()
        elif state == DAMPING:
            resume = state_fresh and command_fresh and (
                not p.watchdog_latch or (self._stand_up_pending and self._last_command.mode == MODE_STAND_UP))
            if not resume:
                return self._damping()
            if p.watchdog_latch:
                self._arm(t, "stand-up requested after the watchdog: re-armed, ramping gains")
            else:
                self._set(ACTIVE, "leg commands resumed")
        return self._forward(t, dt)

    # --- internals --------------------------------------------------------------------------

    def _arm(self, t, message):
        self._armed_time = t
        self._stand_up_pending = False
        self._q_sent = self.measured.joint_positions.copy()
        self._set(ACTIVE, message)

    def _trip(self, message):
        self.status.watchdog_trips += 1
        self._stand_up_pending = False
        self._armed_time = None
        self._set(DAMPING, message)

    def _set(self, state, message):
        self.status.state = state
        self.status.message = message

    def _reject_state(self, why):
        self.status.rejected_low_states += 1
        self.status.last_rejection = why
        return None

    def _reject_command(self, why):
        self.status.rejected_leg_commands += 1
        self.status.last_rejection = why
        return False

    def _gain_fraction(self, t):
        if self._armed_time is None or self.params.gain_ramp_time <= 0.0:
            return 1.0
        return min(max((t - self._armed_time) / self.params.gain_ramp_time, 0.0), 1.0)

    def _forward(self, t, dt):
        # np.minimum/np.maximum rather than np.clip: the same values (NaN cannot reach here), at a
        # fraction of np.clip's call cost on 12 numbers, six times per 2 ms tick
        p, lim, cmd = self.params, self.limits, self._last_command
        lo, hi = np.minimum, np.maximum
        target = lo(hi(np.asarray(cmd.position, dtype=float), self._q_lo), self._q_hi)
        if self._q_sent is None:
            self._q_sent = self.measured.joint_positions.copy()
        step = lim.velocity * p.position_rate_scale * dt
        q = self._q_sent + lo(hi(target - self._q_sent, -step), step)
        self._q_sent = q
        g = self._gain_fraction(t)
        if g >= 1.0:
            self._armed_time = None
        dq = lo(hi(np.asarray(cmd.velocity, dtype=float), -lim.velocity), lim.velocity)
        kp = lo(hi(np.asarray(cmd.kp, dtype=float), 0.0), p.kp_max) * g
        kd = lo(hi(np.asarray(cmd.kd, dtype=float), 0.0), p.kd_max) * g
        tau = lo(hi(np.asarray(cmd.torque, dtype=float), -lim.effort), lim.effort) * g
        return self._emit(q, dq, kp, kd, tau)

    def _damping(self):
        zeros = np.zeros(NUM_JOINTS)
        self._q_sent = None if self.measured is None else self.measured.joint_positions.copy()
        return self._emit(zeros, zeros, zeros, np.full(NUM_JOINTS, self.params.damping_kd), zeros)

    def _emit(self, q, dq, kp, kd, tau):
        self.status.low_cmds_sent += 1
        # the newest LowState's tick: the state this command answers (df_go2.frames)
        return self._writer.encode(q, dq, kp, kd, tau, echo=self.measured.tick)

