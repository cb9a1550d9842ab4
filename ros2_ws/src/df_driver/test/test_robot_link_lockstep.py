"""The robot link in lockstep (df_driver.robot_link.Lockstep) against a Go2 end played by this test
with df_go2's frames over df_go2.memory_channel (no DDS, no wall clock): the safety core runs on the LowStates' own
tick, an MPC tick's state reaches the planner and the MPC before it is answered, every state waits
for the plan and forces the loop-timing rule names, a tick asked again gets the same LowCmd, and a
turn that would wait for inputs nothing can deliver says so instead of hanging."""

import threading
import time

import numpy as np
import pytest

from df_common.go2_model import standing_configuration
from df_common.loop_timing import LoopTiming, MpcTickGate, as_stamped
from df_common.types import MpcSolution
from df_driver.go2_bridge_core import ACTIVE, BridgeParameters, Go2Bridge, JointLimits
from df_driver.input_selection import InputSelector
from df_driver.leg_controller import LegController
from df_driver.parameters import DriverParameters
from df_driver.robot_link import Go2Link, Lockstep, LockstepStall
from df_driver.state_source import MocapSample, StateSource
from df_go2.codec import low_cmd_codec
from df_go2.frames import LowStateWriter
from df_go2.memory_channel import memory_channel_pair

pytestmark = pytest.mark.timeout(60)
TIMING = LoopTiming()


class Robot:
    """The Go2's end: a standing LowState of tick `ms` out, and the tick each LowCmd echoes."""

    def __init__(self, channel, q):
        self.channel, self.q = channel, q
        self.writer, self.codec = LowStateWriter(), low_cmd_codec()
        self.last = None

    def send(self, ms):
        self.last = self.writer.encode(self.q, np.zeros(12), np.zeros(12), (0.0, 0.0, 0.0, 1.0), np.zeros(3),
                                       (0.0, 0.0, 9.81), np.zeros(3), np.full(4, 60.0), ms)
        self.channel.write(self.last)

    def echoes(self):
        return [int(self.codec.decode(s)["reserve"]) for s in self.channel.take(10_000)]


class _Plan:
    """What the stand-up controller reads of a plan: its stamp."""

    def __init__(self, t0):
        self.t0 = t0


@pytest.fixture
def rig(model):
    """(link, robot, states handed to the planner and the MPC); the controller stands up at its first state."""
    controller_end, robot_end = memory_channel_pair()
    controller = LegController(DriverParameters(start_mode="stand_up", auto_walk=False), model)
    sent = []
    link = Go2Link(controller_end, Go2Bridge(BridgeParameters(gain_ramp_time=0.05), JointLimits.from_urdf(model)),
                   controller, InputSelector(TIMING, synchronous=True), StateSource(odom_max_age=0.05),
                   lockstep=Lockstep(MpcTickGate(TIMING, exact=True), sent.append))
    return link, Robot(robot_end, standing_configuration(model)[7:].copy()), sent


def send(link, robot, ms, mocap=True):
    robot.send(ms)
    if mocap:
        link.set_mocap(MocapSample(as_stamped(ms * 1e-3), np.array([0.0, 0.0, 0.32]), np.array([0.0, 0.0, 0.0, 1.0]),
                                   np.zeros(3), np.zeros(3)))


def inputs_of(t):
    return _Plan(t), MpcSolution(t=t, dt=0.02, forces=np.zeros((1, 4, 3)), predicted_state=np.zeros((1, 12)))


def test_the_state_is_stamped_by_its_tick_and_the_safety_core_runs_on_it(rig):
    link, robot, sent = rig
    send(link, robot, 0)
    tick = link.step(timeout=0.0)
    assert tick.state.t == 0.0 and tick.measured.tick == 0 and tick.mpc_tick
    assert [s.t for s in sent] == [0.0]                   # MPC tick: to the planner and the MPC first
    assert link.bridge.status.state == ACTIVE and robot.echoes() == [0]
    # wall clock passing between two states changes nothing: the watchdogs run on the ticks
    link.clock = lambda: time.monotonic() + 3600.0
    send(link, robot, 2)
    with pytest.raises(LockstepStall, match="plan and /mpc/forces"):
        link.step(timeout=0.0)                            # tick 1 needs tick 0's plan and forces
    for value in inputs_of(0.0):
        (link.add_plan if isinstance(value, _Plan) else link.add_forces)(value)
    send(link, robot, 2)
    tick = link.step(timeout=0.0)
    assert tick.state.t == 0.002 and not tick.mpc_tick and tick.plan.t0 == 0.0 and robot.echoes() == [2]
    for ms in range(4, 200, 2):                           # 0.2 s of ticks, each with the inputs it names
        t = ms * 1e-3
        send(link, robot, ms)
        if ms % 8 == 0:
            plan, forces = inputs_of(as_stamped(t))
            link.add_plan(plan)
            link.add_forces(forces)
        assert link.step(timeout=0.0) is not None
    assert link.bridge.status.state == ACTIVE and link.bridge.status.watchdog_trips == 0
    assert robot.echoes() == list(range(4, 200, 2))
    # standing up, no command applied the MPC's forces: every MPC-tick state says so (the wrench observer restarts)
    assert len(sent) == 25 and not any(s.mpc_forces_applied for s in sent)


def test_a_tick_asked_again_gets_the_same_low_cmd_and_nothing_is_recomputed(rig):
    link, robot, sent = rig
    send(link, robot, 0)
    first = link.step(timeout=0.0)
    answer = link.channel.peer.inbox[-1]
    states = link.stats.low_states
    robot.channel.write(robot.last)                       # the sim sends tick 0 again (no answer seen)
    assert link.step(timeout=0.0) is None
    assert link.channel.peer.inbox[-1] == answer and link.stats.low_states == states and link.stats.resent == 1
    assert first.command is not None and len(sent) == 1 and robot.echoes() == [0, 0]


def test_a_state_waits_for_its_own_motion_capture(rig):
    link, robot, _ = rig
    send(link, robot, 0, mocap=False)
    link.set_mocap(MocapSample(0.5, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3)))
    with pytest.raises(LockstepStall, match="/mocap/odom of the state at 0.000 s"):
        link.step(timeout=0.0)


def test_in_its_thread_the_link_waits_for_the_inputs_however_long_they_take(rig, monkeypatch):
    """The loop thread waits (no wall-clock timeout steps it on) and sends the MPC tick's state
    again while it waits; the inputs, handed in from another thread, release it."""
    from df_driver import robot_link

    link, robot, sent = rig
    send(link, robot, 0)
    link.step(timeout=0.0)                                # tick 0: no inputs needed yet
    assert robot.echoes() == [0]
    monkeypatch.setattr(robot_link, "LOCKSTEP_RESEND_S", 0.05)
    link.start()
    try:
        send(link, robot, 2)
        time.sleep(0.4)
        assert robot.echoes() == []                       # still waiting: nothing sent
        assert link.stats.long_waits == 1 and "plan and /mpc/forces" in link.stats.waiting_for
        assert len(sent) >= 3 and {s.t for s in sent} == {0.0}   # tick 0's state again while waiting
        plan, forces = inputs_of(0.0)
        threading.Thread(target=lambda: (link.add_plan(plan), link.add_forces(forces))).start()
        end, echoes = time.monotonic() + 5.0, []
        while not echoes and time.monotonic() < end:
            time.sleep(0.01)
            echoes = robot.echoes()
        assert echoes == [2] and link.stats.waiting_for == ""
        send(link, robot, 10)                             # needs MPC tick 8's inputs, which never come
        time.sleep(0.2)
        assert "plan and /mpc/forces" in link.stats.waiting_for
    finally:
        link.stop()                                       # a stop while it waits: a normal end
    assert not link.alive and not link.error
