"""A synthetic trial in core types (df_common.types) and as messages: the robot walking along the
beam at a known speed, a plan with footholds (one invalid), MPC forces, leg commands, sim status
with a fall at a known time. Shared by the bag writer/reader and marker tests, so each side knows
what was written."""

import numpy as np

from df_common.gait import in_stance, make_gait
from df_common.types import LegCommand, MpcSolution, Plan, RobotState

SPEED = 0.4            # [m/s] forward
FALL_TIME = 1.5        # [s] SimStatus.fallen from here on
DT = 0.002             # state period [s]
PLAN_EVERY = 10        # a plan and an MPC solution every 10 states (50 Hz)
HORIZON = 15


def robot_state(t: float) -> RobotState:
    return RobotState(t=t, position=np.array([-0.6 + SPEED * t, 0.01 * np.sin(t), 0.32]),
                      quaternion=np.array([0.0, 0.0, np.sin(0.05 * t), np.cos(0.05 * t)]),
                      linear_velocity=np.array([SPEED, 0.0, 0.0]), angular_velocity=np.zeros(3),
                      joint_positions=np.linspace(-1, 1, 12), joint_velocities=np.zeros(12))


def plan_at(t: float, invalid_leg: int = 2) -> Plan:
    gait = make_gait("trot", 0.5, 0.15)
    contact = np.array([in_stance(gait, t + k * 0.02) for k in range(HORIZON)])
    x = -0.6 + SPEED * t
    feet = np.array([[x + 0.19, 0.05, 0.3], [x + 0.19, -0.05, 0.3], [x - 0.19, 0.05, 0.3], [x - 0.19, -0.05, 0.3]])
    foothold = feet + np.array([0.06, 0.0, 0.0])
    valid = np.ones(4, dtype=bool)
    valid[invalid_leg] = False
    liftoff = np.full(4, t - 0.05)
    touchdown = liftoff + gait.swing_time
    return Plan(t0=t, dt=0.02, gait=gait, contact=contact, body_reference=np.zeros((HORIZON, 12)),
                foot_positions=np.repeat(feet[None], HORIZON, axis=0), liftoff_time=liftoff,
                touchdown_time=touchdown, liftoff_position=feet, foothold=foothold, foothold_valid=valid,
                swing_apex_height=0.07, gait_phase=0.0, clipped_footholds=1, valid=True, status="ok")


def solution_at(t: float) -> MpcSolution:
    forces = np.zeros((HORIZON, 4, 3))
    forces[:, :, 2] = 40.0 + t
    forces[:, :, 1] = 2.0
    return MpcSolution(t=t, dt=0.02, forces=forces, predicted_state=np.zeros((HORIZON, 12)), solve_time_ms=1.0 + t,
                       total_time_ms=1.5 + t, iterations=20, status="solved", fallback=t > 1.0,
                       fallback_count=int(t > 1.0), plan_t0=t)


def trial_messages(duration: float = 2.0):
    """[(topic, type name, message, log time ns)] of a synthetic trial, in time order."""
    from df_msgs.msg import SimStatus
    from geometry_msgs.msg import Twist
    from std_msgs.msg import String

    from df_common.msg_conversions import (joint_state_msg, leg_command_to_msg, mpc_solution_to_msg, odom_msg,
                                           plan_to_msg, time_to_msg)
    out = []
    terrain = String(data="format: df_map/1\nname: test\n")
    out.append(("/terrain/map", "std_msgs/msg/String", terrain, 0))
    for k in range(int(round(duration / DT))):
        t = k * DT
        ns = int(round(t * 1e9)) + 1_000_000_000
        state = robot_state(t)
        out.append(("/joint_states", "sensor_msgs/msg/JointState", joint_state_msg(state, np.zeros(12)), ns))
        out.append(("/odom", "nav_msgs/msg/Odometry", odom_msg(state), ns))
        cmd = LegCommand(t=t, torque=np.full(12, 0.5 * t), mode=4)
        out.append(("/leg_command", "df_msgs/msg/LegCommand", leg_command_to_msg(cmd), ns + 1000))
        if k % PLAN_EVERY == 0:
            out.append(("/plan", "df_msgs/msg/Plan", plan_to_msg(plan_at(t)), ns + 2000))
            out.append(("/mpc/forces", "df_msgs/msg/MpcForces", mpc_solution_to_msg(solution_at(t)), ns + 3000))
            status = SimStatus(fallen=t >= FALL_TIME, fall_reason="floor contact: FL_calf" if t >= FALL_TIME else "",
                               fall_time=FALL_TIME if t >= FALL_TIME else 0.0, base_x=state.position[0], trial_seed=7)
            status.header.stamp = time_to_msg(t)
            out.append(("/sim/status", "df_msgs/msg/SimStatus", status, ns + 4000))
            out.append(("/cmd_vel", "geometry_msgs/msg/Twist", Twist(), ns + 5000))
            out[-1][2].linear.x = SPEED
    return out
