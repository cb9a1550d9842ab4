"""One instance of every df_msgs message with distinct, deterministic field values; shared by the
publishing process and the receiving test so that both sides know what must arrive."""

import numpy as np

from df_common.gait import make_gait
from df_common.msg_conversions import gait_to_msg, time_to_msg


def sample_messages():
    from df_msgs.msg import FootContacts, LegCommand, MpcForces, Plan, SimStatus

    rng = np.random.default_rng(7)
    n = 16
    leg = LegCommand(mode=LegCommand.MODE_WALK)
    leg.header.stamp = time_to_msg(12.346)
    for name in ("position", "velocity", "kp", "kd", "torque"):
        setattr(leg, name, rng.normal(size=12))
    contacts = FootContacts(in_contact=[True, False, False, True], force=rng.normal(size=12))
    contacts.header.stamp = time_to_msg(1.5)
    contacts.header.frame_id = "odom"
    plan = Plan(valid=True, status="ok", gait=gait_to_msg(make_gait("walk", 0.75, 0.15)), gait_phase=0.3,
                dt=0.02, horizon=n, contact=[bool(b) for b in rng.integers(0, 2, n * 4)],
                body_reference=rng.normal(size=n * 12).tolist(), foot_positions=rng.normal(size=n * 12).tolist(),
                liftoff_time=rng.normal(size=4), touchdown_time=rng.normal(size=4),
                liftoff_position=rng.normal(size=12), foothold=rng.normal(size=12),
                foothold_valid=[True, True, False, True], swing_apex_height=0.07, clipped_footholds=3)
    plan.header.stamp = time_to_msg(2.25)
    forces = MpcForces(dt=0.02, horizon=n, forces=rng.normal(size=n * 12).tolist(),
                       predicted_state=rng.normal(size=n * 12).tolist(), solve_time_ms=0.8,
                       total_time_ms=1.3, iterations=25, status="solved", fallback=False, fallback_count=2)
    forces.header.stamp = time_to_msg(2.26)
    forces.plan_stamp = time_to_msg(2.25)
    status = SimStatus(fallen=True, fall_reason="floor contact: FL_calf", fall_time=3.2, watchdog_active=False,
                       synchronous=True, realtime_factor=0.7, rejected_commands=1, base_x=1.25, trial_seed=4)
    return {"/t/leg_command": leg, "/t/foot_contacts": contacts, "/t/plan": plan, "/t/mpc_forces": forces,
            "/t/sim_status": status}


def message_fields(msg, prefix=""):
    """Flatten a message into {field path: python value} for field-for-field comparison."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            out.update(message_fields(value, prefix + name + "."))
        elif isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == "array":
            out[prefix + name] = [v for v in value]
        else:
            out[prefix + name] = value
    return out
