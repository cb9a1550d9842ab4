"""The recorder's tap on the Go2 link: every LowState and LowCmd on rt/lowstate and rt/lowcmd, read
by a listener that writes nothing (df_go2.dds.LinkMonitor), turned into the stack's messages for
the bag: /joint_states (effort: the motors' torque estimate), /imu/data, /foot_contacts from each
LowState, /leg_command from each LowCmd (what the robot was sent, after the safety rules).

Why: with the driver owning the link (link go2), the 500 Hz data would otherwise reach the bag
only as 2000 ROS messages a second published by the driver's process, beside its 2 ms loop. The
tap puts that cost in the recorder, a process that may fall behind without harm.

Stamps: the sample's DDS source timestamp when it is on this machine's clock (within 1 s of it,
as for df_sim's Go2 and the driver), else the time the tap took it (a robot whose clock is its
own). ROS-free but for the message classes it fills."""

from dataclasses import dataclass, field

import numpy as np

from df_common import msg_conversions as conv
from df_common.rotations import quat_to_matrix
from df_common.types import RobotState
from df_common.validation import check_bool, check_number
from df_go2.dds import DdsParameters

TAP_TOPICS = ("/joint_states", "/imu/data", "/foot_contacts", "/leg_command")
SAME_CLOCK_S = 1.0     # a source timestamp this close to the tap's clock is taken as the same clock


@dataclass(frozen=True)
class Go2TapParameters:
    enabled: bool = False                   # record TAP_TOPICS from the Go2 link instead of from ROS
    dds: DdsParameters = field(default_factory=DdsParameters)   # the link's DDS (the driver's go2.dds)
    contact_force_threshold: float = 20.0   # as the driver's go2.contact_force_threshold
    foot_force_scale: float = 1.0           # as the driver's go2.foot_force_scale
    use_foot_force_est: bool = False        # as the driver's go2.use_foot_force_est

    def __post_init__(self):
        for name in ("enabled", "use_foot_force_est"):
            check_bool(f"go2_tap.{name}", getattr(self, name))
        if not isinstance(self.dds, DdsParameters):
            raise ValueError(f"go2_tap.dds must be DdsParameters, got {type(self.dds).__name__}")
        check_number("go2_tap.contact_force_threshold", self.contact_force_threshold, 0.0, 10000.0)
        check_number("go2_tap.foot_force_scale", self.foot_force_scale, 0.0, 100.0)


class Go2Tap:
    """`take(now_ns)` -> [(topic, message, stamp_ns)] of everything the link carried since the last take."""

    def __init__(self, params: Go2TapParameters):
        from df_driver.go2_bridge_core import LowStateReader
        from df_go2.codec import low_cmd_codec
        from df_go2.dds import LinkMonitor

        self.params = params
        self.reader = LowStateReader(params.contact_force_threshold, params.use_foot_force_est)
        self.cmd_codec = low_cmd_codec()
        self.monitor = LinkMonitor(params.dds)
        self.rejected = 0

    def take(self, now_ns: int):
        from df_go2.frames import leg_command_from_low_cmd

        states, commands = self.monitor.take_timed()
        out = []
        for data, source_ns in states:
            stamp = _stamp(source_ns, now_ns)
            m, _ = self.reader.read(stamp * 1e-9, data)
            if m is None:
                self.rejected += 1
                continue
            state = RobotState(t=stamp * 1e-9, position=np.zeros(3), quaternion=m.quaternion,
                               linear_velocity=np.zeros(3), angular_velocity=quat_to_matrix(m.quaternion) @ m.gyroscope,
                               joint_positions=m.joint_positions, joint_velocities=m.joint_velocities,
                               foot_contact=m.foot_contact)
            state.foot_forces[:, 2] = m.foot_force * self.params.foot_force_scale
            out += [("/joint_states", conv.joint_state_msg(state, effort=m.joint_torques), stamp),
                    ("/imu/data", conv.imu_msg(state, m.accelerometer), stamp),
                    ("/foot_contacts", conv.foot_contacts_msg(state), stamp)]
        for data, source_ns in commands:
            stamp = _stamp(source_ns, now_ns)
            try:
                cmd = leg_command_from_low_cmd(self.cmd_codec.decode(data), stamp * 1e-9)
            except ValueError:
                self.rejected += 1
                continue
            out.append(("/leg_command", conv.leg_command_to_msg(cmd), stamp))
        return out

    def close(self):
        self.monitor.close()


def _stamp(source_ns, now_ns):
    return int(source_ns) if source_ns and abs(source_ns - now_ns) <= SAME_CLOCK_S * 1e9 else int(now_ns)
