"""The sim node over DDS (loopback): in synchronous mode it steps only on the leg command that
answers its last state, reports a stalled stack and steps on with damping, restarts a trial on
/sim/reset; in real time its clock follows the wall clock."""

import os
import random
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("df_msgs.msg")

from df_common.process_testing import ManagedProcess, loopback_env, node_argv  # noqa: E402

BEAM = Path(__file__).resolve().parents[4] / "maps" / "beam_0.15.yaml"
TICK_NS = 2_000_000


def _sim_argv(*params):
    """The sim node's command line; its ROS-topic interface unless `params` name another."""
    interface = () if any(p.startswith("interface:=") for p in params) else ("interface:=ros",)
    return node_argv("df_sim", "sim_node", f"map:={BEAM}", *interface, *params)


class _Tester:
    """The test's own node: sees states, status and diagnostics, answers states on request."""

    def __init__(self):
        from diagnostic_msgs.msg import DiagnosticArray
        from df_msgs.msg import LegCommand, SimStatus
        from df_msgs.srv import ResetSim
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState

        from df_common.msg_conversions import leg_command_to_msg, time_from_msg
        from df_sim.stand_controller import StandController

        self.node = rclpy.create_node("sim_node_tester")
        self.states, self.status, self.diagnostics, self.clock = [], [], [], []
        self.node.create_subscription(JointState, "/joint_states", self.states.append, 100)
        self.node.create_subscription(SimStatus, "/sim/status", self.status.append, 100)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 100)
        self.node.create_subscription(Clock, "/clock", self.clock.append,
                                      QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.pub = self.node.create_publisher(LegCommand, "/leg_command", 10)
        self.reset_client = self.node.create_client(ResetSim, "/sim/reset")
        self._ResetSim = ResetSim
        self._controller = StandController()
        self._to_msg, self._from_msg = leg_command_to_msg, time_from_msg

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def spin_until(self, predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.01)
        return predicate()

    def answer(self, state_msg):
        from df_common.types import RobotState
        import numpy as np

        state = RobotState(t=self._from_msg(state_msg.header.stamp), position=np.zeros(3),
                           quaternion=np.array([0.0, 0.0, 0.0, 1.0]), linear_velocity=np.zeros(3),
                           angular_velocity=np.zeros(3), joint_positions=np.zeros(12), joint_velocities=np.zeros(12))
        msg = self._to_msg(self._controller.command(state))
        msg.header.stamp = state_msg.header.stamp
        self.pub.publish(msg)

    def reset(self, seed, lateral, yaw=0.0):
        assert self.reset_client.wait_for_service(timeout_sec=10.0)
        future = self.reset_client.call_async(self._ResetSim.Request(seed=seed, lateral_offset=lateral,
                                                                     yaw_offset=yaw))
        assert self.spin_until(future.done, 10.0)
        return future.result()


def _ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _diag_messages(tester):
    return [s.message for a in tester.diagnostics for s in a.status if s.name == "df_sim: simulation"]


@pytest.fixture
def domain():
    """A DDS domain of this test's own: other runs on the machine (scripts/env.sh's default domain
    42 included) must not see our sim, nor we theirs."""
    return random.Random(os.getpid() * 1000 + time.monotonic_ns()).randint(150, 230)


@pytest.fixture
def tester(domain):
    rclpy.init(domain_id=domain)
    t = _Tester()
    yield t
    t.node.destroy_node()
    rclpy.try_shutdown()


@pytest.mark.dds
@pytest.mark.timeout(120)
def test_synchronous_sim_steps_only_on_answers_waits_visibly_and_resets(tester, domain, tmp_path):
    argv = _sim_argv("synchronous:=true", "sync_timeout:=0.5")
    with ManagedProcess(argv, env=loopback_env(domain), log_dir=tmp_path, name="sim_node") as sim:
        # Before any answer the robot is held, the clock stands still and the start state is repeated.
        assert tester.spin_until(lambda: len(tester.states) > 3, 30), sim.output()
        # Our answers reach the sim only once our publisher has matched its subscription.
        assert tester.spin_until(lambda: tester.pub.get_subscription_count() >= 1, 30)
        tester.spin(0.5)
        assert tester.spin_until(lambda: any("waiting for the first leg command" in m
                                             for m in _diag_messages(tester)), 10)
        # Lockstep: answer 150 states one by one; each next state is exactly one tick later and
        # exactly one state comes per answer.
        answered, arrivals = [], []
        for _ in range(150):
            latest = tester.states[-1]
            n = len(tester.states)
            tester.answer(latest)
            answered.append(_ns(latest))
            assert tester.spin_until(lambda: _ns(tester.states[-1]) > answered[-1], 5.0), sim.output()
            tester.spin(0.002)
            arrivals.append(len(tester.states) - n)
        steps = [b - a for a, b in zip(answered[100:], answered[101:])]
        assert steps == [TICK_NS] * len(steps)
        # The answering process receives state at 500 Hz of sim time (>= 400 Hz asked for).
        state_rate = (len(answered) - 1) / ((answered[-1] - answered[0]) * 1e-9)
        assert state_rate >= 400.0, state_rate
        assert arrivals[100:] == [1] * 50
        # No answer: nothing moves (within the timeout) ...
        waiting = _ns(tester.states[-1])
        n = len(tester.states)
        tester.spin(0.3)
        assert len(tester.states) == n and _ns(tester.states[-1]) == waiting
        # ... until the answer comes.
        tester.answer(tester.states[-1])
        assert tester.spin_until(lambda: _ns(tester.states[-1]) == waiting + TICK_NS, 5.0)
        # A stack that stops answering is reported after sync_timeout, and the sim waits on: lockstep
        # never steps past a missing answer (what a trial computes must not depend on the wall clock).
        stalled_at = _ns(tester.states[-1])
        assert tester.spin_until(lambda: any("waiting for it (lockstep)" in m for m in _diag_messages(tester)), 5.0)
        tester.spin(0.5)
        assert _ns(tester.states[-1]) == stalled_at
        assert not tester.status[-1].watchdog_active and tester.status[-1].synchronous
        tester.answer(tester.states[-1])               # the late answer is taken: lockstep goes on
        assert tester.spin_until(lambda: _ns(tester.states[-1]) == stalled_at + TICK_NS, 5.0)
        # Reset: new seed and offset; a start off the platform is refused with the reason.
        response = tester.reset(seed=3, lateral=0.02)
        assert response.success, response.message
        assert tester.spin_until(lambda: tester.status and tester.status[-1].trial_seed == 3, 5.0)
        assert not tester.status[-1].fallen and not tester.status[-1].watchdog_active
        refused = tester.reset(seed=4, lateral=0.9)
        assert not refused.success and "off every walkable surface" in refused.message
        assert sim.alive(), sim.output()
        rc = sim.stop()
    assert rc == 0
    assert "Traceback" not in sim.log_path.read_text()


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_realtime_sim_clock_follows_the_wall_clock(tester, domain, tmp_path):
    with ManagedProcess(_sim_argv(), env=loopback_env(domain), log_dir=tmp_path, name="sim_node") as sim:
        assert tester.spin_until(lambda: len(tester.clock) > 10, 30), sim.output()
        tester.clock.clear()
        t0 = time.monotonic()
        tester.spin(2.0)
        wall = time.monotonic() - t0
        sim_seconds = (tester.clock[-1].clock.sec + tester.clock[-1].clock.nanosec * 1e-9) - \
                      (tester.clock[0].clock.sec + tester.clock[0].clock.nanosec * 1e-9)
        # Real time at best; a loaded 2-core machine may run slower, never faster.
        assert 0.3 < sim_seconds / wall < 1.1
        assert tester.status and not tester.status[-1].synchronous and not tester.status[-1].fallen
        assert any("waiting for the first leg command" in m for m in _diag_messages(tester))
        rc = sim.stop()
    assert rc == 0


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_unitree_dds_sim_speaks_lowstate_and_lowcmd_and_publishes_only_odom_and_status(tester, domain, tmp_path):
    """interface unitree_dds: LowState (valid CRC) on rt/lowstate, LowCmd from rt/lowcmd releases the
    held robot; on ROS only /mocap/odom (stamped with the wall clock, no /clock), /ground_truth/odom
    and /sim/status; never /odom (the driver's: the state the stack used). Uses
    df_go2 alone, as the robot's peer would (df_sim does not depend on df_driver)."""
    pytest.importorskip("cyclonedds", reason="cyclonedds not installed (scripts/setup_cyclonedds.sh)")
    import numpy as np
    from nav_msgs.msg import Odometry

    from df_go2 import motor_order

    from df_go2.codec import low_state_codec
    from df_go2.crc import low_state_crc
    from df_go2.dds import DdsParameters, LowLevelChannel
    from df_go2.frames import LowCmdWriter

    dds_domain = domain - 50                     # CycloneDDS domain of rt/lowcmd, rt/lowstate (100..180)
    odom = []
    tester.node.create_subscription(Odometry, "/mocap/odom", odom.append, 100)
    dds = DdsParameters(interface="lo", domain_id=dds_domain, peers=("127.0.0.1",))
    state_codec, state_crc, writer = low_state_codec(), low_state_crc(), LowCmdWriter()
    argv = _sim_argv("interface:=unitree_dds", f"dds.domain_id:={dds_domain}")
    with LowLevelChannel(dds, "controller") as ctl, \
            ManagedProcess(argv, env=loopback_env(domain), log_dir=tmp_path, name="sim_node") as sim:
        assert tester.spin_until(lambda: len(odom) > 10 and ctl.matched(), 30), sim.output()
        states = []
        for _ in range(200):
            states += [state_codec.decode(s) for s in ctl.take()]
            if states:
                break
            tester.spin(0.01)
        assert states and all(state_crc.check(m) for m in states)
        q = np.asarray(states[-1]["motor_state.q"], dtype=float)
        assert np.all(np.isfinite(q)) and np.all(np.asarray(states[-1]["foot_force"]) >= 0)
        assert abs(odom[-1].pose.pose.position.z - 0.6344) < 0.005   # held in the SRDF stand on the platform
        stamp = odom[-1].header.stamp.sec + odom[-1].header.stamp.nanosec * 1e-9
        assert abs(stamp - time.time()) < 1.0                        # the wall clock, as motion capture
        for topic in ("/clock", "/joint_states", "/imu/data", "/foot_contacts", "/odom"):
            assert tester.node.count_publishers(topic) == 0, topic
        assert tester.node.count_publishers("/ground_truth/odom") == 1
        assert tester.node.count_subscribers("/leg_command") == 0
        # Servo LowCmds holding the measured pose, each echoing the newest LowState's tick, release
        # the held robot, and the sim counts them as answers.
        joints = motor_order.slots_to_joints(q)
        end = time.monotonic() + 10.0
        while time.monotonic() < end and not any("running in real time" in m for m in _diag_messages(tester)):
            taken = [state_codec.decode(s) for s in ctl.take()]
            tick = int(taken[-1]["tick"]) if taken else int(states[-1]["tick"])
            ctl.write(writer.encode(joints, np.zeros(12), np.full(12, 40.0), np.full(12, 1.0), np.zeros(12), echo=tick))
            tester.spin(0.002)
        assert any("running in real time" in m for m in _diag_messages(tester)), sim.output()
        assert tester.status and not tester.status[-1].fallen and not tester.status[-1].synchronous
        rc = sim.stop()
    assert rc == 0
    assert "Traceback" not in sim.log_path.read_text()


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_unitree_dds_in_lockstep_steps_only_on_the_lowcmd_echoing_its_tick(tester, domain, tmp_path):
    """interface unitree_dds, synchronous (lockstep over the Go2 link): the held robot's start
    LowState comes again until answered; a LowCmd echoing another tick does not step the sim, the
    one echoing the LowState's tick steps it by exactly one control tick; /mocap/odom carries each
    state's own stamp (sim time); an unanswered LowState goes out again (the link's samples are
    best effort) and the sim never steps past it."""
    pytest.importorskip("cyclonedds", reason="cyclonedds not installed (scripts/setup_cyclonedds.sh)")
    import numpy as np
    from nav_msgs.msg import Odometry

    from df_go2 import motor_order
    from df_go2.codec import low_state_codec
    from df_go2.dds import DdsParameters, LowLevelChannel
    from df_go2.frames import LowCmdWriter

    dds_domain = domain - 50
    odom = []
    tester.node.create_subscription(Odometry, "/mocap/odom", odom.append, 100)
    dds = DdsParameters(interface="lo", domain_id=dds_domain, peers=("127.0.0.1",))
    state_codec, writer = low_state_codec(), LowCmdWriter()
    argv = _sim_argv("interface:=unitree_dds", "synchronous:=true", f"dds.domain_id:={dds_domain}")

    def next_states(timeout):
        end, got = time.monotonic() + timeout, []
        while not got and time.monotonic() < end:
            got = [state_codec.decode(s) for s in ctl.take()]
            tester.spin(0.005)
        return got

    with LowLevelChannel(dds, "controller") as ctl, \
            ManagedProcess(argv, env=loopback_env(domain), log_dir=tmp_path, name="sim_node") as sim:
        # held until answered: its motion capture and status keep coming meanwhile
        assert tester.spin_until(lambda: ctl.matched() and odom and tester.status, 30), sim.output()
        first = next_states(10.0)
        assert first and all(int(m["tick"]) == 0 for m in first), sim.output()
        again = next_states(2.0)                      # held: the start state again, clock at 0
        assert again and all(int(m["tick"]) == 0 for m in again)
        joints = motor_order.slots_to_joints(np.asarray(first[-1]["motor_state.q"], dtype=float))

        def answer(echo):
            ctl.write(writer.encode(joints, np.zeros(12), np.full(12, 40.0), np.full(12, 1.0), np.zeros(12),
                                    echo=echo))

        answer(echo=7)                                # not this state's tick: no step
        assert all(int(m["tick"]) == 0 for m in next_states(1.0))
        tick, seen = 0, []
        for _ in range(5):                            # each answer steps exactly one control tick (2 ms)
            answer(echo=tick)
            end = time.monotonic() + 5.0
            while time.monotonic() < end and (not seen or seen[-1] == tick):
                seen += [int(m["tick"]) for m in next_states(0.5)]   # (re-sends of `tick` may come first)
            assert seen and seen[-1] == tick + 2, (tick, seen, sim.output())
            assert set(seen) <= {tick, tick + 2}, seen
            tick, seen = tick + 2, []
        assert tick == 10
        resent = next_states(1.0)                     # unanswered: the same LowState again, no step
        assert resent and {int(m["tick"]) for m in resent} == {10}
        tester.spin(0.5)
        stamps = {round(_ns(m) / 1e6) for m in odom}
        assert {0, 2, 4, 6, 8, 10} <= stamps, sorted(stamps)
        assert max(stamps) == 10                      # motion capture on sim time, never ahead of the state
        assert tester.status and tester.status[-1].synchronous
        rc = sim.stop()
    assert rc == 0
    assert "Traceback" not in sim.log_path.read_text()
