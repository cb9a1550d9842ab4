"""A trial bag to the series it is scored from (df_bringup.scoring.TrialTrace): the base path from
/odom, falls from /sim/status, measured touchdown points from /foot_contacts and /joint_states
(forward kinematics of the Go2 model), MPC solve times from /mpc/forces, the driver's command
stamps and the age of the forces each command applied from /leg_command. ROS-free."""

import math

import numpy as np

from df_bringup.bag_reader import Bag, read_trial
from df_bringup.scoring import TrialTrace
from df_common.conventions import JOINT_NAMES
from df_common.loop_timing import stamp_ns, stamp_seconds


def touchdowns_from_bag(bag_dir, kinematics=None):
    """(t, leg, foot position) at every contact onset, with the joint state and odometry of that
    same stamp (the robot publishes them together)."""
    from df_planner.kinematics import LegKinematics

    kinematics = kinematics or LegKinematics()
    bag = Bag(bag_dir)
    joints, odom, onsets = {}, {}, []
    was = None
    for topic, _, msg in bag.messages(["/joint_states", "/odom", "/foot_contacts"]):
        stamp = stamp_ns(msg.header.stamp)
        if topic == "/foot_contacts":
            now = np.array(msg.in_contact, dtype=bool)
            if was is not None:
                for leg in np.nonzero(now & ~was)[0]:
                    onsets.append((stamp, int(leg)))
            was = now
        elif topic == "/joint_states":
            names = list(msg.name)
            order = [names.index(n) for n in JOINT_NAMES]
            joints[stamp] = np.asarray(msg.position, dtype=float)[order]
        else:
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            odom[stamp] = (np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w]))
    out = []
    for stamp, leg in onsets:
        if stamp in joints and stamp in odom:
            pos, quat = odom[stamp]
            feet = kinematics.foot_positions(pos, quat, joints[stamp])
            out.append((stamp * 1e-9, leg, tuple(float(v) for v in feet[leg])))
    return out


def forces_age_ms(bag_dir):
    """Per leg command that applied MPC forces: command stamp minus the forces' stamp [ms]."""
    bag = Bag(bag_dir)
    ages = []
    for _, _, msg in bag.messages(["/leg_command"]):
        f = msg.forces_stamp
        if f.sec or f.nanosec:
            ages.append((stamp_seconds(msg.header.stamp) - stamp_seconds(f)) * 1e3)
    return np.array(ages)


def trace_from_bag(bag_dir) -> TrialTrace:
    rec = read_trial(bag_dir)
    st = rec.sim_status
    fallen = bool(st.fallen.any()) if st.fallen.size else False
    reason, fall_time = "", math.nan
    if fallen:
        i = int(np.argmax(st.fallen))
        reason, fall_time = st.fall_reason[i], float(st.fall_time[i])
    mpc = rec.mpc
    solved = ~mpc.fallback if mpc.fallback.size else np.zeros(0, dtype=bool)
    return TrialTrace(
        t=rec.odom.t, base_position=rec.odom.position, fallen=fallen, fall_reason=reason, fall_time=fall_time,
        touchdowns=touchdowns_from_bag(bag_dir), solve_ms=mpc.solve_time_ms[solved], total_ms=mpc.total_time_ms[solved],
        fallbacks=int(mpc.fallback_count.max()) if mpc.fallback_count.size else 0,
        mpc_times=mpc.t, command_times=rec.leg_command.t, force_age_ms=forces_age_ms(bag_dir))
