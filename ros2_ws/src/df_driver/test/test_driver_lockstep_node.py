"""driver_node in lockstep (synchronous:=true) as a process, against a Go2 end played by this test
as df_sim plays it in a trial: one LowState at a time on rt/lowstate (CycloneDDS on loopback, a DDS
domain of the test's own) with /mocap/odom of its stamp, the next only once the LowCmd echoing its
tick came. Each state is answered once, with the plan and forces the loop-timing rule names: an
MPC tick's state reaches /robot_state before it is answered, and the state after it waits for that
tick's /plan and /mpc/forces however long they take; a LowState sent again gets the same LowCmd;
/joint_states carries every state; a mode request over /driver/set_mode applies. Every process
and channel ends even when an assertion fails."""


import numpy as np
import pytest

pytest.importorskip("cyclonedds", reason="cyclonedds not installed (scripts/setup_cyclonedds.sh)")
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg", reason="df_msgs not built (scripts/setup.sh)")

from df_common import msg_conversions as conv  # noqa: E402
from df_common.go2_model import load_pinocchio_model  # noqa: E402
from df_common.process_testing import ClientNode, ManagedProcess, node_argv  # noqa: E402
from df_common.types import MODE_WALK  # noqa: E402
from df_driver.scenarios import foot_positions_world, robot_state, trot_plan, weight_forces  # noqa: E402
from df_go2.codec import low_cmd_codec  # noqa: E402
from df_go2.dds import DdsParameters, LowLevelChannel  # noqa: E402
from df_go2.frames import LowStateWriter, leg_command_from_low_cmd  # noqa: E402

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]
TICK = 0.002


def test_the_lockstep_driver_answers_each_state_with_the_inputs_the_loop_timing_names(tmp_path):
    from df_msgs.msg import FootContacts, LegCommand as LegCommandMsg, MpcForces, Plan as PlanMsg
    from df_msgs.msg import RobotState as RobotStateMsg
    from df_msgs.srv import SetMode
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    model = load_pinocchio_model()
    writer, codec = LowStateWriter(), low_cmd_codec()
    robot_states, joint_states, leg_commands = [], [], {}
    with ClientNode("driver_lockstep_test", domain_offset=73) as test_node:
        env = test_node.env()
        dds_domain = 1 + int(env["ROS_DOMAIN_ID"]) % 200
        dds = DdsParameters(interface="lo", domain_id=dds_domain, peers=("127.0.0.1",), allow_multicast="false")
        pubs = {name: test_node.publisher(T, topic) for name, T, topic in (
            ("odom", Odometry, "/mocap/odom"), ("plan", PlanMsg, "/plan"), ("forces", MpcForces, "/mpc/forces"))}
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)      # as the recorder takes them
        test_node.subscribe(RobotStateMsg, "/robot_state", robot_states.append)
        test_node.node.create_subscription(JointState, "/joint_states", joint_states.append, deep)
        test_node.node.create_subscription(FootContacts, "/foot_contacts", lambda m: None, deep)
        test_node.node.create_subscription(LegCommandMsg, "/leg_command", lambda m: leg_commands.setdefault(
            round(conv.time_from_msg(m.header.stamp), 6), m), deep)
        spin_until = test_node.spin_until
        argv = node_argv("df_driver", "driver_node", "synchronous:=true", "stand_up_duration:=0.1",
                         f"go2.dds.domain_id:={dds_domain}", "go2.gain_ramp_time:=0.05", "go2.kp_max:=250.0",
                         "start_subscribers:=1")
        with LowLevelChannel(dds, "robot") as go2, ManagedProcess(argv, env=env, log_dir=tmp_path) as proc:
            def send_state(t):
                s = robot_state(model, t)
                pubs["odom"].publish(conv.odom_msg(s))
                fz = np.full(4, 60.0)
                go2.write(writer.encode(s.joint_positions, s.joint_velocities, np.zeros(12), s.quaternion,
                                        np.zeros(3), (0.0, 0.0, 9.81), np.zeros(3), fz, round(t * 1000)))

            def answer(t, timeout):
                """The LegCommand of the LowCmd echoing tick t (None when none came in time)."""
                found = []

                def got():
                    found.extend(codec.decode(s) for s in go2.take() if codec.decode(s)["reserve"] == round(t * 1000))
                    return bool(found)
                spin_until(got, timeout, spin=0.005)
                return leg_command_from_low_cmd(found[0], t) if found else None

            def send_mpc(t):
                s = robot_state(model, t)
                pubs["plan"].publish(conv.plan_to_msg(trot_plan(t, foot_positions_world(model, s), swing_legs=())))
                pubs["forces"].publish(conv.mpc_solution_to_msg(weight_forces(model, t)))

            # the first state is answered once the test listens to the bag topics (start_subscribers)
            assert spin_until(lambda: go2.matched() and all(p.get_subscription_count() > 0 for p in pubs.values()),
                              30, spin=0.01), proc.output()
            first = None
            for _ in range(100):              # the sim sends its held start state until it is answered
                send_state(0.0)
                first = answer(0.0, 0.2)
                if first is not None:
                    break
            assert first is not None, proc.output()
            assert spin_until(lambda: robot_states, 5, spin=0.01)
            assert conv.time_from_msg(robot_states[0].header.stamp) == 0.0      # MPC tick 0, sent before its answer
            send_state(TICK)
            assert answer(TICK, 0.6) is None, "answered before the plan and forces of MPC tick 0"
            send_mpc(0.0)
            assert answer(TICK, 10) is not None, proc.output()
            send_state(TICK)                  # sent again (its answer "lost"): the same LowCmd again
            assert answer(TICK, 5) is not None
            for k in range(2, 80):            # stand up (0.1 s of sim time) and walk, MPC at every 4th tick
                t = round(k * TICK, 6)
                send_state(t)
                assert answer(t, 10) is not None, f"tick {k} not answered:\n{proc.output()}"
                if k % 4 == 0:
                    send_mpc(t)               # solved from the state of tick k, applied from tick k+1
            assert spin_until(lambda: round(79 * TICK, 6) in leg_commands, 10, spin=0.01)
            assert leg_commands[round(79 * TICK, 6)].mode == MODE_WALK, proc.output()   # the controller's own mode
            client = test_node.node.create_client(SetMode, "/driver/set_mode")
            assert client.wait_for_service(timeout_sec=10)
            future = client.call_async(SetMode.Request(mode="damping"))
            assert spin_until(future.done, 10) and future.result().success
            send_state(80 * TICK)
            damping = answer(80 * TICK, 10)
            assert damping is not None and not np.any(damping.kp) and np.all(damping.kd > 0)
            # standing up the commands apply no MPC forces, walking they do: /robot_state says which
            applied = {round(conv.time_from_msg(m.header.stamp), 6): m.mpc_forces_applied for m in robot_states}
            assert applied[0.0] is False and applied[round(76 * TICK, 6)] is True, applied
            stamps = {round(conv.time_from_msg(m.header.stamp), 6) for m in robot_states}
            assert {round(4 * k * TICK, 6) for k in range(20)} <= stamps, sorted(stamps)
            assert spin_until(lambda: len(joint_states) >= 80, 10, spin=0.01), len(joint_states)
            assert {round(conv.time_from_msg(m.header.stamp), 6) for m in joint_states} >= \
                {round(k * TICK, 6) for k in range(80)}
            proc.stop_cleanly()
