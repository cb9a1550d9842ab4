"""Core data types exchanged between the packages' ROS-free cores. Nodes convert these to and from
messages in one place (`df_common.msg_conversions`); the one-process fast path passes them directly.

Frames and units: world frame `odom` (z up, x along the beam), SI units, radians, leg order FL, FR,
RL, RR. Forces act from the ground on the foot, in the world frame.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from df_common.conventions import NUM_JOINTS, NUM_LEGS
from df_common.rotations import is_rotation_quaternion
from df_common.validation import all_finite


# Diagnostic levels of every core's status and every node's /diagnostics, the values of
# diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR: the one set the packages use.
OK, WARN, ERROR = 0, 1, 2


@dataclass
class RobotState:
    """The estimated or measured robot state at time t (sim time on df_sim, robot time on hardware)."""
    t: float
    position: np.ndarray            # (3,) base origin in odom [m]
    quaternion: np.ndarray          # (4,) base orientation in odom, (x, y, z, w)
    linear_velocity: np.ndarray     # (3,) base origin velocity in odom [m/s]
    angular_velocity: np.ndarray    # (3,) base angular velocity expressed in odom [rad/s]
    joint_positions: np.ndarray     # (12,) [rad]
    joint_velocities: np.ndarray    # (12,) [rad/s]
    foot_contact: np.ndarray = field(default_factory=lambda: np.zeros(NUM_LEGS, dtype=bool))
    foot_forces: np.ndarray = field(default_factory=lambda: np.zeros((NUM_LEGS, 3)))  # world, N
    # the controller's commands since the previous MPC tick all applied MPC forces (df_msgs/RobotState:
    # the driver sets it; false while it stands up or damps: the MPC's wrench observer restarts)
    mpc_forces_applied: bool = True

    def is_finite(self) -> bool:
        return all_finite(self.t, self.position, self.quaternion, self.linear_velocity, self.angular_velocity,
                          self.joint_positions, self.joint_velocities)


_STATE_SHAPES = (("position", (3,)), ("quaternion", (4,)), ("linear_velocity", (3,)), ("angular_velocity", (3,)),
                 ("joint_positions", (NUM_JOINTS,)), ("joint_velocities", (NUM_JOINTS,)),
                 ("foot_contact", (NUM_LEGS,)))


def robot_state_problem(state) -> str:
    """What makes `state` unusable by a core, "" when nothing does: the one check of a RobotState
    (planner, MPC and leg controller; each says what it does instead). Cheap enough for every
    2 ms tick: one dot product finds any NaN or inf."""
    if not isinstance(state, RobotState):
        return f"no robot state (got {type(state).__name__})"
    try:
        arrays = [getattr(state, name) for name, _ in _STATE_SHAPES]
        for a, (name, shape) in zip(arrays, _STATE_SHAPES):
            if (a.shape if type(a) is np.ndarray else np.shape(a)) != shape:
                return f"robot state malformed: {name} has shape {np.shape(a)}, expected {shape}"
        x = np.concatenate([a if type(a) is np.ndarray and a.dtype == np.float64 else np.asarray(a, dtype=float)
                            for a in arrays[:-1]])
        if not (math.isfinite(state.t) and math.isfinite(float(x @ x))):   # an absurd 1e154 shows here too
            return f"robot state at t={state.t} is not finite (NaN or infinite entries)"
    except (TypeError, ValueError) as e:
        return f"robot state malformed ({e})"
    if not is_rotation_quaternion(state.quaternion):
        return f"robot state quaternion {state.quaternion} is not a rotation"
    return ""


@dataclass
class GaitParameters:
    """docs/conventions.md's gait: leg i in stance while (phi - o_i) mod 1 < d, with phi = t / T mod 1."""
    name: str                   # "trot" or "walk"
    period: float               # T [s]
    duty_factor: float          # d in (0, 1)
    swing_time: float           # (1 - d) T [s]
    phase_offsets: np.ndarray   # (4,) o_i in [0, 1)


@dataclass
class Plan:
    """The planner's output at time t0: contact schedule, body reference and footholds over the
    MPC horizon, and each leg's current or next swing."""
    t0: float
    dt: float
    gait: GaitParameters
    contact: np.ndarray              # (N, 4) bool: leg in stance during step k, [t0 + k dt, t0 + (k+1) dt)
    body_reference: np.ndarray       # (N, 12) BODY_STATE_FIELDS at t0 + (k+1) dt
    foot_positions: np.ndarray       # (N, 4, 3) where each foot is (stance) or will land (swing) at step k
    liftoff_time: np.ndarray         # (4,) start of the current swing, or of the next one for stance legs [s]
    touchdown_time: np.ndarray       # (4,) end of that swing [s]
    liftoff_position: np.ndarray     # (4, 3) foot position at lift-off (for stance legs: now)
    foothold: np.ndarray             # (4, 3) planned touchdown position of that swing
    foothold_valid: np.ndarray       # (4,) bool: a traversable cell was found for the foothold
    swing_apex_height: float         # [m] above the higher of lift-off and touchdown
    gait_phase: float = 0.0          # phi at t0
    clipped_footholds: int = 0       # footholds moved onto traversable terrain since start
    valid: bool = True
    status: str = ""                 # why the plan is not valid, or notes

    @property
    def horizon(self) -> int:
        return int(self.contact.shape[0])


@dataclass
class MpcSolution:
    """Ground-reaction forces over the horizon, solved from the robot state at time t."""
    t: float
    dt: float
    forces: np.ndarray               # (N, 4, 3) world frame [N]; forces[0] is applied now
    predicted_state: np.ndarray      # (N, 12) BODY_STATE_FIELDS at t + (k+1) dt
    solve_time_ms: float = 0.0       # OSQP's own solve time
    total_time_ms: float = 0.0       # matrix update plus solve
    iterations: int = 0
    status: str = ""
    fallback: bool = False           # this solution is the previous one shifted by one step
    fallback_count: int = 0          # fallbacks since start
    plan_t0: float = float("nan")    # t0 of the plan it was solved against


# Driver modes, shared by LegCommand and the driver's mode requests.
MODE_PASSIVE = 0       # zero torque, zero gains
MODE_DAMPING = 1       # kp 0, kd > 0: a safe stop
MODE_STAND_UP = 2      # ramping to the standing pose
MODE_STAND = 3         # holding the standing pose (balance by the MPC if running)
MODE_WALK = 4          # following plan and forces
MODE_SIT_DOWN = 5      # ramping down to the lying pose
MODE_NAMES = {MODE_PASSIVE: "passive", MODE_DAMPING: "damping", MODE_STAND_UP: "stand_up",
              MODE_STAND: "stand", MODE_WALK: "walk", MODE_SIT_DOWN: "sit_down"}


@dataclass
class LegCommand:
    """One command per motor, as the Go2's low-level interface takes it:
    tau = kp (q_des - q) + kd (dq_des - dq) + tau_ff, clamped to the effort limits."""
    t: float                         # time of the state this command answers
    position: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    kp: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    kd: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    mode: int = MODE_PASSIVE
    forces_t: float = float("nan")   # time of the state the applied MPC forces were solved from

    def is_finite(self) -> bool:
        return all_finite(self.t, self.position, self.velocity, self.kp, self.kd, self.torque)
