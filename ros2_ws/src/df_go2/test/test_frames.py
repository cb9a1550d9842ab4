"""The in-place writers and the sample CRC against the reference path: a message dict encoded by
Codec and sealed by MessageCrc (which test_crc.py checks against Unitree's C reference)."""

import numpy as np
import pytest

from df_common.conventions import NUM_JOINTS
from df_go2 import motor_order
from df_go2.codec import low_cmd_codec, low_state_codec
from df_go2.crc import SampleCrc, low_cmd_crc, low_state_crc
from df_go2.frames import LowCmdWriter, LowStateWriter
from df_go2.layout import LOW_CMD, LOW_STATE
from df_go2.protocol import LOWCMD_HEAD, LOWCMD_LEVEL_FLAG, MOTOR_MODE_OFF, MOTOR_MODE_SERVO


def _random_message(codec, rng):
    m = codec.new_message()
    for key, value in m.items():
        if isinstance(value, np.ndarray):
            if value.dtype.kind == "f":
                m[key] = rng.normal(size=value.shape).astype(value.dtype)
            else:
                m[key] = rng.integers(0, 250, size=value.shape).astype(value.dtype)
        else:
            m[key] = int(rng.integers(0, 250))
    return m


@pytest.mark.parametrize("struct, codec, reference", [(LOW_CMD, low_cmd_codec, low_cmd_crc),
                                                      (LOW_STATE, low_state_codec, low_state_crc)])
def test_sample_crc_equals_the_message_crc(struct, codec, reference):
    rng = np.random.default_rng(3)
    sample_crc, codec, reference = SampleCrc(struct), codec(), reference()
    for _ in range(25):
        m = reference.seal(_random_message(codec, rng))
        sample = codec.encode(m)
        assert sample_crc.compute(sample) == m["crc"]
        assert sample_crc.check(sample)
        corrupted = bytearray(sample)
        corrupted[len(sample) // 2] ^= 0x10
        assert not sample_crc.check(bytes(corrupted))
        buffer = np.frombuffer(bytes(corrupted), dtype=np.uint8).copy()
        sample_crc.seal(buffer)
        assert sample_crc.check(buffer.tobytes())
    assert not sample_crc.check(sample[:-8])          # a short sample is not a valid one


def test_low_cmd_writer_is_the_reference_encoding():
    rng = np.random.default_rng(4)
    writer, codec, crc = LowCmdWriter(), low_cmd_codec(), low_cmd_crc()
    for echo in (0, 7, 2 ** 32 + 5):
        q, dq, kp, kd, tau = (rng.normal(size=NUM_JOINTS) for _ in range(5))
        sample = writer.encode(q, dq, np.abs(kp), np.abs(kd), tau, echo)
        m = codec.new_message()
        m["head"][:] = LOWCMD_HEAD
        m["level_flag"] = LOWCMD_LEVEL_FLAG
        m["motor_cmd.mode"] = motor_order.joints_to_slots(np.full(NUM_JOINTS, MOTOR_MODE_SERVO),
                                                          fill=MOTOR_MODE_OFF, dtype=np.uint8)
        for key, values in zip(("q", "dq", "kp", "kd", "tau"), (q, dq, np.abs(kp), np.abs(kd), tau)):
            m[f"motor_cmd.{key}"] = motor_order.joints_to_slots(values)
        m["reserve"] = echo & 0xFFFFFFFF
        assert sample == codec.encode(crc.seal(m))


def test_low_state_writer_is_the_reference_encoding():
    rng = np.random.default_rng(5)
    writer, codec, crc = LowStateWriter(), low_state_codec(), low_state_crc()
    for tick in (1, 2 ** 31 + 3):
        q, dq, tau = (rng.normal(size=NUM_JOINTS) for _ in range(3))
        quat = rng.normal(size=4)
        gyro, accel, rpy = (rng.normal(size=3) for _ in range(3))
        feet = rng.integers(0, 300, size=4).astype(float)
        sample = writer.encode(q, dq, tau, quat, gyro, accel, rpy, feet, tick, echo=tick - 1)
        m = codec.new_message()
        m["head"][:] = LOWCMD_HEAD
        m["level_flag"] = LOWCMD_LEVEL_FLAG
        m["motor_state.mode"] = motor_order.joints_to_slots(np.full(NUM_JOINTS, MOTOR_MODE_SERVO), dtype=np.uint8)
        m["motor_state.q"] = motor_order.joints_to_slots(q)
        m["motor_state.dq"] = motor_order.joints_to_slots(dq)
        m["motor_state.tau_est"] = motor_order.joints_to_slots(tau)
        m["imu_state.quaternion"] = np.array([quat[3], quat[0], quat[1], quat[2]])
        m["imu_state.gyroscope"], m["imu_state.accelerometer"], m["imu_state.rpy"] = gyro, accel, rpy
        m["foot_force"] = np.zeros(4)
        m["foot_force"][motor_order.STACK_LEG_TO_UNITREE] = feet
        m["foot_force_est"] = m["foot_force"]
        m["tick"], m["reserve"] = tick & 0xFFFFFFFF, (tick - 1) & 0xFFFFFFFF
        assert sample == codec.encode(crc.seal(m))


def test_low_cmd_reader_gives_the_decoded_message_s_command_and_refuses_what_the_robot_refuses():
    """LowCmdReader (df_sim's Go2 reads every LowCmd with it) equals decoding the whole message
    (leg_command_from_low_cmd) on random commands, motors off included, and names each rejection."""
    from df_common.types import MODE_DAMPING, MODE_PASSIVE
    from df_go2.frames import LowCmdReader, leg_command_from_low_cmd

    rng = np.random.default_rng(3)
    reader, writer, codec = LowCmdReader(), LowCmdWriter(), low_cmd_codec()
    for k in range(50):
        arrays = [rng.normal(size=NUM_JOINTS) for _ in range(5)]
        if k % 5 == 1:
            arrays[2][:] = 0.0                   # kp 0, no torque: damping
            arrays[4][:] = 0.0
        if k % 5 == 2:
            for a in arrays[2:]:
                a[:] = 0.0                       # passive
        sample = writer.encode(*arrays, echo=k)
        if k % 5 == 3:                           # one motor switched off: no gains, no torque there
            msg = codec.decode(sample)
            msg["motor_cmd.mode"][motor_order.STACK_TO_SLOT[4]] = MOTOR_MODE_OFF
            sample = _resealed(codec, msg)
        cmd, echo, kind, why = reader.read(sample, 0.5)
        ref = leg_command_from_low_cmd(codec.decode(sample), 0.5)
        assert (echo, kind, why) == (k, "", "")
        for field in ("position", "velocity", "kp", "kd", "torque"):
            assert np.array_equal(getattr(cmd, field), getattr(ref, field)), (k, field)
        assert cmd.mode == ref.mode and cmd.t == 0.5
        if k % 5 == 1:
            assert cmd.mode == MODE_DAMPING
        if k % 5 == 2:
            assert cmd.mode == MODE_PASSIVE
    good = writer.encode(*(np.zeros(NUM_JOINTS) for _ in range(5)))
    assert reader.read(good[:20], 0.0)[2] == "malformed"
    bad_crc = bytearray(good)
    bad_crc[-8] ^= 0xFF
    assert reader.read(bytes(bad_crc), 0.0)[2] == "bad_crc"
    msg = codec.decode(good)
    msg["level_flag"] = 0x00
    assert reader.read(_resealed(codec, msg), 0.0)[2] == "bad_header"
    nan = writer.encode(np.full(NUM_JOINTS, np.nan), *(np.zeros(NUM_JOINTS) for _ in range(4)))
    assert reader.read(nan, 0.0)[2] == "non_finite"


def _resealed(codec, msg):
    """The sample of a message dict, its CRC recomputed (a robot-valid frame)."""
    return codec.encode(low_cmd_crc().seal(msg))
