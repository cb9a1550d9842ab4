"""df_sim's simulated Go2 (df_sim.unitree_dds) over df_go2.memory_channel, no DDS: the LowState of
an IMU reading is the one of the same state with the IMU's orientation and angular velocity; in
lockstep only the LowCmd echoing the last LowState's tick answers it, and a LowState sent again is
the same bytes."""

import numpy as np

from df_common.types import RobotState
from df_go2.codec import low_state_codec
from df_go2.frames import LowCmdWriter
from df_go2.memory_channel import memory_channel_pair
from df_sim.disturbances import ImuReading
from df_sim.sim_msgs import imu_as_state
from df_sim.unitree_dds import SimulatedGo2Dds


def _state(t=0.004):
    rng = np.random.default_rng(1)
    q = rng.normal(size=4)
    return RobotState(t=t, position=np.array([0.1, 0.0, 0.3]), quaternion=q / np.linalg.norm(q),
                      linear_velocity=np.zeros(3), angular_velocity=np.zeros(3), joint_positions=rng.normal(size=12),
                      joint_velocities=rng.normal(size=12), foot_contact=np.ones(4, dtype=bool),
                      foot_forces=np.array([[0, 0, 30.4], [0, 0, np.nan], [0, 0, -3.0], [0, 0, 1e6]]))


def test_an_imu_reading_gives_the_low_state_of_its_orientation_and_body_rates():
    controller_end, robot_end = memory_channel_pair()
    go2 = SimulatedGo2Dds(channel=robot_end)
    state = _state()
    rng = np.random.default_rng(2)
    o = rng.normal(size=4)
    imu = ImuReading(t=state.t, orientation=o / np.linalg.norm(o), angular_velocity=rng.normal(size=3),
                     linear_acceleration=np.array([0.1, -0.2, 9.7]))
    go2.publish_reading(state, imu, np.arange(12.0))
    go2.publish_state(imu_as_state(state, imu), imu.linear_acceleration, np.arange(12.0))
    codec = low_state_codec()
    a, b = (codec.decode(s) for s in controller_end.take())
    for key in ("imu_state.quaternion", "imu_state.gyroscope", "imu_state.accelerometer", "imu_state.rpy",
                "motor_state.q", "motor_state.tau_est", "foot_force"):
        assert np.allclose(a[key], b[key], atol=2e-6), key      # float32 fields: the same to their resolution
    assert a["tick"] == 4
    assert sorted(a["foot_force"][:4].tolist()) == sorted([30, 0, 0, 32767])  # rounded, NaN 0, clipped to int16


def test_in_lockstep_only_the_low_cmd_echoing_the_tick_answers_and_a_resend_is_the_same_state():
    controller_end, robot_end = memory_channel_pair()
    go2 = SimulatedGo2Dds(channel=robot_end)
    writer = LowCmdWriter()
    go2.publish_state(_state(0.004), np.zeros(3))
    sent = controller_end.take()
    go2.republish()
    assert controller_end.take() == sent
    controller_end.write(writer.encode(*(np.ones(12) for _ in range(5)), echo=2))   # another tick's answer
    assert go2.poll_answer(0.004) is None
    controller_end.write(writer.encode(*(np.full(12, 2.0) for _ in range(5)), echo=4))
    answer = go2.poll_answer(0.004)
    assert answer is not None and np.all(answer.kp == 2.0)
    go2.publish_state(_state(0.004), np.zeros(3))                  # the same tick again: the answer stands
    assert go2.poll_answer(0.004) is answer
    go2.publish_state(_state(0.006), np.zeros(3))                  # the next tick: not answered yet
    assert go2.poll_answer(0.006) is None
    assert go2.counts.accepted == 2 and go2.counts.received == 2
