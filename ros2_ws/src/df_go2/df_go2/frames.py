"""LowCmd and LowState samples built in place, the one way every part of df-stack writes them. LowCmd: the Go2 header,
servo mode on the 12 used motors, the five numbers per joint in stack order (df_go2.motor_order
maps them to the Go2's slots), the answered LowState's tick in `reserve`, and the CRC.

`reserve` is ignored by the Go2's firmware (Unitree's SDK leaves it 0). df-stack puts the `tick`
of the LowState a command answers there, so that the simulated Go2 knows which state each command
answers: it counts the states answered in time, and in lockstep it steps on exactly that answer
(docs/interfaces.md, "The Go2 link")."""

import numpy as np

from df_common.conventions import NUM_JOINTS
from df_common.types import MODE_DAMPING, MODE_PASSIVE, MODE_WALK, LegCommand
from df_go2 import motor_order
from df_go2.codec import DecodeError, low_cmd_codec, low_state_codec
from df_go2.crc import SampleCrc
from df_go2.layout import LOW_CMD, LOW_STATE
from df_go2.protocol import LOWCMD_HEAD, LOWCMD_LEVEL_FLAG, MOTOR_MODE_OFF, MOTOR_MODE_SERVO


def _sample_buffer(codec, struct, mode_field: str, unused_mode: int):
    """(codec, SampleCrc) with the constant fields written into the codec's sample buffer once: the
    Go2 header, and servo mode on the 12 used motors (`unused_mode` on the other slots)."""
    m = codec.new_message()
    m["head"][:] = LOWCMD_HEAD
    m["level_flag"] = LOWCMD_LEVEL_FLAG
    m[mode_field][:] = motor_order.joints_to_slots(np.full(NUM_JOINTS, MOTOR_MODE_SERVO), fill=unused_mode,
                                                   dtype=np.uint8)
    codec.encode(m)
    return codec, SampleCrc(struct)


class LowCmdWriter:
    """Builds LowCmd samples in place (the robot link, tests): the constant fields are written once,
    each encode writes the five joint arrays, `reserve` and the CRC into the sample buffer."""

    def __init__(self):
        self.codec, self.crc = _sample_buffer(low_cmd_codec(), LOW_CMD, "motor_cmd.mode", MOTOR_MODE_OFF)
        view = self.codec.view
        self._joints = tuple(view(f"motor_cmd.{k}") for k in ("q", "dq", "kp", "kd", "tau"))
        self._reserve = view("reserve")

    def encode(self, q, dq, kp, kd, tau, echo: int = 0) -> bytes:
        """One LowCmd sample (CDR bytes) of per-joint arrays in stack order."""
        slots = motor_order.STACK_TO_SLOT
        for view, values in zip(self._joints, (q, dq, kp, kd, tau)):
            view[slots] = values
        self._reserve[...] = int(echo) & 0xFFFFFFFF
        self.crc.seal(self.codec.buffer())
        return self.codec.sample()


class LowStateWriter:
    """Builds LowState samples in place (the robot's end: df_sim's simulated Go2, tests): header,
    servo mode, joints in stack order, IMU (quaternion w, x, y, z), foot forces (FL, FR, RL, RR),
    the robot's millisecond tick, `reserve` (df_sim echoes the newest LowCmd's there) and the CRC."""

    def __init__(self):
        self.codec, self.crc = _sample_buffer(low_state_codec(), LOW_STATE, "motor_state.mode", 0)
        view = self.codec.view
        self._fields = {k: view(k) for k in (
            "motor_state.q", "motor_state.dq", "motor_state.tau_est", "imu_state.quaternion",
            "imu_state.gyroscope", "imu_state.accelerometer", "imu_state.rpy", "foot_force", "foot_force_est",
            "tick", "reserve")}

    def encode(self, q, dq, tau, quaternion_xyzw, gyroscope, accelerometer, rpy, foot_force, tick: int,
               echo: int = 0) -> bytes:
        f = self._fields
        slots = motor_order.STACK_TO_SLOT
        f["motor_state.q"][slots] = q
        f["motor_state.dq"][slots] = dq
        f["motor_state.tau_est"][slots] = tau
        x, y, z, w = quaternion_xyzw
        f["imu_state.quaternion"][:] = (w, x, y, z)
        f["imu_state.gyroscope"][:] = gyroscope
        f["imu_state.accelerometer"][:] = accelerometer
        f["imu_state.rpy"][:] = rpy
        f["foot_force"][motor_order.STACK_LEG_TO_UNITREE] = foot_force
        f["foot_force_est"][:] = f["foot_force"]
        f["tick"][...] = int(tick) & 0xFFFFFFFF
        f["reserve"][...] = int(echo) & 0xFFFFFFFF
        self.crc.seal(self.codec.buffer())
        return self.codec.sample()


def leg_command_from_low_cmd(msg: dict, t: float) -> LegCommand:
    """A LowCmd message (codec dict) as a LegCommand in stack order; motors not in servo mode get
    no gains and no torque."""
    servo = motor_order.slots_to_joints(msg["motor_cmd.mode"]) == MOTOR_MODE_SERVO
    kp = np.where(servo, motor_order.slots_to_joints(msg["motor_cmd.kp"]), 0.0).astype(float)
    kd = np.where(servo, motor_order.slots_to_joints(msg["motor_cmd.kd"]), 0.0).astype(float)
    tau = np.where(servo, motor_order.slots_to_joints(msg["motor_cmd.tau"]), 0.0).astype(float)
    if not np.any(kp) and not np.any(tau):
        mode = MODE_DAMPING if np.any(kd) else MODE_PASSIVE
    else:
        mode = MODE_WALK
    return LegCommand(t=float(t),
                      position=motor_order.slots_to_joints(msg["motor_cmd.q"]).astype(float),
                      velocity=motor_order.slots_to_joints(msg["motor_cmd.dq"]).astype(float),
                      kp=kp, kd=kd, torque=tau, mode=mode)


class LowCmdReader:
    """LowCmd samples read in place, as the robot takes them (df_sim's simulated Go2): the Go2's
    header bytes and level_flag, the CRC, finite values, then the command in stack order. The same
    checks and numbers as decoding the whole message (`leg_command_from_low_cmd`), without building
    its dict every 2 ms tick."""
    REJECTIONS = ("malformed", "bad_header", "bad_crc", "non_finite")

    def __init__(self):
        self.codec = low_cmd_codec()
        self.crc = SampleCrc(LOW_CMD)
        view = self.codec.view
        self._head, self._level_flag, self._reserve = view("head"), view("level_flag"), view("reserve")
        self._crc_field = view("crc")
        self._mode = self.codec.field_reader("motor_cmd.mode")     # not evenly spaced in the CDR layout
        self._joints = tuple(view(f"motor_cmd.{k}") for k in ("q", "dq", "kp", "kd", "tau"))

    def read(self, sample, t: float):
        """(LegCommand, echo, "", "") of an acceptable LowCmd sample (echo: its `reserve`), or
        (None, None, kind, why), kind one of REJECTIONS."""
        try:
            self.codec.load(sample)
        except DecodeError as e:
            return None, None, "malformed", str(e)
        if tuple(self._head) != LOWCMD_HEAD or int(self._level_flag) != LOWCMD_LEVEL_FLAG:
            return None, None, "bad_header", f"header {bytes(self._head).hex()} level_flag {int(self._level_flag):#x}"
        if not self.crc.check(sample):
            return None, None, "bad_crc", f"CRC {int(self._crc_field):#010x} != {self.crc.compute(sample):#010x}"
        slots = motor_order.STACK_TO_SLOT
        q, dq, kp, kd, tau = (v[slots].astype(float) for v in self._joints)
        if not np.isfinite(q).all() or not np.isfinite(dq).all() or not np.isfinite(kp).all() \
                or not np.isfinite(kd).all() or not np.isfinite(tau).all():
            return None, None, "non_finite", "non-finite motor command"
        servo = self._mode()[slots] == MOTOR_MODE_SERVO
        if not servo.all():
            kp, kd, tau = np.where(servo, kp, 0.0), np.where(servo, kd, 0.0), np.where(servo, tau, 0.0)
        if not kp.any() and not tau.any():
            mode = MODE_DAMPING if kd.any() else MODE_PASSIVE
        else:
            mode = MODE_WALK
        return LegCommand(t=float(t), position=q, velocity=dq, kp=kp, kd=kd, torque=tau, mode=mode), \
            int(self._reserve), "", ""
