"""go2_bridge_node as a process between ROS (this test's rclpy node) and the simulated Go2
(df_sim.unitree_dds in this process): state out, commands in, gated and e-stoppable; and a
malformed configuration refused with a clear error. Loopback only: ROS_AUTOMATIC_DISCOVERY_RANGE
LOCALHOST and an own ROS_DOMAIN_ID; CycloneDDS on lo, multicast off, peer 127.0.0.1."""

import os
import sys
import time

import numpy as np
import pytest

try:
    import df_sim.unitree_dds  # noqa: F401
except ImportError:                                # run from the source tree: the sibling package
    import sys as _sys
    from pathlib import Path as _Path
    _sys.path.insert(0, str(_Path(__file__).resolve().parents[2] / "df_sim"))

pytest.importorskip("cyclonedds", reason="cyclonedds not installed (scripts/setup_cyclonedds.sh)")
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg", reason="df_msgs not built (scripts/setup.sh)")

from df_common import msg_conversions as conv  # noqa: E402
from df_common.conventions import JOINT_NAMES  # noqa: E402
from df_common.process_testing import ManagedProcess, loopback_env, node_argv, wait_until  # noqa: E402
from df_common.types import MODE_DAMPING, MODE_STAND_UP, MODE_WALK, LegCommand, RobotState  # noqa: E402
from df_driver.unitree.dds import DdsParameters  # noqa: E402
from df_sim.unitree_dds import SimulatedGo2Dds  # noqa: E402

pytestmark = pytest.mark.timeout(90)
STATE_Q = np.tile([0.05, 0.8, -1.5], 4) + np.arange(12) * 0.001   # distinct per joint


def bridge_argv(*params):
    return node_argv("df_driver", "go2_bridge_node", *params)


def ids():
    k = os.getpid() % 50
    return 100 + k, 170 + k                        # ROS domain, CycloneDDS domain of the Go2 side


def state_source():
    s = RobotState(t=time.monotonic(), position=np.zeros(3), quaternion=np.array([0.0, 0.0, 0.0, 1.0]),
                   linear_velocity=np.zeros(3), angular_velocity=np.zeros(3),
                   joint_positions=STATE_Q.copy(), joint_velocities=np.zeros(12))
    s.foot_forces[:, 2] = [50.0, 0.0, 50.0, 0.0]
    return s, np.array([0.0, 0.0, 9.81]), np.zeros(12)


def test_bridge_node_publishes_state_at_its_rate_forwards_gated_commands_and_e_stops(monkeypatch):
    from df_msgs.msg import LegCommand as LegCommandMsg
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    ros_domain, dds_domain = ids()
    env = loopback_env(ros_domain)
    dds = DdsParameters(interface="lo", domain_id=dds_domain, peers=("127.0.0.1",), allow_multicast="false")
    received = []
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        with SimulatedGo2Dds(dds, on_leg_command=received.append) as go2, \
                ManagedProcess(bridge_argv(f"dds.domain_id:={dds_domain}", "gain_ramp_time:=0.05",
                                           # watchdog timing is tested in test_bridge_core/_dds; here a
                                           # loaded machine's scheduling gaps must not trip it
                                           "watchdog_timeout:=0.25", "watchdog_latch:=false",
                                           # LowState at 500 Hz, the ROS side at 100 Hz of it
                                           "state_rate_hz:=100.0"),
                               env=env, name="go2_bridge_node") as proc:
            go2.start_state_loop(state_source)
            node = rclpy.create_node("bridge_test", context=ctx)
            ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            states = []
            node.create_subscription(JointState, "/joint_states", states.append, 10)
            pub_cmd = node.create_publisher(LegCommandMsg, "/leg_command", 10)
            pub_stop = node.create_publisher(Bool, "/e_stop", 10)

            def spin_for(seconds, mode=None):
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    if mode is not None:
                        pub_cmd.publish(conv.leg_command_to_msg(LegCommand(
                            t=0.0, position=STATE_Q, velocity=np.zeros(12), kp=np.full(12, 35.0),
                            kd=np.full(12, 1.0), torque=np.zeros(12), mode=mode)))
                    ex.spin_once(timeout_sec=0.005)
                    go2.poll(time.monotonic())
                assert proc.alive(), proc.output()

            deadline = time.monotonic() + 30.0
            while not states and time.monotonic() < deadline:
                spin_for(0.1)
            assert states, "no /joint_states from the bridge:\n" + proc.output()
            js = states[-1]
            assert tuple(js.name) == JOINT_NAMES
            assert np.allclose(js.position, STATE_Q, atol=1e-6)

            assert wait_until(lambda: pub_cmd.get_subscription_count() > 0 and pub_stop.get_subscription_count() > 0,
                              10.0), "the bridge did not subscribe /leg_command and /e_stop"
            spin_for(0.5, MODE_WALK)              # commands, but no stand-up: the robot hears nothing
            assert go2.counts.received == 0
            spin_for(0.1, MODE_STAND_UP)
            spin_for(0.4, MODE_WALK)
            assert received, "no LowCmd reached the simulated Go2 after the stand-up request"
            assert np.allclose(received[-1].kp, 35.0) and np.allclose(received[-1].position, STATE_Q, atol=1e-5), \
                proc.output()
            assert go2.counts.bad_crc == 0 and go2.counts.bad_header == 0

            gaps = np.diff([conv.time_from_msg(m.header.stamp) for m in states[-40:]])
            assert len(gaps) >= 20 and 0.009 <= np.median(gaps) <= 0.0125, \
                f"/joint_states at state_rate_hz 100 came {np.median(gaps) * 1e3:.1f} ms apart"

            pub_stop.publish(Bool(data=True))
            n = len(received)
            spin_for(0.5, MODE_STAND_UP)          # e-stop is latched: stand-up requests do not undo it
            after = received[n:]
            assert after and after[-1].mode == MODE_DAMPING and np.allclose(after[-1].kp, 0.0)
            node.destroy_node()
            rc = proc.stop()
        assert rc in (0, -2), proc.output()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_bridge_node_refuses_a_malformed_configuration():
    ros_domain, _ = ids()
    with ManagedProcess(bridge_argv("dds.domain_id:=999"), env=loopback_env(ros_domain + 1),
                        name="go2_bridge_bad") as proc:
        assert wait_until(lambda: not proc.alive(), 30.0), "bridge kept running with domain_id 999"
        out = proc.output()
        assert proc.stop() == 1
    assert "domain_id must be an integer in [0, 232]" in out
