"""The one place where ROS messages become core types (df_common.types) and back.

Nodes call these and nothing else touches message fields. Imports of message packages happen
here, so the rest of df_common stays importable without ROS.
"""

import numpy as np
from builtin_interfaces.msg import Time
from df_msgs.msg import FootContacts, GaitParameters as GaitParametersMsg, LegCommand as LegCommandMsg
from df_msgs.msg import MpcForces, Plan as PlanMsg, RobotState as RobotStateMsg
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from df_common.conventions import JOINT_NAMES, NUM_JOINTS, NUM_LEGS
from df_common.loop_timing import stamp_seconds
from df_common.rotations import quat_to_matrix
from df_common.types import GaitParameters, LegCommand, MpcSolution, Plan, RobotState

WORLD_FRAME = "odom"
BASE_FRAME = "base"


def time_to_msg(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


time_from_msg = stamp_seconds        # the message side's name for it


def _stamped(msg, t: float, frame_id: str = ""):
    """`msg` with its header stamped t in frame_id (set in place: cheaper than a new Header)."""
    msg.header.stamp = time_to_msg(t)
    msg.header.frame_id = frame_id
    return msg


def _xyz(v):
    return np.array([v.x, v.y, v.z])


# --- field tables ----------------------------------------------------------------------------
# Each message's plain fields, listed once for both directions: (core type's field, message's field,
# type, core shape). SCALAR: a single value; arrays are held flat in the messages
# (df_msgs/msg/*.msg), HORIZON in a shape is the message's horizon length N. A STAMP field is a time
# [s] in the core type and a builtin_interfaces/Time in the message, left zero (unset) for NaN: a
# zero stamp reads back as NaN.
SCALAR = None
HORIZON = "N"
STAMP = "stamp"


def _same_names(kind, *names) -> tuple:
    """Scalar fields of one type named alike in the core type and the message."""
    return tuple((name, name, kind, SCALAR) for name in names)


_ROBOT_STATE_FIELDS = (("joint_positions", "joint_position", float, (NUM_JOINTS,)),
                       ("joint_velocities", "joint_velocity", float, (NUM_JOINTS,)),
                       ("foot_contact", "in_contact", bool, (NUM_LEGS,)),
                       ("foot_forces", "foot_force", float, (NUM_LEGS, 3)),
                       *_same_names(bool, "mpc_forces_applied"))
_FOOT_CONTACTS_FIELDS = (("foot_contact", "in_contact", bool, (NUM_LEGS,)),
                         ("foot_forces", "force", float, (NUM_LEGS, 3)))
_PLAN_FIELDS = (*_same_names(float, "dt", "gait_phase", "swing_apex_height"), *_same_names(int, "clipped_footholds"),
                *_same_names(bool, "valid"), *_same_names(str, "status"),
                ("contact", "contact", bool, (HORIZON, NUM_LEGS)),
                ("body_reference", "body_reference", float, (HORIZON, 12)),
                ("foot_positions", "foot_positions", float, (HORIZON, NUM_LEGS, 3)),
                ("liftoff_time", "liftoff_time", float, (NUM_LEGS,)),
                ("touchdown_time", "touchdown_time", float, (NUM_LEGS,)),
                ("liftoff_position", "liftoff_position", float, (NUM_LEGS, 3)),
                ("foothold", "foothold", float, (NUM_LEGS, 3)),
                ("foothold_valid", "foothold_valid", bool, (NUM_LEGS,)))
_MPC_SOLUTION_FIELDS = (*_same_names(float, "dt", "solve_time_ms", "total_time_ms"),
                        *_same_names(int, "iterations", "fallback_count"), *_same_names(bool, "fallback"),
                        *_same_names(str, "status"),
                        ("forces", "forces", float, (HORIZON, NUM_LEGS, 3)),
                        ("predicted_state", "predicted_state", float, (HORIZON, 12)),
                        ("plan_t0", "plan_stamp", STAMP, SCALAR))
_LEG_COMMAND_FIELDS = (*_same_names(int, "mode"),
                       *((name, name, float, (NUM_JOINTS,)) for name in ("position", "velocity", "kp", "kd", "torque")),
                       ("forces_t", "forces_stamp", STAMP, SCALAR))


def _fields_to_msg(core, msg, fields):
    """`msg` with the fields of `core` the table lists. A fixed-size float array takes a float64
    numpy array (the generated setter checks its dtype and size only: cheaper at 500 Hz); sequences
    (HORIZON long) and bool arrays take lists, as their setters require."""
    for core_name, msg_name, kind, shape in fields:
        value = getattr(core, core_name)
        if kind is STAMP:
            if np.isfinite(value):
                setattr(msg, msg_name, time_to_msg(value))
            continue
        if shape is SCALAR:
            setattr(msg, msg_name, kind(value))
            continue
        flat = np.asarray(value, dtype=kind).reshape(-1)
        setattr(msg, msg_name, flat if kind is float and HORIZON not in shape else flat.tolist())
    return msg


def _fields_from_msg(msg, fields, horizon: int = None) -> dict:
    """The core type's fields, by name; a message whose array lengths do not match raises ValueError."""
    return {core_name: _stamp_or_nan(getattr(msg, msg_name)) if kind is STAMP
            else kind(getattr(msg, msg_name)) if shape is SCALAR
            else np.array(getattr(msg, msg_name), dtype=kind).reshape(tuple(horizon if n == HORIZON else n
                                                                            for n in shape))
            for core_name, msg_name, kind, shape in fields}


def _stamp_or_nan(stamp) -> float:
    return time_from_msg(stamp) if (stamp.sec or stamp.nanosec) else float("nan")


# --- robot state -----------------------------------------------------------------------------

class JointOrderError(ValueError):
    pass


_JOINT_INDEX_CACHE = {}


def _joint_permutation(names):
    key = tuple(names)
    perm = _JOINT_INDEX_CACHE.get(key)
    if perm is None:
        if key == JOINT_NAMES:
            perm = slice(None)
        else:
            try:
                perm = np.array([key.index(n) for n in JOINT_NAMES])
            except ValueError as e:
                raise JointOrderError(f"JointState lacks a Go2 joint: {e}; got names {list(key)}") from e
        _JOINT_INDEX_CACHE[key] = perm
    return perm


def robot_state_from_msgs(joint_state: JointState, odom: Odometry, foot_contacts: FootContacts = None) -> RobotState:
    """RobotState at the joint state's stamp. Odometry twist is in the child (base) frame (REP-105);
    the core wants world-frame velocities."""
    q, dq, _ = joints_from_msg(joint_state)
    position, quat, v, w = _pose_and_world_twist(odom.pose.pose, odom.twist.twist)
    state = RobotState(t=time_from_msg(joint_state.header.stamp), position=position, quaternion=quat,
                       linear_velocity=v, angular_velocity=w, joint_positions=q, joint_velocities=dq)
    if foot_contacts is not None:
        for name, value in _fields_from_msg(foot_contacts, _FOOT_CONTACTS_FIELDS).items():
            setattr(state, name, value)
    return state


def joints_from_msg(joint_state: JointState):
    """(positions, velocities, efforts) (12,) each in stack order; zeros where the message has none."""
    perm = _joint_permutation(joint_state.name)
    q = np.asarray(joint_state.position, dtype=float)[perm]
    dq = np.asarray(joint_state.velocity, dtype=float)[perm] if len(joint_state.velocity) else np.zeros(NUM_JOINTS)
    tau = np.asarray(joint_state.effort, dtype=float)[perm] if len(joint_state.effort) else np.zeros(NUM_JOINTS)
    return q, dq, tau


def imu_from_msg(imu: Imu):
    """(orientation x y z w, body angular velocity, body specific force) of an Imu message."""
    o = imu.orientation
    return np.array([o.x, o.y, o.z, o.w]), _xyz(imu.angular_velocity), _xyz(imu.linear_acceleration)


def joint_state_msg(state: RobotState, effort=None) -> JointState:
    msg = _stamped(JointState(), state.t)
    msg.name = list(JOINT_NAMES)
    msg.position = state.joint_positions.tolist()
    msg.velocity = state.joint_velocities.tolist()
    if effort is not None:
        msg.effort = np.asarray(effort, dtype=float).tolist()
    return msg


def _fill_pose_and_body_twist(p, t, state: RobotState):
    """Pose in odom and twist in the base frame (REP-105) of a state with world-frame velocities."""
    p.position.x, p.position.y, p.position.z = (float(v) for v in state.position)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in state.quaternion)
    Rt = quat_to_matrix(state.quaternion).T
    v = Rt @ state.linear_velocity
    w = Rt @ state.angular_velocity
    t.linear.x, t.linear.y, t.linear.z = (float(x) for x in v)
    t.angular.x, t.angular.y, t.angular.z = (float(x) for x in w)


def _pose_and_world_twist(p, t):
    """(position, quaternion, world linear velocity, world angular velocity) of a pose and a
    base-frame twist; NaN velocities when the orientation is not usable."""
    quat = np.array([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w])
    R = quat_to_matrix(quat) if np.all(np.isfinite(quat)) and np.any(quat) else np.full((3, 3), np.nan)
    return _xyz(p.position), quat, R @ _xyz(t.linear), R @ _xyz(t.angular)


def odom_in_world(odom: Odometry):
    """(stamp [s], position, quaternion x y z w, linear and angular velocity in odom) of an
    Odometry (twist in the base frame, REP-105): motion capture as the robot link takes it."""
    position, quat, v, w = _pose_and_world_twist(odom.pose.pose, odom.twist.twist)
    return time_from_msg(odom.header.stamp), position, quat, v, w


def odom_msg(state: RobotState) -> Odometry:
    msg = _stamped(Odometry(), state.t, WORLD_FRAME)
    msg.child_frame_id = BASE_FRAME
    _fill_pose_and_body_twist(msg.pose.pose, msg.twist.twist, state)
    return msg


def robot_state_to_msg(state: RobotState) -> RobotStateMsg:
    msg = _stamped(RobotStateMsg(), state.t, WORLD_FRAME)
    _fill_pose_and_body_twist(msg.pose, msg.twist, state)
    return _fields_to_msg(state, msg, _ROBOT_STATE_FIELDS)


def robot_state_from_msg(msg: RobotStateMsg) -> RobotState:
    position, quat, v, w = _pose_and_world_twist(msg.pose, msg.twist)
    return RobotState(t=time_from_msg(msg.header.stamp), position=position, quaternion=quat,
                      linear_velocity=v, angular_velocity=w, **_fields_from_msg(msg, _ROBOT_STATE_FIELDS))


def imu_msg(state: RobotState, linear_acceleration_body) -> Imu:
    """An IMU at the base: orientation, body-frame angular velocity and specific force."""
    msg = _stamped(Imu(), state.t, BASE_FRAME)
    o = msg.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in state.quaternion)
    w = quat_to_matrix(state.quaternion).T @ state.angular_velocity
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (float(x) for x in w)
    a = msg.linear_acceleration
    a.x, a.y, a.z = (float(x) for x in linear_acceleration_body)
    return msg


def foot_contacts_msg(state: RobotState) -> FootContacts:
    return _fields_to_msg(state, _stamped(FootContacts(), state.t, WORLD_FRAME), _FOOT_CONTACTS_FIELDS)


# --- gait and plan ---------------------------------------------------------------------------

def gait_to_msg(gait: GaitParameters) -> GaitParametersMsg:
    return GaitParametersMsg(name=gait.name, period=float(gait.period), duty_factor=float(gait.duty_factor),
                             swing_time=float(gait.swing_time),
                             phase_offset=np.asarray(gait.phase_offsets, dtype=float))


def gait_from_msg(msg: GaitParametersMsg) -> GaitParameters:
    return GaitParameters(msg.name, msg.period, msg.duty_factor, msg.swing_time,
                          np.array(msg.phase_offset, dtype=float))


def _horizon_msg(msg, t: float, horizon: int, core, fields):
    """A message over the MPC horizon (a plan, forces): stamped at t in the world frame, its horizon
    and the fields of `core` its table lists."""
    msg = _stamped(msg, t, WORLD_FRAME)
    msg.horizon = int(horizon)
    return _fields_to_msg(core, msg, fields)


def _horizon_fields(msg, fields, stamp_name: str) -> dict:
    """The header stamp [s] (as `stamp_name`) and the table's fields of a message over the MPC
    horizon; arrays that do not match its horizon raise ValueError."""
    return {stamp_name: time_from_msg(msg.header.stamp), **_fields_from_msg(msg, fields, int(msg.horizon))}


def plan_to_msg(plan: Plan) -> PlanMsg:
    msg = _horizon_msg(PlanMsg(), plan.t0, plan.horizon, plan, _PLAN_FIELDS)
    msg.gait = gait_to_msg(plan.gait)
    return msg


def plan_from_msg(msg: PlanMsg) -> Plan:
    return Plan(gait=gait_from_msg(msg.gait), **_horizon_fields(msg, _PLAN_FIELDS, "t0"))


# --- MPC forces ------------------------------------------------------------------------------

def mpc_solution_to_msg(sol: MpcSolution) -> MpcForces:
    return _horizon_msg(MpcForces(), sol.t, sol.forces.shape[0], sol, _MPC_SOLUTION_FIELDS)


def mpc_solution_from_msg(msg: MpcForces) -> MpcSolution:
    return MpcSolution(**_horizon_fields(msg, _MPC_SOLUTION_FIELDS, "t"))


# --- leg commands ----------------------------------------------------------------------------

def leg_command_to_msg(cmd: LegCommand) -> LegCommandMsg:
    return _fields_to_msg(cmd, _stamped(LegCommandMsg(), cmd.t), _LEG_COMMAND_FIELDS)


def leg_command_from_msg(msg: LegCommandMsg) -> LegCommand:
    return LegCommand(t=time_from_msg(msg.header.stamp), **_fields_from_msg(msg, _LEG_COMMAND_FIELDS))
