"""The robot state the stack uses, from the robot's sensors and (optionally) motion capture: the
one home of that computation for every path (the robot link, on the robot and in lockstep trials,
and df_bringup's fast path, which runs the same link), ROS-free.

    source = StateSource(StateSourceParameters(state_source="estimator"), model)
    source.set_mocap(MocapSample(...))          # whenever motion capture (/mocap/odom) has one
    state, problem = source.update(t, measured) # measured: df_driver.go2_bridge_core.MeasuredState
    cmd = controller.step(state, plan, forces, state_fault=source.fault)
    source.plan_applied(plan)                   # the plan of that command: the next update's schedule

`state_source` (docs/driver.md, "State sources"):
- mocap: base position and linear velocity from motion capture, orientation and angular velocity
  from the IMU (its yaw turned onto motion capture's): RobotStateAssembler.
- estimator: df_driver.state_estimator (IMU + leg kinematics); motion capture, if any, only places
  the estimate on the map at the first update (the start pose; without one: `start_pose`, x, y
  and yaw, on the ground below the robot).
- fused: the estimator, with motion capture's position and yaw as an absolute measurement at most
  `fused_rate_hz`, each compared with the estimate at the sample's own (past) stamp.

Joints, foot contacts and foot forces come from the robot's sensors in every source. An estimator
at ERROR keeps giving its last good estimate and `fault` names it: the controller stands, then damps.
"""

import math
from dataclasses import dataclass, field, fields

import numpy as np

from df_common.rotations import quat_to_rpy, rpy_to_matrix, rpy_to_quat
from df_common.types import RobotState
from df_common.validation import build_dataclass, check_number

from df_common.types import ERROR, OK
from df_driver.state_estimator import StateEstimator, StateEstimatorParameters

STATE_SOURCES = ("mocap", "estimator", "fused")


@dataclass(frozen=True)
class MocapSample:
    """One motion-capture measurement of the base (nav_msgs/Odometry on /mocap/odom), world frame."""
    t: float                        # measurement time [s], the stack's clock
    position: np.ndarray            # (3,) [m]
    quaternion: np.ndarray          # (4,) x, y, z, w
    linear_velocity: np.ndarray     # (3,) in odom [m/s]
    angular_velocity: np.ndarray    # (3,) in odom [rad/s]


@dataclass
class StateSourceParameters:
    """Which state the stack uses; defaults mirrored in config/df_driver.yaml (key driver_node)."""
    state_source: str = "mocap"             # mocap | estimator | fused
    fused_rate_hz: float = 10.0             # [Hz] fused: motion capture taken at most this often
    fused_position_std: float = 0.005       # [m] fused: motion capture's position, per axis
    fused_yaw_gain: float = 0.2             # fused: share of the yaw error removed per sample
    fused_max_latency: float = 0.2          # [s] fused: older samples are not used
    start_pose: list = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [m, m, rad] x, y, yaw in odom where the
    #                                         estimator starts without motion capture (place the robot there)
    state_estimator: StateEstimatorParameters = field(default_factory=StateEstimatorParameters)

    def __post_init__(self):
        if self.state_source not in STATE_SOURCES:
            raise ValueError(f"state_source must be one of {STATE_SOURCES}, got {self.state_source!r}")
        check_number("fused_rate_hz", self.fused_rate_hz, 0.1, 1000.0)
        check_number("fused_position_std", self.fused_position_std, 1e-5, 1.0)
        check_number("fused_yaw_gain", self.fused_yaw_gain, 0.0, 1.0)
        check_number("fused_max_latency", self.fused_max_latency, 0.0, 1.0, lo_open=True)
        for f in fields(self):
            if isinstance(f.default, float):
                setattr(self, f.name, float(getattr(self, f.name)))
        if not isinstance(self.start_pose, (list, tuple)) or len(self.start_pose) != 3:
            raise ValueError(f"start_pose must be [x, y, yaw], got {self.start_pose!r}")
        for v in self.start_pose:
            check_number("start_pose", v, -1e3, 1e3)
        self.start_pose = [float(v) for v in self.start_pose]
        if isinstance(self.state_estimator, dict):
            self.state_estimator = build_dataclass(StateEstimatorParameters, self.state_estimator, strict=True)


class RobotStateAssembler:
    """The `mocap` state, from one sensor reading and the newest motion capture, each source for
    what it measures best (docs/driver.md, "The state the link assembles"):
    - joints, foot contacts and foot forces from the robot's sensors;
    - orientation and angular velocity from the IMU, fresh every tick: the IMU's roll and pitch, and
      its yaw turned onto motion capture's (the IMU's yaw drifts; the offset is taken again at every
      new motion-capture sample);
    - base position and linear velocity from motion capture, the position carried forward by its
      velocity over the sample's age. Motion capture older than `odom_max_age` counts as missing."""

    def __init__(self, odom_max_age: float, foot_force_scale: float = 1.0):
        self.odom_max_age = odom_max_age
        self.foot_force_scale = foot_force_scale
        self.mocap = None               # newest MocapSample; replaced whole, so a reader never sees half of one
        self._aligned_to = None         # the sample the yaw offset was taken at
        self._yaw_offset = 0.0          # motion capture's yaw minus the IMU's [rad]

    def assemble(self, t: float, measured):
        """(RobotState at time t, "") or (None, why not)."""
        m = self.mocap
        if m is None:
            return None, "no /mocap/odom (motion capture) yet"
        age = t - m.t
        if age > self.odom_max_age:
            return None, f"/mocap/odom is {age:.3f} s old (max {self.odom_max_age:.3f})"
        rpy = quat_to_rpy(measured.quaternion)
        if m is not self._aligned_to:
            self._aligned_to = m
            self._yaw_offset = quat_to_rpy(m.quaternion)[2] - rpy[2]
        rpy[2] += self._yaw_offset
        R = rpy_to_matrix(rpy)
        return RobotState(t=t, position=m.position + m.linear_velocity * max(age, 0.0),
                          quaternion=rpy_to_quat(rpy), linear_velocity=m.linear_velocity,
                          angular_velocity=R @ measured.gyroscope, joint_positions=measured.joint_positions,
                          joint_velocities=measured.joint_velocities, foot_contact=measured.foot_contact,
                          foot_forces=self.foot_forces(measured)), ""

    def foot_forces(self, measured) -> np.ndarray:
        """(4, 3) the foot sensors' normal forces [N] as z components (the Go2 measures no others)."""
        forces = np.zeros((4, 3))
        forces[:, 2] = measured.foot_force * self.foot_force_scale
        return forces


class StateSource:
    """StateSource(params, model, odom_max_age, foot_force_scale).update(t, measured) -> (RobotState
    or None, problem). odom_max_age: motion capture older than this counts as missing (the node's
    parameter of that name); foot_force_scale: N per foot-sensor unit (go2.foot_force_scale)."""

    def __init__(self, params: StateSourceParameters = None, model=None, odom_max_age: float = 0.05,
                 foot_force_scale: float = 1.0, control_dt: float = 0.002):
        self.params = params if params is not None else StateSourceParameters()
        self.odom_max_age = odom_max_age
        self.assembler = RobotStateAssembler(odom_max_age, foot_force_scale)
        self.estimator = None
        if self.params.state_source != "mocap":
            history = int(math.ceil(self.params.fused_max_latency / control_dt)) + 2 \
                if self.params.state_source == "fused" else 0
            self.estimator = StateEstimator(self.params.state_estimator, model, history_ticks=history)
        self._plan = None
        self._started = False
        self._fused_t = -math.inf           # stamp of the last motion-capture sample fused

    @property
    def source(self) -> str:
        return self.params.state_source

    @property
    def mocap(self):
        return self.assembler.mocap

    def set_mocap(self, sample: MocapSample):
        self.assembler.mocap = sample

    def plan_applied(self, plan):
        """The plan the controller applied at this tick: the contact schedule of the next update."""
        self._plan = plan

    @property
    def fault(self) -> str:
        """"" or why the state is not to be walked on (the estimator at ERROR): stand, then damp."""
        if self.estimator is None:
            return ""
        st = self.estimator.status
        return st.message if st.level >= ERROR else ""

    @property
    def status(self):
        """(level, message) of the estimator (OK, "" for mocap)."""
        if self.estimator is None:
            return OK, ""
        st = self.estimator.status
        return st.level, st.message

    def reset(self):
        """Start the estimator again (at the next update, from motion capture if there is one)."""
        self._started = False
        self._fused_t = -math.inf

    def update(self, t: float, measured):
        """The state at t from one sensor reading: (RobotState, "") or (None, why not)."""
        if self.estimator is None:
            return self.assembler.assemble(t, measured)
        est = self.estimator
        m = self.assembler.mocap
        if not self._started:
            # the start pose on the map: motion capture's if it has a fresh sample
            if m is not None and abs(t - m.t) <= self.odom_max_age:
                est.reset(t, position=m.position, quaternion=m.quaternion)
            else:
                # the start pose: on the ground below the robot, the IMU's roll and pitch, the given yaw
                x, y, yaw = self.params.start_pose
                rpy = quat_to_rpy(measured.quaternion) if np.all(np.isfinite(measured.quaternion)) \
                    and float(measured.quaternion @ measured.quaternion) > 0.25 else np.zeros(3)
                rpy[2] = yaw
                est.reset(t, quaternion=rpy_to_quat(rpy), ground_xy=(x, y))
            self._started = True
        if (self.params.state_source == "fused" and m is not None and m.t > self._fused_t
                and m.t - self._fused_t >= 1.0 / self.params.fused_rate_hz - 1e-9
                and 0.0 <= t - m.t <= self.params.fused_max_latency):
            self._fused_t = m.t
            est.absolute_pose(m.t, m.position, m.quaternion, self.params.fused_position_std,
                              self.params.fused_yaw_gain)
        forces = self.assembler.foot_forces(measured)
        state = est.update(t, measured.quaternion, measured.gyroscope, measured.accelerometer,
                           measured.joint_positions, measured.joint_velocities, forces[:, 2], self._plan)
        # the contacts the controller sees are the sensors' in every source
        return RobotState(t=t, position=state.position, quaternion=state.quaternion,
                          linear_velocity=state.linear_velocity, angular_velocity=state.angular_velocity,
                          joint_positions=state.joint_positions, joint_velocities=state.joint_velocities,
                          foot_contact=np.asarray(measured.foot_contact, dtype=bool), foot_forces=forces), ""
